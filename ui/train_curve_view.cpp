#include "ui/train_curve_view.h"

#include <QPainter>
#include <QPainterPath>

#include <algorithm>
#include <cmath>

namespace reef::ui {

namespace {
const QColor kLossColour(31, 119, 180);
const QColor kAccuracyColour(230, 120, 20);
const QColor kBestColour(44, 160, 44);
}  // namespace


TrainCurveView::TrainCurveView(QWidget* parent) : QWidget(parent) {
  setObjectName(QStringLiteral("trainCurve"));
  setSizePolicy(QSizePolicy::Expanding, QSizePolicy::Expanding);
}

void TrainCurveView::clear() {
  m_points.clear();
  m_best = -1;
  m_runningEpoch = 0;
  update();
}

void TrainCurveView::setPoint(const Point& p) {
  auto it = std::lower_bound(m_points.begin(), m_points.end(), p.epoch,
                             [](const Point& a, int e) { return a.epoch < e; });
  if (p.loss >= 0 && p.epoch == m_runningEpoch) m_runningEpoch = 0;
  if (it != m_points.end() && it->epoch == p.epoch) {
    if (p.loss >= 0) it->loss = p.loss;
    if (p.accuracy >= 0) it->accuracy = p.accuracy;
  } else {
    m_points.insert(it, p);
  }
  update();
}

void TrainCurveView::setPlannedEpochs(int epochs) {
  m_planned = epochs;
  update();
}

void TrainCurveView::setBestEpoch(int epoch) {
  m_best = epoch;
  update();
}

int TrainCurveView::lossPoints() const {
  return static_cast<int>(std::count_if(m_points.begin(), m_points.end(), [](const Point& p) { return p.loss >= 0; }));
}

int TrainCurveView::accuracyPoints() const {
  return static_cast<int>(
      std::count_if(m_points.begin(), m_points.end(), [](const Point& p) { return p.accuracy >= 0; }));
}

void TrainCurveView::paintEvent(QPaintEvent*) {
  QPainter g(this);
  g.setRenderHint(QPainter::Antialiasing);
  g.fillRect(rect(), palette().base());
  const QFontMetrics fm(font());
  const int left = fm.horizontalAdvance(QStringLiteral("0.000")) + 14;
  const int right = fm.horizontalAdvance(QStringLiteral("0.875")) + 14;
  const int top = fm.height() + 12, bottom = 2 * fm.height() + 8;
  const QRectF plot(left, top, std::max(10, width() - left - right), std::max(10, height() - top - bottom));

  int maxEpoch = std::max(1, m_planned);
  double maxLoss = 0;
  for (const auto& p : m_points) {
    maxEpoch = std::max(maxEpoch, p.epoch);
    maxLoss = std::max(maxLoss, p.loss);
  }
  if (m_runningEpoch > 0) {
    maxEpoch = std::max(maxEpoch, m_runningEpoch);
    maxLoss = std::max(maxLoss, m_runningLoss);
  }
  // The loss axis: 0 to a round value above the largest loss, in four steps of 1, 2, 2.5 or 5 x 10^k.
  {
    const double raw = (maxLoss > 0 ? maxLoss : 1.0) / 4.0;
    const double mag = std::pow(10.0, std::floor(std::log10(raw)));
    double nice = 10 * mag;
    for (double f : {1.0, 2.0, 2.5, 5.0})
      if (f * mag >= raw) {
        nice = f * mag;
        break;
      }
    maxLoss = 4 * nice;
  }
  auto xOf = [&](double e) { return plot.left() + plot.width() * e / maxEpoch; };
  auto yLoss = [&](double l) { return plot.bottom() - plot.height() * l / maxLoss; };
  // The accuracy axis: 0.5 (chance for a triplet) to 1, or 0 to 1 when an accuracy is below chance.
  double accLow = 0.5;
  for (const auto& p : m_points)
    if (p.accuracy >= 0 && p.accuracy < 0.5) accLow = 0;
  auto yAcc = [&](double a) { return plot.bottom() - plot.height() * (a - accLow) / (1 - accLow); };

  // Grid and axes.
  g.setPen(QPen(palette().mid().color(), 1, Qt::DotLine));
  for (int k = 0; k <= 4; ++k) {
    const double y = plot.bottom() - plot.height() * k / 4.0;
    g.drawLine(QPointF(plot.left(), y), QPointF(plot.right(), y));
  }
  g.setPen(palette().text().color());
  g.drawRect(plot);
  for (int k = 0; k <= 4; ++k) {
    const double y = plot.bottom() - plot.height() * k / 4.0;
    g.setPen(kLossColour);
    g.drawText(QRectF(0, y - fm.height() / 2.0, left - 6, fm.height()), Qt::AlignRight | Qt::AlignVCenter,
               QString::number(maxLoss * k / 4.0, 'f', maxLoss < 0.2 ? 3 : 2));
    g.setPen(kAccuracyColour);
    g.drawText(QRectF(plot.right() + 6, y - fm.height() / 2.0, right - 6, fm.height()), Qt::AlignLeft | Qt::AlignVCenter,
               QString::number(accLow + (1 - accLow) * k / 4.0, 'f', accLow > 0 ? 3 : 2));
  }
  g.setPen(palette().text().color());
  const int step = std::max(1, static_cast<int>(std::ceil(maxEpoch / 10.0)));
  for (int e = 0; e <= maxEpoch; e += step) {
    const double x = xOf(e);
    g.drawLine(QPointF(x, plot.bottom()), QPointF(x, plot.bottom() + 4));
    g.drawText(QRectF(x - 20, plot.bottom() + 4, 40, fm.height()), Qt::AlignHCenter | Qt::AlignTop, QString::number(e));
  }
  g.drawText(QRectF(plot.left(), plot.bottom() + 4 + fm.height(), plot.width(), fm.height()), Qt::AlignHCenter,
             tr("epoch"));
  // Legend.
  int lx = static_cast<int>(plot.left());
  auto legend = [&](const QColor& c, const QString& text) {
    const int y = top / 2 + 1;
    g.setPen(QPen(c, 2));
    g.drawLine(lx, y, lx + 18, y);
    g.setPen(palette().text().color());
    const QString shown = fm.elidedText(text, Qt::ElideRight, std::max(20, width() - lx - 24));
    g.drawText(lx + 22, y + fm.ascent() / 2 - 1, shown);
    lx += 22 + fm.horizontalAdvance(shown) + 14;
  };
  legend(kLossColour, tr("training loss"));
  legend(kAccuracyColour, tr("validation triplet accuracy"));

  if (m_best >= 0) {
    g.setPen(QPen(kBestColour, 1, Qt::DashLine));
    g.drawLine(QPointF(xOf(m_best), plot.top()), QPointF(xOf(m_best), plot.bottom()));
    g.drawText(QPointF(xOf(m_best) + 4, plot.bottom() - 4), tr("best epoch %1").arg(m_best));
  }
  if (m_points.isEmpty()) {
    g.setPen(palette().placeholderText().color());
    g.drawText(plot, Qt::AlignCenter, tr("The curves appear as the epochs finish"));
    return;
  }
  auto series = [&](const QColor& c, bool loss) {
    QPainterPath path;
    bool first = true;
    QVector<QPointF> dots;
    for (const auto& p : m_points) {
      const double v = loss ? p.loss : p.accuracy;
      if (v < 0) continue;
      const QPointF q(xOf(p.epoch), loss ? yLoss(v) : yAcc(v));
      if (first) path.moveTo(q);
      else path.lineTo(q);
      first = false;
      dots.push_back(q);
    }
    g.setPen(QPen(c, 2));
    g.setBrush(Qt::NoBrush);
    g.drawPath(path);
    g.setBrush(c);
    for (const auto& q : dots) g.drawEllipse(q, 3, 3);
  };
  series(kLossColour, true);
  series(kAccuracyColour, false);
  if (m_runningEpoch > 0) {  // the epoch in progress: its running loss, hollow
    g.setPen(QPen(kLossColour, 1.5, Qt::DashLine));
    g.setBrush(palette().base());
    const QPointF q(xOf(m_runningEpoch), yLoss(std::min(m_runningLoss, maxLoss)));
    for (auto it = m_points.rbegin(); it != m_points.rend(); ++it)
      if (it->loss >= 0 && it->epoch < m_runningEpoch) {
        g.drawLine(QPointF(xOf(it->epoch), yLoss(it->loss)), q);
        break;
      }
    g.setPen(QPen(kLossColour, 1.5));
    g.drawEllipse(q, 3.5, 3.5);
  }
}

void TrainCurveView::setRunningLoss(int epoch, double loss) {
  m_runningEpoch = epoch;
  m_runningLoss = loss;
  update();
}

// ---------------------------------------------------------------------------------------------
// TrainDialog

}  // namespace reef::ui
