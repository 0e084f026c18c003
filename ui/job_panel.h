#pragma once
// The job panel: what runs now (title, progress bar with count and ETA, Cancel) and a log of
// notes and results of earlier jobs.

#include <QElapsedTimer>
#include <QWidget>

class QLabel;
class QProgressBar;
class QPushButton;
class QPlainTextEdit;

namespace reef::ui {

class JobRunner;

class JobPanel : public QWidget {
  Q_OBJECT
 public:
  explicit JobPanel(JobRunner* runner, QWidget* parent = nullptr);
  QPushButton* cancelButton() const { return m_cancel; }
  QProgressBar* progressBar() const { return m_bar; }
  QString log() const;
  // Another project was opened: the line of a failed or cancelled last job (of the project before)
  // is cleared when no job runs, and the log notes the change (its earlier lines stay).
  void projectOpened(const QString& path);

 private:
  void onStarted(const QString& title);
  void onProgress(qint64 done, qint64 total, const QString& text);
  void onFinished(bool ok, bool cancelled, const QString& message);
  void append(const QString& line);

  JobRunner* m_runner;
  QLabel* m_title;
  QLabel* m_status;
  QProgressBar* m_bar;
  QPushButton* m_cancel;
  QPlainTextEdit* m_log;
  QElapsedTimer m_clock;
  bool m_lastOk = true;  // the last job finished as asked (or none ran)
};

}  // namespace reef::ui
