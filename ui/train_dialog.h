#pragma once
// Training dialog: the training job is core/project/train_service.h (the algorithm core/train).
//
// Pipeline > Train...: the options of `reefsearch train` (mode, what trains, starting point, a new
// classic head's widths and start, epochs,
// triplets per epoch, seed, re-embed and re-cluster afterwards, advanced hyperparameters), checked
// with the training code's own checks before any work (preflightTraining and loadTrainData:
// no clustering, no classes in weak mode, a single class, too few sequences for the split, another
// process training the project), then trainModel as a recorded job on the shared JobRunner.
// While it runs: the progress bar, the running loss, and the loss and validation triplet accuracy
// curves drawn live (TrainCurveView, QPainter) from the job's documented progress and checkpoint
// notes ("epoch E/N: loss L so far; val triplet accuracy A after epoch E-1", "epoch E: loss L, val triplet accuracy A ...;
// checkpoint stored"). Afterwards: the new model, validation accuracy and few-shot accuracy before
// and after. Cancel keeps the last checkpoint in the project (no model is stored); Resume, or the
// unfinished runs listed from train_runs, start the same run again and trainModel continues it.

#include <QDialog>
#include <QString>
#include <QVector>
#include <QWidget>

#include <memory>
#include <string>

#include "ui/train_curve_view.h"

class QCheckBox;
class QComboBox;
class QDoubleSpinBox;
class QLabel;
class QTextBrowser;
class QLineEdit;
class QPlainTextEdit;
class QProgressBar;
class QPushButton;
class QSpinBox;

namespace reef {
class Json;
class Project;
struct TrainOptions;
struct TrainReport;
}  // namespace reef

namespace reef::ui {

class JobRunner;
class ProjectSession;

class TrainDialog : public QDialog {
  Q_OBJECT
 public:
  // Reads the form's data (models, classes, unfinished runs) on `session`'s connection; the job
  // writes through its own. `session` must outlive the dialog.
  TrainDialog(JobRunner* runner, ProjectSession* session, QWidget* parent = nullptr);
  ~TrainDialog() override;

  // Re-reads the project: its models (starting points) and its unfinished training runs.
  void reload();
  // The options as set in the form.
  TrainOptions options() const;
  // Fills the form from options (e.g. an unfinished run's).
  void setOptions(const TrainOptions& o);
  // Checks the form with the training code's validation; the message ("" when fine) is also shown.
  QString validate();
  // Validates and starts the job. False (with the reason shown) on bad input or a busy runner.
  bool start();
  // Asks the running training job to stop (its last checkpoint stays in the project).
  void cancel();
  // Fills the form with the newest unfinished run's options and starts it (trainModel resumes it).
  bool resumeUnfinished();

  bool isRunning() const { return m_running; }
  const TrainReport* report() const { return m_report.get(); }
  TrainCurveView* curve() const { return m_curve; }
  QString statusText() const;
  QString resultText() const;
  int unfinishedRuns() const { return m_unfinished; }

  // Widgets, for tests.
  QComboBox* modeBox() const { return m_mode; }
  QComboBox* trainableBox() const { return m_trainable; }
  QComboBox* startBox() const { return m_start; }
  // The form's label of a TrainOptions field (its table key): the core's OptionError messages name
  // the key, the dialog shows "Label: must be ...".
  static QString fieldLabel(const std::string& key);
  // The jobs bar's title of a run: mode, trainable part and its epochs as the run resolves them
  // ("up to 20 epochs" for the head's automatic 0; early stopping may end it sooner).
  static QString jobTitle(const TrainOptions& o);
  QSpinBox* epochsBox() const { return m_epochs; }
  QSpinBox* tripletsBox() const { return m_triplets; }
  QSpinBox* batchBox() const { return m_batch; }
  QSpinBox* seedBox() const { return m_seed; }
  QSpinBox* patienceBox() const { return m_patience; }
  QSpinBox* threadsBox() const { return m_threads; }
  QCheckBox* reembedBox() const { return m_reembed; }
  QLineEdit* headWidthsBox() const { return m_headWidths; }
  QComboBox* headInitBox() const { return m_headInit; }
  QDoubleSpinBox* centreSigmaBox() const { return m_centreSigma; }
  QPushButton* startButton() const { return m_startButton; }
  QPushButton* cancelButton() const { return m_cancelButton; }
  // The few-shot rows of the result table (before / after, mean ± std, per side: the validation
  // side and the eval folder); `notes` gets a line per reason for a shot count a side could not
  // score (shown under the table).
  static QString fewShotRows(const Json& before, const Json& after, QString* notes = nullptr);

