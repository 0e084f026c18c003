#include "ui/widget_actions.h"
#include "ui/preview_view.h"

#include <QCheckBox>

#include <QSettings>

#include <QAction>
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QLineEdit>
#include <QKeyEvent>
#include <QFileDialog>
#include <QFileInfo>
#include <QHBoxLayout>
#include <QLabel>
#include <QMouseEvent>
#include <QPainter>
#include <QPainterPath>
#include <QPushButton>
#include <QSignalBlocker>
#include <QSlider>
#include <QStyle>
#include <QTimer>
#include <QVBoxLayout>

#include <algorithm>
#include <cmath>

#include "core/project/frames.h"
#include "core/project/project.h"
#include "core/search/overlay.h"
#include "core/project/queries.h"

namespace reef::ui {

namespace {

QString rollText(Roll r) {
  switch (r) {
    case Roll::Left: return QObject::tr("roll left");
    case Roll::Right: return QObject::tr("roll right");
    case Roll::None: break;
  }
  return QObject::tr("no roll");
}

// Text with a dark backing box, readable on any frame.
void drawTag(QPainter& p, const QPointF& topLeft, const QString& text, const QColor& fg = Qt::white,
             const QColor& bg = QColor(0, 0, 0, 170)) {
  QFontMetrics fm(p.font());
  QRectF r(topLeft, QSizeF(fm.horizontalAdvance(text) + 10, fm.height() + 4));
  p.fillRect(r, bg);
  p.setPen(fg);
  p.drawText(r, Qt::AlignCenter, text);
}

}  // namespace

// --- PreviewView ------------------------------------------------------------------------------

PreviewView::PreviewView(QWidget* parent) : QWidget(parent) {
  setObjectName(QStringLiteral("previewView"));
  // A click or a box on the frame takes the focus (from the scale's spin boxes, say), so that E,
  // Shift+E and K act on it at once (E after a box once did nothing: the spin box kept the key).
  setFocusPolicy(Qt::StrongFocus);
  setMouseTracking(false);
  setCursor(Qt::CrossCursor);
  setSizePolicy(QSizePolicy::Expanding, QSizePolicy::Expanding);
}

void PreviewView::setFrame(const QImage& frame) {
  if (frame.isNull() || m_frame.size() != frame.size()) m_overlay = QImage();
  m_frame = frame;
  update();
}
void PreviewView::setOverlay(const QImage& colours) {
  m_overlay = colours;
  update();
}
void PreviewView::setAlpha(double alpha) {
  m_alpha = std::clamp(alpha, 0.0, 1.0);
  update();
}
void PreviewView::setSteering(const RegionSums& sums, bool haveSums, Roll frameBest, Roll held, double holdLeft) {
  m_sums = sums;
  m_haveSums = haveSums;
  m_best = frameBest;
  m_held = held;
  m_holdLeft = holdLeft;
  update();
}
void PreviewView::setMessage(const QString& message) {
  m_message = message;
  update();
}
void PreviewView::setPeak(const QPoint& framePixel, bool show) {
  m_peak = framePixel;
  m_showPeak = show;
  update();
}
void PreviewView::setExemplarBoxes(const QVector<Box>& boxes) {
  m_boxes = boxes;
  update();
}
void PreviewView::setSelection(const QRect& frameRect) {
  m_selection = frameRect;
  update();
  Q_EMIT selectionChanged(m_selection);
}

QRectF PreviewView::frameRect() const {
  if (m_frame.isNull()) return {};
  QSizeF s = QSizeF(m_frame.size()).scaled(QSizeF(size()) - QSizeF(8, 8), Qt::KeepAspectRatio);
  return QRectF(QPointF((width() - s.width()) / 2, (height() - s.height()) / 2), s);
}

QPointF PreviewView::toFrame(const QPointF& widgetPoint) const {
  QRectF r = frameRect();
  if (r.isEmpty()) return {};
  return {(widgetPoint.x() - r.left()) * m_frame.width() / r.width(), (widgetPoint.y() - r.top()) * m_frame.height() / r.height()};
}

void PreviewView::paintEvent(QPaintEvent*) {
  QPainter p(this);
  p.fillRect(rect(), QColor(24, 30, 36));
  if (m_frame.isNull()) {
    p.setPen(QColor(230, 230, 230));
    QRect r = rect().adjusted(24, 24, -24, -24);
    p.drawText(r, Qt::AlignCenter | Qt::TextWordWrap,
               m_message.isEmpty() ? tr("Choose a source above, or open an image or video file.") : m_message);
    return;
  }
  const QRectF fr = frameRect();
  p.setRenderHint(QPainter::SmoothPixmapTransform);
  p.drawImage(fr, m_frame);
  if (!m_overlay.isNull() && m_alpha > 0) {
    p.setOpacity(m_alpha);
    p.drawImage(fr, m_overlay);
    p.setOpacity(1.0);
  }
  const double sx = fr.width() / m_frame.width(), sy = fr.height() / m_frame.height();
  auto toWidget = [&](const QRect& r) {
    return QRectF(fr.left() + r.x() * sx, fr.top() + r.y() * sy, r.width() * sx, r.height() * sy);
  };
  p.setRenderHint(QPainter::Antialiasing);

  // The three steering regions: equal-area vertical thirds.
  if (m_haveSums) {
    const double third = fr.width() / 3;
    QPen dashed(QColor(255, 255, 255, 200), 1, Qt::DashLine);
    p.setPen(dashed);
    for (int k = 1; k <= 2; ++k) p.drawLine(QPointF(fr.left() + k * third, fr.top()), QPointF(fr.left() + k * third, fr.bottom()));
    const Roll active = m_held != Roll::None ? m_held : m_best;
    const int region = static_cast<int>(active) + 1;  // left 0, centre 1, right 2
    QRectF chosen(fr.left() + region * third, fr.top(), third, fr.height());
    p.setPen(QPen(QColor(255, 215, 0), 3));
    p.setBrush(Qt::NoBrush);
    p.drawRect(chosen.adjusted(1.5, 1.5, -1.5, -1.5));
    const double area = double(m_frame.width()) * m_frame.height() / 3.0;
    const double values[3] = {m_sums.left / area, m_sums.centre / area, m_sums.right / area};
    const QString names[3] = {tr("left"), tr("centre"), tr("right")};
    for (int k = 0; k < 3; ++k)
      drawTag(p, QPointF(fr.left() + k * third + 6, fr.top() + 6), tr("%1 %2").arg(names[k]).arg(values[k], 0, 'f', 3),
              k == region ? QColor(255, 215, 0) : Qt::white);
    // The decision, at the bottom centre.
    QString decision = rollText(active);
    if (m_held != Roll::None) decision += tr(" (held %1 s more)").arg(m_holdLeft, 0, 'f', 1);
    QFont f = p.font();
    f.setBold(true);
    f.setPointSizeF(f.pointSizeF() * 1.3);
    p.setFont(f);
    QFontMetrics fm(f);
    const QString arrow = active == Roll::Left ? QStringLiteral("\u25C0 ") : active == Roll::Right ? QStringLiteral(" \u25B6") : QString();
    const QString text = active == Roll::Left ? arrow + decision : decision + arrow;
    const double w = fm.horizontalAdvance(text) + 16;
    drawTag(p, QPointF(fr.center().x() - w / 2, fr.bottom() - fm.height() - 12), text, QColor(255, 215, 0));
    p.setFont(font());
  }
  // Exemplar boxes that lie on this frame.
  for (const Box& b : m_boxes) {
    QColor c = b.negative ? QColor(255, 70, 70) : QColor(80, 255, 120);
    p.setPen(QPen(c, 2));
    p.setBrush(Qt::NoBrush);
    QRectF r = toWidget(b.rect);
    p.drawRect(r);
    const double tagH = QFontMetrics(font()).height() + 4;
    const bool inside = r.top() - tagH < fr.top() + tagH + 8;
    drawTag(p, r.topLeft() + QPointF(inside ? 2 : 0, inside ? 2 : -tagH), (b.negative ? tr("#%1 not this") : tr("#%1")).arg(b.rank), c);
  }
  if (m_showPeak) {
    QPointF c(fr.left() + (m_peak.x() + 0.5) * sx, fr.top() + (m_peak.y() + 0.5) * sy);
    p.setPen(QPen(Qt::white, 2));
    p.drawEllipse(c, 7, 7);
    p.drawLine(c - QPointF(11, 0), c + QPointF(11, 0));
    p.drawLine(c - QPointF(0, 11), c + QPointF(0, 11));
  }
  if (!m_selection.isEmpty()) {
    p.setPen(QPen(QColor(255, 230, 0), 2, Qt::DashLine));
    p.setBrush(QColor(255, 230, 0, 40));
    QRectF r = toWidget(m_selection);
    p.drawRect(r);
    drawTag(p, r.bottomLeft() + QPointF(0, 3), tr("%1x%2 px").arg(m_selection.width()).arg(m_selection.height()),
            QColor(255, 230, 0));
  }
  if (!m_message.isEmpty()) {
    QFontMetrics fm(font());
    QRectF box(fr.left() + 8, fr.top() + fm.height() + 18, fr.width() - 16, 0);
    QRectF need = fm.boundingRect(box.toRect().adjusted(6, 0, -6, 0), Qt::TextWordWrap, m_message);
    box.setHeight(need.height() + 10);
    p.fillRect(box, QColor(120, 20, 20, 210));
    p.setPen(Qt::white);
    p.drawText(box.adjusted(6, 5, -6, -5), Qt::TextWordWrap, m_message);
  }
}

void PreviewView::mousePressEvent(QMouseEvent* event) {
  if (event->button() != Qt::LeftButton || m_frame.isNull() || !frameRect().contains(event->pos())) {
    QWidget::mousePressEvent(event);
    return;
  }
  m_dragging = true;
  m_dragStart = toFrame(event->pos());
  m_selection = QRect();
  update();
}

void PreviewView::mouseMoveEvent(QMouseEvent* event) {
  if (!m_dragging) return;
  QPointF a = m_dragStart, b = toFrame(event->pos());
  QRectF r = QRectF(a, b).normalized() & QRectF(0, 0, m_frame.width(), m_frame.height());
  m_selection = r.toRect();
  update();
}

void PreviewView::mouseReleaseEvent(QMouseEvent* event) {
  if (!m_dragging) return;
  mouseMoveEvent(event);
  m_dragging = false;
  if (m_selection.width() < 4 || m_selection.height() < 4) m_selection = QRect();
  update();
  Q_EMIT selectionChanged(m_selection);
}

// --- HeatmapLegend ----------------------------------------------------------------------------

HeatmapLegend::HeatmapLegend(QWidget* parent) : QWidget(parent) {
  setObjectName(QStringLiteral("heatmapLegend"));
  setToolTip(tr("Colour scale of the overlay: the fused cosine similarity to the exemplars "
                "(fixed on every frame; values below the range draw as its lowest colour)."));
  rebuild();
}

void HeatmapLegend::setRange(double lo, double hi) {
  m_lo = lo;
  m_hi = hi;
  rebuild();
  update();
}

void HeatmapLegend::rebuild() {
  // The same colours as the overlay: colorizeHeatmap over a ramp from lo to hi.
  cv::Mat ramp(1, 256, CV_32F);
  for (int i = 0; i < 256; ++i) ramp.at<float>(i) = static_cast<float>(m_lo + (m_hi - m_lo) * i / 255.0);
  OverlayOptions o;
  o.lo = m_lo;
  o.hi = m_hi;
  cv::Mat c = colorizeHeatmap(ramp, o);
  m_ramp = QImage(c.data, c.cols, c.rows, static_cast<int>(c.step), QImage::Format_BGR888).copy();
}

QSize HeatmapLegend::sizeHint() const {
  QFontMetrics fm(font());
  return {fm.horizontalAdvance(QStringLiteral("similarity  0.00 ")) + 200, 2 * fm.height() + 12};
}

QSize HeatmapLegend::minimumSizeHint() const {
  QFontMetrics fm(font());
  return {fm.horizontalAdvance(QStringLiteral("similarity  0.00 ")) + 120, 2 * fm.height() + 12};
}

void HeatmapLegend::paintEvent(QPaintEvent*) {
  QPainter p(this);
  QFontMetrics fm(font());
  const QString caption = tr("similarity");
  const int captionW = fm.horizontalAdvance(caption) + 8;
  const int half = fm.horizontalAdvance(QStringLiteral("0.00")) / 2 + 2;
  QRect bar(captionW + half, 3, std::max(40, width() - captionW - 2 * half - 2), fm.height() - 2);
  p.setPen(palette().color(QPalette::WindowText));
  p.drawText(QRect(0, 0, captionW, bar.bottom() + 2), Qt::AlignLeft | Qt::AlignVCenter, caption);
  p.drawImage(bar, m_ramp);
  p.setPen(palette().color(QPalette::Mid));
  p.drawRect(bar.adjusted(0, 0, -1, -1));
  p.setPen(palette().color(QPalette::WindowText));
  // Five labels where they fit, else the ends and the middle.
  const int steps = bar.width() >= 5 * (2 * half + 12) ? 4 : 2;
  for (int k = 0; k <= steps; ++k) {
    const int x = bar.left() + (bar.width() - 1) * k / steps;
    p.drawLine(x, bar.bottom(), x, bar.bottom() + 3);
    const double v = m_lo + (m_hi - m_lo) * k / steps;
    p.drawText(QRect(x - half - 6, bar.bottom() + 4, 2 * half + 12, fm.height()), Qt::AlignHCenter | Qt::AlignTop,
               QString::number(v, 'f', 2));
  }
}

// --- PreviewPanel -----------------------------------------------------------------------------

PreviewPanel::PreviewPanel(QWidget* parent) : QWidget(parent) {
  setObjectName(QStringLiteral("previewPanel"));
  m_worker = new HeatmapWorker(this);
  m_view = new PreviewView(this);
  m_legend = new HeatmapLegend(this);
  m_sources = new QComboBox(this);
  m_sources->setObjectName(QStringLiteral("previewSources"));
  m_sources->setSizeAdjustPolicy(QComboBox::AdjustToMinimumContentsLengthWithIcon);
  m_sources->setMinimumContentsLength(16);
  m_openButton = new QPushButton(tr("Open image or video..."), this);
  m_playButton = new QPushButton(this);
  m_playButton->setObjectName(QStringLiteral("previewPlay"));
  m_playButton->setCheckable(true);
  m_playButton->setIcon(style()->standardIcon(QStyle::SP_MediaPlay));
  m_playButton->setText(tr("Play"));
  m_playButton->setToolTip(tr("Play / pause (K)"));
  m_slider = new QSlider(Qt::Horizontal, this);
  m_slider->setObjectName(QStringLiteral("previewScrub"));
  m_slider->setRange(0, 0);
  m_frameLabel = new QLabel(this);
  m_frameLabel->setMinimumWidth(QFontMetrics(font()).horizontalAdvance(QStringLiteral("frame 00000 / 00000")));
  m_alpha = new QSlider(Qt::Horizontal, this);
  m_alpha->setObjectName(QStringLiteral("previewAlpha"));
  m_alpha->setRange(0, 100);
  m_alpha->setValue(50);
  m_alpha->setMaximumWidth(140);
  m_alpha->setToolTip(tr("Opacity of the heatmap over the frame"));
  m_lo = new QDoubleSpinBox(this);
  m_hi = new QDoubleSpinBox(this);
  for (QDoubleSpinBox* b : {m_lo, m_hi}) {
    b->setRange(-1.0, 2.0);
    b->setSingleStep(0.05);
    b->setDecimals(2);
    b->setToolTip(tr("Colour scale of the overlay: the similarity drawn with the first and the last colour. The "
                     "classic backend's similarities are high everywhere: raise the low end for contrast."));
  }
  {
    QSettings settings;
    m_lo->setValue(settings.value(QStringLiteral("preview/lo"), 0.0).toDouble());
    m_hi->setValue(settings.value(QStringLiteral("preview/hi"), 1.0).toDouble());
  }
  m_fit = new QCheckBox(tr("fit to frame"), this);
  m_fit->setObjectName(QStringLiteral("previewColourFit"));
  m_fit->setToolTip(tr("Fit the colour scale to each frame's own range (2nd to 98th percentile of its similarities), so "
                       "that the best places stand out; off: the fixed range in the boxes."));
  m_fpsLabel = new QLabel(this);
  m_fpsLabel->setObjectName(QStringLiteral("previewFps"));
  m_timingLabel = new QLabel(this);
  m_timingLabel->setObjectName(QStringLiteral("previewTimings"));
  m_timingLabel->setTextInteractionFlags(Qt::TextSelectableByMouse);
  m_timingLabel->setWordWrap(true);
  m_timingLabel->setSizePolicy(QSizePolicy::Ignored, QSizePolicy::Preferred);
  m_decisionLabel = new QLabel(this);
  m_decisionLabel->setObjectName(QStringLiteral("previewDecision"));
  m_addButton = new QPushButton(tr("Add as exemplar (E)"), this);
  m_addButton->setToolTip(tr("Add the box drawn on the frame as an exemplar of the search"));
  m_addNegativeButton = new QPushButton(tr("Add as negative (Shift+E)"), this);
  m_addNegativeButton->setToolTip(tr("Add the box drawn on the frame as a negative exemplar (\"not this\")"));
  m_addButton->setEnabled(false);
  m_addNegativeButton->setEnabled(false);

  auto* top = new QHBoxLayout;
  top->addWidget(new QLabel(tr("Frames of:"), this));
  top->addWidget(m_sources, 1);
  top->addWidget(m_openButton);
  auto* boxRow = new QHBoxLayout;
  auto* hint = new QLabel(tr("Drag a box on the frame, then:"), this);
  hint->setEnabled(false);
  hint->setSizePolicy(QSizePolicy::Ignored, QSizePolicy::Preferred);
  boxRow->addWidget(hint, 1);
  boxRow->addWidget(m_addButton);
  boxRow->addWidget(m_addNegativeButton);
  auto* transport = new QHBoxLayout;
  transport->addWidget(m_playButton);
  transport->addWidget(m_slider, 1);
  transport->addWidget(m_frameLabel);
  transport->addSpacing(8);
  transport->addWidget(m_fpsLabel);
  auto* overlay = new QHBoxLayout;
  overlay->addWidget(new QLabel(tr("Overlay:"), this));
  overlay->addWidget(m_alpha);
  overlay->addSpacing(8);
  overlay->addWidget(new QLabel(tr("scale"), this));
  overlay->addWidget(m_lo);
  overlay->addWidget(m_legend, 1);
  overlay->addWidget(m_hi);
  overlay->addWidget(m_fit);
  auto* info = new QHBoxLayout;
  info->addWidget(m_timingLabel, 1);
  info->addWidget(m_decisionLabel);
  auto* layout = new QVBoxLayout(this);
  layout->setContentsMargins(4, 4, 4, 4);
  layout->addLayout(top);
  layout->addWidget(m_view, 1);
  layout->addLayout(boxRow);
  layout->addLayout(transport);
  layout->addLayout(overlay);
  layout->addLayout(info);

  m_playTimer = new QTimer(this);
  m_playTimer->setTimerType(Qt::PreciseTimer);
  connect(m_playTimer, &QTimer::timeout, this, &PreviewPanel::tick);
  m_clock.start();

  connect(m_worker, &HeatmapWorker::ready, this, &PreviewPanel::onResult);
  connect(m_sources, qOverload<int>(&QComboBox::activated), this, [this](int i) {
    QVariant d = m_sources->itemData(i);
    if (d.type() == QVariant::String) openFile(d.toString());
    else openSource(d.toLongLong());
  });
  connect(m_openButton, &QPushButton::clicked, this, [this] {
    QString f = QFileDialog::getOpenFileName(
        this, tr("Open an image or a video"), QString(),
        tr("Images and videos (*.png *.jpg *.jpeg *.tif *.tiff *.bmp *.mp4 *.avi *.mov *.mkv *.PNG *.JPG *.JPEG *.MP4 *.AVI *.MOV *.MKV);;"
           "All files (*)"));
    if (!f.isEmpty()) openFile(f);
  });
  connect(m_playButton, &QPushButton::toggled, this, [this](bool on) { setPlaying(on); });
  connect(m_slider, &QSlider::valueChanged, this, [this](int v) {
    if (v == m_frameIndex) return;
    bool playing = isPlaying();
    showFrame(v);
    if (playing) {
      m_playStartFrame = v;
      m_playStartMs = m_clock.elapsed();
    }
  });
  connect(m_alpha, &QSlider::valueChanged, this, [this](int v) { m_view->setAlpha(v / 100.0); });
  // A typed range is a fixed range: fitting stops.
  auto range = [this] { setColourRange(m_lo->value(), m_hi->value()); };
  connect(m_fit, &QCheckBox::toggled, this, [this](bool on) { setColourFit(on); });
  m_worker->setColourRange(m_lo->value(), m_hi->value());
  m_legend->setRange(m_lo->value(), m_hi->value());
  setColourFit(QSettings().value(QStringLiteral("preview/colourFit"), true).toBool());
  connect(m_lo, qOverload<double>(&QDoubleSpinBox::valueChanged), this, range);
  connect(m_hi, qOverload<double>(&QDoubleSpinBox::valueChanged), this, range);
  connect(m_view, &PreviewView::selectionChanged, this, [this](const QRect& r) {
    m_addButton->setEnabled(!r.isEmpty());
    m_addNegativeButton->setEnabled(!r.isEmpty());
  });
  connect(m_addButton, &QPushButton::clicked, this, [this] { requestBoxExemplar(false); });
  connect(m_addNegativeButton, &QPushButton::clicked, this, [this] { requestBoxExemplar(true); });
  auto addAction = [this](const QString& id, const QString& text, const QKeySequence& key, std::function<void()> f) {
    addPanelAction(this, this, id, text, key, std::move(f));
  };
  addAction(QStringLiteral("preview_add"), tr("Add the box as an exemplar"), QKeySequence(tr("E")), [this] { requestBoxExemplar(false); });
  addAction(QStringLiteral("preview_add_negative"), tr("Add the box as a negative exemplar"), QKeySequence(tr("Shift+E")),
            [this] { requestBoxExemplar(true); });
  addAction(QStringLiteral("preview_play"), tr("Play / pause"), QKeySequence(tr("K")), [this] { setPlaying(!isPlaying()); });
  addAction(QStringLiteral("preview_next"), tr("Next frame"), QKeySequence(Qt::Key_Period), [this] { showFrame(m_frameIndex + 1); });
  addAction(QStringLiteral("preview_prev"), tr("Previous frame"), QKeySequence(Qt::Key_Comma), [this] { showFrame(m_frameIndex - 1); });
  m_fpsLabel->setText(tr("no heatmap yet"));
  for (QDoubleSpinBox* b : {m_lo, m_hi}) {
    b->installEventFilter(this);
    for (QLineEdit* e : b->findChildren<QLineEdit*>()) e->installEventFilter(this);
  }
}

bool PreviewPanel::eventFilter(QObject* watched, QEvent* event) {
  if (event->type() == QEvent::ShortcutOverride) {
    auto* k = static_cast<QKeyEvent*>(event);
    const bool letter = (k->modifiers() & ~(Qt::ShiftModifier | Qt::KeypadModifier)) == 0 &&
                        (k->key() == Qt::Key_E || k->key() == Qt::Key_K);
    if (letter) {
      event->ignore();  // not taken as text: the panel's shortcut fires
      return true;
    }
  }
  return QWidget::eventFilter(watched, event);
}

PreviewPanel::~PreviewPanel() { m_playTimer->stop(); }

void PreviewPanel::setProject(Project* project, const QString& path) {
  setPlaying(false);
  m_project = project;
  m_projectPath = project ? path : QString();
  m_worker->setProject(m_projectPath);
  m_source = PreviewSource();
  m_frameIndex = 0;
  m_known.clear();
  m_view->setFrame(QImage());
  m_view->setSelection(QRect());
  fillSources();
  if (m_project && m_sources->count() > 0 && m_sources->itemData(0).type() != QVariant::String)
    openSource(m_sources->itemData(0).toLongLong());
}

void PreviewPanel::setSearch(const QString& search, double holdSeconds) {
  m_worker->setSearch(search);
  SteerOptions o;
  o.holdSeconds = holdSeconds > 0 ? holdSeconds : 10.0;
  m_steering = Steering(o);
  m_lastSteerTime = -1;
  if (!m_source.path.isEmpty()) showFrame(m_frameIndex);
}

void PreviewPanel::exemplarsChanged() {
  m_worker->exemplarsChanged();
  if (!m_source.path.isEmpty() && !isPlaying()) showFrame(m_frameIndex);
}

void PreviewPanel::refreshSources() {
  fillSources();
  int i = m_source.isFile() ? m_sources->findData(m_source.path) : m_sources->findData(QVariant::fromValue<qint64>(m_source.sourceId));
  if (i >= 0) m_sources->setCurrentIndex(i);
}

void PreviewPanel::fillSources() {
  QSignalBlocker block(m_sources);
  m_sources->clear();
  if (m_project) {
    try {
      for (const SourceRow& r : listSources(*m_project)) {
        const QString path = QString::fromStdString(r.path);
        if (!sourceHasFrames(r.path)) continue;  // an ImageFolder import: no frames to preview
        m_sources->addItem(tr("#%1 %2 (%3, %4 frames)")
                               .arg(r.id)
                               .arg(QFileInfo(path).fileName(), QString::fromStdString(r.kind))
                               .arg(r.frameCount),
                           QVariant::fromValue<qint64>(r.id));
        m_sources->setItemData(m_sources->count() - 1, path, Qt::ToolTipRole);
      }
    } catch (const std::exception& e) {
      Q_EMIT statusMessage(QString::fromUtf8(e.what()));
    }
  }
  for (const QString& f : m_files) m_sources->addItem(tr("file: %1").arg(QFileInfo(f).fileName()), f);
}

bool PreviewPanel::openSource(qint64 sourceId, qint64 frame) {
  if (!m_project) return false;
  PreviewSource s;
  try {
    SourceRow r;
    if (!findSource(*m_project, sourceId, &r)) {
      Q_EMIT statusMessage(tr("No source %1 in the project.").arg(sourceId));
      return false;
    }
    s.path = QString::fromStdString(r.path);
    s.kind = QString::fromStdString(r.kind);
    s.frameCount = r.frameCount;
    s.fps = r.fps;
    s.sourceId = sourceId;
  } catch (const std::exception& e) {
    Q_EMIT statusMessage(QString::fromUtf8(e.what()));
    return false;
  }
  int i = m_sources->findData(QVariant::fromValue<qint64>(sourceId));
  if (i >= 0) m_sources->setCurrentIndex(i);
  setSource(s, frame);
  return true;
}

void PreviewPanel::openFile(const QString& path, qint64 frame) {
  if (!m_files.contains(path)) {
    m_files << path;
    m_sources->addItem(tr("file: %1").arg(QFileInfo(path).fileName()), path);
  }
  m_sources->setCurrentIndex(m_sources->findData(path));
  setSource(PreviewSource::file(path), frame);
}

void PreviewPanel::setSource(const PreviewSource& s, qint64 frame) {
  setPlaying(false);
  m_source = s;
  m_steering.reset();
  m_lastSteerTime = -1;
  m_view->setSelection(QRect());
  m_view->setFrame(QImage());
  m_view->setMessage(tr("Decoding %1 ...").arg(QFileInfo(s.path).fileName()));
  {
    QSignalBlocker block(m_slider);
    m_slider->setRange(0, static_cast<int>(std::max<qint64>(0, s.frameCount - 1)));
  }
  m_frameIndex = -1;
  showFrame(frame);
}

void PreviewPanel::showFrame(qint64 index) {
  if (m_source.path.isEmpty()) return;
  if (m_source.frameCount > 0) index = std::min(index, m_source.frameCount - 1);
  index = std::max<qint64>(0, index);
  m_frameIndex = index;
  {
    QSignalBlocker block(m_slider);
    m_slider->setValue(static_cast<int>(index));
  }
  m_frameLabel->setText(tr("frame %1 / %2").arg(index).arg(m_source.frameCount));
  m_requested = m_worker->request(m_source, index);
}

void PreviewPanel::setColourFit(bool fit) {
  {
    QSignalBlocker block(m_fit);
    m_fit->setChecked(fit);
  }
  m_worker->setColourFit(fit);
  QSettings().setValue(QStringLiteral("preview/colourFit"), fit);
  if (!fit) m_worker->setColourRange(m_lo->value(), m_hi->value());
  if (!m_source.path.isEmpty() && !isPlaying()) showFrame(m_frameIndex);
}

bool PreviewPanel::colourFit() const { return m_fit->isChecked(); }

void PreviewPanel::setColourRange(double lo, double hi) {
  if (!(hi > lo)) {
    Q_EMIT statusMessage(tr("The colour scale needs its high end above its low end."));
    return;
  }
  if (m_fit->isChecked()) {  // a fixed range: fitting stops
    QSignalBlocker block(m_fit);
    m_fit->setChecked(false);
    m_worker->setColourFit(false);
    QSettings().setValue(QStringLiteral("preview/colourFit"), false);
  }
  {
    QSignalBlocker b1(m_lo), b2(m_hi);
    m_lo->setValue(lo);
    m_hi->setValue(hi);
  }
  m_worker->setColourRange(lo, hi);
  m_legend->setRange(lo, hi);
  {
    QSettings settings;
    settings.setValue(QStringLiteral("preview/lo"), lo);
    settings.setValue(QStringLiteral("preview/hi"), hi);
  }
  if (!m_source.path.isEmpty() && !isPlaying()) showFrame(m_frameIndex);  // recoloured from the cached descriptor
}

bool PreviewPanel::isPlaying() const { return m_playTimer->isActive(); }

void PreviewPanel::setPlaying(bool on) {
  if (on && (m_source.path.isEmpty() || m_source.frameCount <= 1)) on = false;
  if (on == isPlaying()) {
    QSignalBlocker block(m_playButton);
    m_playButton->setChecked(on);
    return;
  }
  if (on) {
    if (m_frameIndex >= m_source.frameCount - 1) showFrame(0);
    m_playStartFrame = m_frameIndex;
    m_playStartMs = m_clock.elapsed();
    m_resultTimes.clear();
    const double fps = m_source.fps > 0 ? m_source.fps : 10.0;
    m_playTimer->start(std::clamp(static_cast<int>(1000.0 / fps / 2), 5, 100));
  } else {
    m_playTimer->stop();
  }
  QSignalBlocker block(m_playButton);
  m_playButton->setChecked(on);
  m_playButton->setIcon(style()->standardIcon(on ? QStyle::SP_MediaPause : QStyle::SP_MediaPlay));
  m_playButton->setText(on ? tr("Pause") : tr("Play"));
}

void PreviewPanel::tick() {
  const double fps = m_source.fps > 0 ? m_source.fps : 10.0;
  const qint64 target = m_playStartFrame + static_cast<qint64>((m_clock.elapsed() - m_playStartMs) * fps / 1000.0);
  if (m_source.frameCount > 0 && target >= m_source.frameCount) {
    showFrame(m_source.frameCount - 1);
    setPlaying(false);
    return;
  }
  if (target != m_frameIndex) showFrame(target);
}

double PreviewPanel::achievedFps() const {
  if (m_resultTimes.size() < 2) return 0;
  const double span = double(m_resultTimes.back() - m_resultTimes.front());
  return span > 0 ? 1000.0 * double(m_resultTimes.size() - 1) / span : 0;
}

QString PreviewPanel::fpsText() const { return m_fpsLabel->text(); }
QString PreviewPanel::statusText() const { return m_view->message(); }

void PreviewPanel::onResult(const HeatmapFrame& r) {
  if (!r.source.sameAs(m_source)) return;  // a result for a source no longer shown
  ++m_results;
  m_last = r;
  // What the worker learnt about the source (a video's real frame count, its rate).
  if (r.source.frameCount != m_source.frameCount || r.source.fps != m_source.fps) {
    m_source.frameCount = r.source.frameCount;
    m_source.fps = r.source.fps;
    QSignalBlocker block(m_slider);
    m_slider->setRange(0, static_cast<int>(std::max<qint64>(0, m_source.frameCount - 1)));
    m_slider->setValue(static_cast<int>(std::min(m_frameIndex, m_source.frameCount - 1)));
    m_frameLabel->setText(tr("frame %1 / %2").arg(m_frameIndex).arg(m_source.frameCount));
  }
  if (!r.error.isEmpty()) {
    setPlaying(false);
    m_view->setFrame(QImage());
    m_view->setMessage(r.error);
    m_view->setSteering({}, false, Roll::None, Roll::None, 0);
    m_fpsLabel->setText(tr("no heatmap"));
    m_timingLabel->setText(QString());
    m_decisionLabel->setText(QString());
    Q_EMIT statusMessage(r.error);
    return;
  }
  m_view->setFrame(r.frame);
  m_view->setOverlay(r.map.empty() ? QImage() : r.colours);
  if (r.fitted && !r.map.empty()) {
    // The scale this frame was drawn with, in the boxes and the legend (not stored as a fixed range).
    QSignalBlocker b1(m_lo), b2(m_hi);
    m_lo->setValue(r.lo);
    m_hi->setValue(r.hi);
    m_legend->setRange(r.lo, r.hi);
  }
  m_view->setMessage(r.searchMessage);
  m_view->setPeak(r.peak, !r.map.empty());
  updateBoxes();
  if (isPlaying()) {
    m_resultTimes.push_back(m_clock.elapsed());
    while (m_resultTimes.size() > 12) m_resultTimes.pop_front();
  }
  if (r.map.empty()) {
    m_view->setSteering({}, false, Roll::None, Roll::None, 0);
    m_fpsLabel->setText(tr("decode %1 ms, no heatmap").arg(r.timings.decodeMs, 0, 'f', 1));
    m_timingLabel->setText(QString());
    m_decisionLabel->setText(QString());
    return;
  }
  // Steering over the frames' own timestamps (the paper's hold time); a jump back restarts it.
  const double t = r.frameIndex / (m_source.fps > 0 ? m_source.fps : 10.0);
  if (t < m_lastSteerTime) m_steering.reset();
  m_lastSteerTime = t;
  SteerDecision d = m_steering.update(t, r.sums);
  const Roll held = d.decision;
  m_view->setSteering(r.sums, true, r.sums.best(), held, held != Roll::None ? d.holdUntil - t : 0);
  // Read ahead, the frame's decode and fit ran while the frame before it was described.
  const double total = r.timings.totalMs() - (r.readAhead ? r.timings.decodeMs + r.timings.fitMs : 0);
  const double fps = achievedFps();
  if (isPlaying() && fps > 0)
    m_fpsLabel->setText(tr("%1 fps achieved (%2 ms per frame)").arg(fps, 0, 'f', 1).arg(total, 0, 'f', 0));
  else
    m_fpsLabel->setText(tr("%1 ms per frame (%2 fps)").arg(total, 0, 'f', 0).arg(total > 0 ? 1000.0 / total : 0.0, 0, 'f', 1));
  const StageTimings& s = r.timings;
  m_timingLabel->setText(tr("%1 · %2 · decode %3, fit %4%10, descriptor %5%6, sliding %7, fusion %8, upsample %9 ms")
                             .arg(r.model)
                             .arg(r.exemplars == 1 ? tr("1 exemplar") : tr("%1 exemplars").arg(r.exemplars))
                             .arg(s.decodeMs, 0, 'f', 1)
                             .arg(s.fitMs, 0, 'f', 1)
                             .arg(s.descriptorMs, 0, 'f', 1)
                             .arg(r.descriptorCached ? tr(" (cached)") : QString())
                             .arg(s.slidingMs, 0, 'f', 1)
                             .arg(s.fusionMs, 0, 'f', 1)
                             .arg(s.upsampleMs, 0, 'f', 1)
                             .arg(r.readAhead ? tr(" (read ahead)") : QString()));
  m_decisionLabel->setText(tr("<b>%1</b> · peak %2").arg(rollText(held != Roll::None ? held : r.sums.best())).arg(r.peakValue, 0, 'f', 2));
}

void PreviewPanel::setKnownBoxes(const QVector<KnownBox>& boxes) {
  m_known = boxes;
  updateBoxes();
}

void PreviewPanel::updateBoxes() {
  QVector<PreviewView::Box> on;
  for (const KnownBox& k : m_known) {
    const bool same = m_source.isFile() ? (!k.file.isEmpty() && k.file == m_source.path)
                                        : (k.sourceId != 0 && k.sourceId == m_source.sourceId);
    if (same && k.frame == m_last.frameIndex && !k.rect.isEmpty()) on.push_back({k.rect, k.negative, k.rank});
  }
  m_view->setExemplarBoxes(on);
}

bool PreviewPanel::requestBoxExemplar(bool negative) {
  const QRect box = m_view->selection();
  if (box.isEmpty() || m_view->frame().isNull()) {
    Q_EMIT statusMessage(tr("Draw a box on the frame first (drag with the mouse)."));
    return false;
  }
  Q_EMIT boxExemplarRequested(m_source, m_last.frameIndex, box, negative);
  m_view->setSelection(QRect());
  return true;
}

}  // namespace reef::ui
