#include "ui/job_panel.h"

#include <QHBoxLayout>
#include <QLabel>
#include <QPlainTextEdit>
#include <QProgressBar>
#include <QPushButton>
#include <QTime>
#include <QVBoxLayout>

#include "ui/job_runner.h"

namespace reef::ui {

namespace {
QString clock(double seconds) {
  if (seconds < 0 || seconds > 99 * 3600) return QStringLiteral("--:--");
  int s = static_cast<int>(seconds + 0.5);
  return s >= 3600 ? QString::asprintf("%d:%02d:%02d", s / 3600, (s / 60) % 60, s % 60)
                   : QString::asprintf("%d:%02d", s / 60, s % 60);
}
}  // namespace

JobPanel::JobPanel(JobRunner* runner, QWidget* parent) : QWidget(parent), m_runner(runner) {
  m_title = new QLabel(tr("No job running"), this);
  m_title->setObjectName(QStringLiteral("jobTitle"));
  m_status = new QLabel(this);
  m_bar = new QProgressBar(this);
  m_bar->setRange(0, 1);
  m_bar->setValue(0);
  m_cancel = new QPushButton(tr("Cancel"), this);
  m_cancel->setEnabled(false);
  m_cancel->setToolTip(tr("Stop the running job; what it finished is kept"));
  m_log = new QPlainTextEdit(this);
  m_log->setReadOnly(true);
  m_log->setMaximumBlockCount(2000);
  m_log->setMaximumHeight(110);

  auto* logToggle = new QPushButton(tr("Log"), this);
  logToggle->setCheckable(true);
  logToggle->setToolTip(tr("Show the log of notes and earlier jobs"));
  m_log->setVisible(false);
  connect(logToggle, &QPushButton::toggled, m_log, &QWidget::setVisible);
  auto* row = new QHBoxLayout;
  row->addWidget(m_title);
  row->addWidget(m_bar, 1);
  row->addWidget(m_cancel);
  row->addWidget(logToggle);
  auto* layout = new QVBoxLayout(this);
  layout->setContentsMargins(4, 2, 4, 2);
  layout->addLayout(row);
  layout->addWidget(m_status);
  layout->addWidget(m_log, 1);

  connect(m_cancel, &QPushButton::clicked, this, [this] {
    m_runner->cancel();
    m_cancel->setEnabled(false);
    m_status->setText(tr("Cancelling..."));
  });
  connect(runner, &JobRunner::started, this, &JobPanel::onStarted);
  connect(runner, &JobRunner::progress, this, &JobPanel::onProgress);
  connect(runner, &JobRunner::noted, this, &JobPanel::append);
  connect(runner, &JobRunner::finished, this, &JobPanel::onFinished);
}

QString JobPanel::log() const { return m_log->toPlainText(); }

void JobPanel::projectOpened(const QString& path) {
  append(tr("opened %1").arg(path));
  // A job that did what it was asked keeps its "Done" line (the demo's opens the project it made);
  // a failed or cancelled one of the project before does not stay on show.
  if (m_runner->isRunning() || m_lastOk) return;
  m_title->setText(tr("No job running"));
  m_bar->setRange(0, 1);
  m_bar->setValue(0);
  m_status->clear();
}

void JobPanel::append(const QString& line) {
  m_log->appendPlainText(QTime::currentTime().toString(QStringLiteral("HH:mm:ss  ")) + line);
}

void JobPanel::onStarted(const QString& title) {
  m_clock.start();
  m_title->setText(title);
  m_status->clear();
  m_bar->setRange(0, 0);
  m_cancel->setEnabled(true);
  append(tr("started: %1").arg(title));
}

void JobPanel::onProgress(qint64 done, qint64 total, const QString& text) {
  double elapsed = m_clock.elapsed() / 1000.0;
  if (total > 0) {
    // QProgressBar takes int: scale to per-mille.
    m_bar->setRange(0, 1000);
    m_bar->setValue(static_cast<int>(1000.0 * std::min<double>(1.0, double(done) / double(total))));
    double f = double(done) / double(total);
    double eta = f > 0 ? elapsed * (1 - f) / f : -1;
    m_status->setText(tr("%1: %2 / %3, elapsed %4, ETA %5").arg(text).arg(done).arg(total).arg(clock(elapsed), clock(eta)));
  } else {
    m_bar->setRange(0, 0);
    m_status->setText(tr("%1: %2, elapsed %3").arg(text).arg(done).arg(clock(elapsed)));
  }
}

void JobPanel::onFinished(bool ok, bool cancelled, const QString& message) {
  m_cancel->setEnabled(false);
  m_bar->setRange(0, 1);
  m_bar->setValue(ok ? 1 : 0);
  QString what = m_runner->title();
  m_lastOk = ok;
  if (ok) {
    m_title->setText(tr("Done: %1").arg(what));
    append(tr("finished: %1 (%2)").arg(what, clock(m_clock.elapsed() / 1000.0)));
  } else if (cancelled) {
    m_title->setText(tr("Cancelled: %1").arg(what));
    append(tr("cancelled: %1; nothing of the unfinished step was written").arg(what));
  } else {
    m_title->setText(tr("Failed: %1").arg(what));
    append(tr("failed: %1: %2").arg(what, message));
  }
  m_status->clear();
}

}  // namespace reef::ui