  // "Search with this model": on once a run stored a model; emits searchWithModel(its name).
  QPushButton* searchWithButton() const { return m_searchWithButton; }

 Q_SIGNALS:
  // The job ended (ok: a model was stored; cancelled: stopped by the user).
  void trainingFinished(bool ok, bool cancelled);
  // The person asked for the model just trained to be the shown search's model.
  void searchWithModel(const QString& modelName);

 private:
  void buildUi();
  QString check(const TrainOptions& o);
  bool startWith(const TrainOptions& o);
  void updateStartChoices();
  // The head trains and starts new (the classic descriptor, not a trained head): the head's fields apply.
  bool startsNewHead() const;
  void updateButtons();
  void setStatus(const QString& text, bool error = false);
  void onProgress(qint64 done, qint64 total, const QString& text);
  void onNote(const QString& text);
  void onEvent(const QString& kind, const QString& payload);  // core/train's TrainEvent: the curve
  void onFinished(bool ok, bool cancelled, const QString& message);
  void loadRunCurve(qint64 runId);
  void showReport();

  JobRunner* m_runner;
  ProjectSession* m_session;
  QString m_projectPath;  // the session's project when the dialog opened: the one the job trains
  Project& project() const;  // that project on the session's connection; reef::Error once it closed
  std::shared_ptr<TrainReport> m_pending;  // written by the worker, read after it ended
  std::unique_ptr<TrainReport> m_report;
  bool m_running = false;
  int m_unfinished = 0;
  int m_lastEpochSeen = 0;

  QComboBox* m_mode = nullptr;
  QComboBox* m_trainable = nullptr;
  QLabel* m_backend = nullptr;
  QComboBox* m_start = nullptr;
  QLineEdit* m_weightsPath = nullptr;
  QPushButton* m_browse = nullptr;
  QSpinBox* m_epochs = nullptr;
  QSpinBox* m_triplets = nullptr;
  QSpinBox* m_batch = nullptr;
  QSpinBox* m_seed = nullptr;
  QSpinBox* m_patience = nullptr;
  QSpinBox* m_size = nullptr;
  QSpinBox* m_threads = nullptr;
  QDoubleSpinBox* m_lr = nullptr;
  QDoubleSpinBox* m_margin = nullptr;
  QDoubleSpinBox* m_valFraction = nullptr;
  QCheckBox* m_augment = nullptr;
  QLineEdit* m_headWidths = nullptr;  // a new classic head's layer widths, "128,64"
  QComboBox* m_headInit = nullptr;    // auto | identity | random
  QDoubleSpinBox* m_centreSigma = nullptr;  // a new classic head's centre weighting (0 = off)
  QCheckBox* m_reembed = nullptr;
  QCheckBox* m_restart = nullptr;
  QLineEdit* m_name = nullptr;
  bool m_nameTaken = false;  // the status says the typed name is taken
  QLineEdit* m_evalFolder = nullptr;
  QLabel* m_dataLabel = nullptr;
  QLabel* m_unfinishedLabel = nullptr;
  QPushButton* m_resumeButton = nullptr;
  QProgressBar* m_progress = nullptr;
  QLabel* m_status = nullptr;
  TrainCurveView* m_curve = nullptr;
  QTextBrowser* m_result = nullptr;  // scrolls where the figures are taller than its place
  QPlainTextEdit* m_log = nullptr;
  QPushButton* m_startButton = nullptr;
  QPushButton* m_cancelButton = nullptr;
  QPushButton* m_closeButton = nullptr;
  QPushButton* m_searchWithButton = nullptr;
};

}  // namespace reef::ui
