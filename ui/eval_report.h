#pragma once
// The evaluation report (Tools > Evaluate...): few-shot classification of an ImageFolder with a
// chosen descriptor (core/eval through core/project/eval_service, the code `reefsearch eval
// classify` runs), as a job on the shared JobRunner; the paper's table (one row per shot count) and
// the confusion matrix as a picture (a heat grid, row-normalised colour, counts and class labels).

#include <QImage>
#include <QRect>
#include <QString>
#include <QStringList>
#include <QWidget>

#include <memory>
#include <vector>

class QComboBox;
class QLabel;
class QLineEdit;
class QPushButton;
class QSpinBox;
class QTableWidget;

namespace reef {
struct ClassifyResult;
}

namespace reef::ui {

class JobRunner;

class EvalReport : public QWidget {
  Q_OBJECT
 public:
  explicit EvalReport(JobRunner* runner, QWidget* parent = nullptr);
  ~EvalReport() override;

  void setPatchFolder(const QString& dir);
  // "classic", "resnet18" (random initialisation) or "project" (the model of the current
  // clustering of the project set with setProjectPath).
  void setBackend(const QString& backend);
  void setProjectPath(const QString& path);
  void setShots(const QString& list);  // "1,5,10"
  void setRepeats(int repeats);
  void setGroupPattern(const QString& regex);

  // Starts the evaluation job. False (with the reason in the status line) when the runner is busy or
  // the input is bad.
  bool run();

  const ClassifyResult* result() const { return m_result.get(); }
  QTableWidget* table() const { return m_table; }
  QString statusText() const;
  // The confusion picture shown (for the selected shot count).
  QImage confusionImage() const { return m_confusion; }

  // Heat grid of a confusion matrix (rows true, columns predicted): each cell's colour is its share
  // of the row (white 0 to dark blue 1), the count written inside, class names on both axes.
  static QImage renderConfusion(const QStringList& classes, const std::vector<std::vector<qint64>>& matrix,
                                const QString& title);
  // Where cell (row, col) of that picture lies.
  static QRect confusionCellRect(const QStringList& classes, int row, int col);

 Q_SIGNALS:
  void evaluated(bool ok);

 private:
  void showResult();
  void showConfusion(int index);

  JobRunner* m_runner;
  QLineEdit* m_folder;
  QComboBox* m_backend;
  QLineEdit* m_shots;
  QSpinBox* m_repeats;
  QLineEdit* m_group;
  QPushButton* m_run;
  QLabel* m_status;
  QTableWidget* m_table;
  QComboBox* m_shotPicker;
  QLabel* m_picture;
  QString m_projectPath;
  QImage m_confusion;
  std::shared_ptr<ClassifyResult> m_result;
};

}  // namespace reef::ui
