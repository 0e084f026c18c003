#pragma once
// Runs one engine job at a time on a worker thread and forwards its progress to the GUI thread.
// The job is a plain function of a JobContext (core/util/job.h); it must open its own project
// connection. No exception leaves the worker: it becomes finished(false, ..., message).

#include <QObject>
#include <QString>
#include <QThread>

#include <functional>
#include <memory>

namespace reef {
class JobContext;
}

namespace reef::ui {

class JobRunner : public QObject {
  Q_OBJECT
 public:
  using Work = std::function<void(JobContext&)>;
  explicit JobRunner(QObject* parent = nullptr);
  ~JobRunner() override;

  // Starts `work` on a worker thread. Returns false (and does nothing) while another job runs.
  bool start(const QString& title, Work work);
  bool isRunning() const;
  QString title() const { return m_title; }
  // Asks the running job to stop; it stops at its next cancellation check.
  void cancel();
  // Blocks until the running job has ended (for shutdown and tests).
  void wait();

 Q_SIGNALS:
  void started(const QString& title);
  void progress(qint64 done, qint64 total, const QString& text);
  void noted(const QString& text);
  // A typed progress event (JobContext::event): its kind and its payload as JSON text.
  void eventOccurred(const QString& kind, const QString& payload);
  // ok: the job completed; cancelled: the user stopped it; message: the error text otherwise.
  void finished(bool ok, bool cancelled, const QString& message);

 private:
  class Context;
  QThread* m_thread = nullptr;
  std::shared_ptr<Context> m_context;
  QString m_title;
};

}  // namespace reef::ui
