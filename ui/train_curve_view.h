#pragma once
// The training dialog's curves (ui/train_dialog.h): QPainter, no data of its own beyond the points.

#include <QSize>
#include <QVector>
#include <QWidget>

namespace reef::ui {

// The loss (left axis) and validation triplet accuracy (right axis, 0..1) per epoch.
class TrainCurveView : public QWidget {
  Q_OBJECT
 public:
  struct Point {
    int epoch = 0;
    double loss = -1;      // training loss of the epoch; < 0 = none (epoch 0, the start)
    double accuracy = -1;  // validation triplet accuracy after the epoch; < 0 = none
  };
  explicit TrainCurveView(QWidget* parent = nullptr);
  void clear();
  // Adds or replaces the point of `p.epoch` (keeps the points ordered by epoch).
  void setPoint(const Point& p);
  void setPlannedEpochs(int epochs);
  void setBestEpoch(int epoch);
  // The epoch in progress and its running loss (drawn hollow until its point is set; 0 = none).
  void setRunningLoss(int epoch, double loss);
  const QVector<Point>& points() const { return m_points; }
  int lossPoints() const;      // epochs with a training loss
  int accuracyPoints() const;  // epochs with a validation accuracy (the start included)
  QSize sizeHint() const override { return {460, 240}; }
  QSize minimumSizeHint() const override { return {260, 160}; }

 protected:
  void paintEvent(QPaintEvent* event) override;

 private:
  QVector<Point> m_points;
  int m_planned = 0, m_best = -1, m_runningEpoch = 0;
  double m_runningLoss = 0;
};

}  // namespace reef::ui
