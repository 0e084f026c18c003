#include "ui/project_session.h"

#include <QFileInfo>
#include <QTimer>
#include <QUndoStack>

#include <chrono>

#include "core/project/project.h"
#include "core/project/queries.h"

namespace reef::ui {

ProjectSession::ProjectSession(QObject* parent) : QObject(parent) {
  m_curationUndo = new QUndoStack(this);
  m_exemplarUndo = new QUndoStack(this);
  m_exemplarUndo->setUndoLimit(200);
  m_pollTimer = new QTimer(this);
  m_pollTimer->setInterval(1000);
  connect(m_pollTimer, &QTimer::timeout, this, &ProjectSession::poll);
  m_checkpointTimer = new QTimer(this);
  m_checkpointTimer->setInterval(15000);
  connect(m_checkpointTimer, &QTimer::timeout, this, &ProjectSession::startCheckpoint);
}

ProjectSession::~ProjectSession() { close(); }

bool ProjectSession::open(const QString& path) {
  m_runningJob.clear();  // a job of the window ran on the project before; this one is not its
  std::unique_ptr<Project> project;
  try {
    project = Project::open(path.toStdString(), OpenMode::ReadWrite);
  } catch (const std::exception& e) {
    m_lastError = QString::fromUtf8(e.what());
    return false;  // the project open before stays open
  }
  close();
  m_lastError.clear();
  m_project = std::move(project);
  m_path = QFileInfo(path).absoluteFilePath();
  try {
    holdWalCheckpoints(*m_project);  // left to the worker below
  } catch (const std::exception&) {
  }
  try {
    m_secondsBefore = curationSeconds(*m_project);
  } catch (const std::exception&) {
    m_secondsBefore = 0;
  }
  m_clock.start();
  m_seenVersion = dataVersion();
  m_pollTimer->start();
  m_checkpointTimer->start();
  Q_EMIT opened();
  return true;
}

void ProjectSession::close() {
  m_runningJob.clear();
  if (!m_project) return;
  Q_EMIT aboutToClose();
  m_pollTimer->stop();
  m_checkpointTimer->stop();
  if (m_checkpoint.valid()) m_checkpoint.wait();
  saveTimeSpent();
  m_clock.invalidate();
  // A history belongs to one project.
  m_curationUndo->clear();
  m_exemplarUndo->clear();
  m_project.reset();
  m_path.clear();
  m_seenVersion = -1;
  Q_EMIT closed();
}

std::int64_t ProjectSession::dataVersion() {
  if (!m_project) return -1;
  try {
    return reef::dataVersion(*m_project);
  } catch (const std::exception&) {
    return m_seenVersion;  // unreadable now (deleted, locked): edits will say why
  }
}

bool ProjectSession::changedElsewhere() { return m_project && dataVersion() != m_seenVersion; }

void ProjectSession::markSeen() { m_seenVersion = dataVersion(); }

void ProjectSession::setPollInterval(int milliseconds) { m_pollTimer->setInterval(milliseconds); }

bool ProjectSession::checkNow() {
  if (!changedElsewhere()) return false;
  markSeen();
  Q_EMIT changedExternally();
  return true;
}

void ProjectSession::poll() { checkNow(); }

QString ProjectSession::changedBy() const {
  return m_runningJob.isEmpty() ? tr("another window or program") : tr("the running job (%1)").arg(m_runningJob);
}

void ProjectSession::startCheckpoint() {
  if (!m_project) return;
  if (m_checkpoint.valid() && m_checkpoint.wait_for(std::chrono::seconds(0)) != std::future_status::ready) return;
  std::string path = m_path.toStdString();
  // Busy or read-only: the next timer tick (or closing the project) checkpoints.
  m_checkpoint = std::async(std::launch::async, [path] { checkpointWal(path); });
}

qint64 ProjectSession::secondsSpent() const {
  if (!m_project) return 0;
  return m_secondsBefore + (m_clock.isValid() ? m_clock.elapsed() / 1000 : 0);
}

void ProjectSession::saveTimeSpent() {
  if (!m_project || !m_clock.isValid()) return;
  try {
    storeCurationSeconds(*m_project, secondsSpent());
  } catch (const std::exception&) {
    // A read-only project simply does not record the time.
  }
}

}  // namespace reef::ui
