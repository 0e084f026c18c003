#include "ui/job_runner.h"

#include <QMetaObject>

#include "core/util/error.h"
#include "core/util/job.h"

namespace reef::ui {

// Forwards reports to the runner through queued signals (thread-safe: emit from the worker).
class JobRunner::Context : public JobContext {
 public:
  explicit Context(JobRunner* runner) : m_runner(runner) {}
  void report(std::int64_t done, std::int64_t total, const std::string& text) override {
    Q_EMIT m_runner->progress(done, total, QString::fromStdString(text));
  }
  void note(const std::string& text) override { Q_EMIT m_runner->noted(QString::fromStdString(text)); }
  void event(const std::string& kind, const Json& payload) override {
    Q_EMIT m_runner->eventOccurred(QString::fromStdString(kind), QString::fromStdString(payload.dump()));
  }

 private:
  JobRunner* m_runner;
};

JobRunner::JobRunner(QObject* parent) : QObject(parent) {}

JobRunner::~JobRunner() {
  cancel();
  if (m_thread) {
    m_thread->wait();
    delete m_thread;  // the queued finished() handler dies with this object
  }
}

bool JobRunner::isRunning() const { return m_thread != nullptr; }

bool JobRunner::start(const QString& title, Work work) {
  if (m_thread) return false;
  m_title = title;
  m_context = std::make_shared<Context>(this);
  auto context = m_context;
  // Result of the worker, handed to the GUI thread when the thread has finished.
  auto result = std::make_shared<std::pair<int, QString>>(0, QString());
  m_thread = QThread::create([context, work = std::move(work), result] {
    try {
      work(*context);
      result->first = 0;
    } catch (const Cancelled&) {
      result->first = 1;
    } catch (const std::exception& e) {
      result->first = 2;
      result->second = QString::fromUtf8(e.what());
    } catch (...) {
      result->first = 2;
      result->second = QStringLiteral("unknown error");
    }
  });
  connect(m_thread, &QThread::finished, this, [this, result] {
    m_thread->deleteLater();
    m_thread = nullptr;
    m_context.reset();
    Q_EMIT finished(result->first == 0, result->first == 1, result->second);
  });
  Q_EMIT started(title);
  m_thread->start();
  return true;
}

void JobRunner::cancel() {
  if (m_context) m_context->cancel();
}

void JobRunner::wait() {
  if (m_thread) m_thread->wait();
}

}  // namespace reef::ui
