#pragma once
// The live search preview: frames of the project's sources or of any image or video file, with the
// heatmap of the current search over them, the colour legend, the three steering regions and the
// current roll decision, the achieved rate, and a rubber band to draw exemplar boxes.
//
//  - PreviewView paints one frame, its colour overlay (alpha), the regions, the decision, the
//    exemplar boxes that lie on this frame and the box being drawn; a message in place of the frame
//    when there is none. Coordinates it reports are frame pixels.
//  - HeatmapLegend is the overlay's colour scale (core/search/overlay.h: fixed, [0, 1] by default).
//  - PreviewPanel holds them with the source chooser, Open file, scrub slider, play/pause, alpha,
//    and runs a HeatmapWorker (heatmap_worker.h): every frame is computed off the GUI thread, the
//    latest request wins, playback advances at the source's own rate and shows what the worker
//    manages (the achieved fps), exactly as a robot would drop frames.

#include <QElapsedTimer>
#include <QImage>
#include <QVector>
#include <QWidget>

#include <deque>

#include "core/search/steer.h"
#include "ui/heatmap_worker.h"

class QComboBox;
class QCheckBox;
class QDoubleSpinBox;
class QLabel;
class QPushButton;
class QSlider;
class QTimer;

namespace reef {
class Project;
}

namespace reef::ui {

class PreviewView : public QWidget {
  Q_OBJECT
 public:
  explicit PreviewView(QWidget* parent = nullptr);

  void setFrame(const QImage& frame);  // null: none (the message shows)
  void setOverlay(const QImage& colours);
  void setAlpha(double alpha);         // [0, 1]
  void setSteering(const RegionSums& sums, bool haveSums, Roll frameBest, Roll held, double holdLeft);
  void setMessage(const QString& message);
  void setPeak(const QPoint& framePixel, bool show);
  // Exemplar boxes on the frame shown (frame pixels; negative ones draw red).
  struct Box {
    QRect rect;
    bool negative = false;
    int rank = 0;
  };
  void setExemplarBoxes(const QVector<Box>& boxes);

  QImage frame() const { return m_frame; }
  QString message() const { return m_message; }
  // The box drawn with the mouse (frame pixels; empty when none) and setting it programmatically.
  QRect selection() const { return m_selection; }
  void setSelection(const QRect& frameRect);
  // Where the frame is painted in the widget, and the conversion of widget points to frame pixels.
  QRectF frameRect() const;
  QPointF toFrame(const QPointF& widgetPoint) const;
  QSize sizeHint() const override { return {640, 420}; }
  QSize minimumSizeHint() const override { return {320, 220}; }

 Q_SIGNALS:
  void selectionChanged(const QRect& frameRect);

 protected:
  void paintEvent(QPaintEvent* event) override;
  void mousePressEvent(QMouseEvent* event) override;
  void mouseMoveEvent(QMouseEvent* event) override;
  void mouseReleaseEvent(QMouseEvent* event) override;

 private:
  QImage m_frame, m_overlay;
  double m_alpha = 0.5;
  RegionSums m_sums;
  bool m_haveSums = false;
  Roll m_best = Roll::None, m_held = Roll::None;
  double m_holdLeft = 0;
  QString m_message;
  QPoint m_peak;
  bool m_showPeak = false;
  QVector<Box> m_boxes;
  QRect m_selection;
  QPointF m_dragStart;
  bool m_dragging = false;
};

class HeatmapLegend : public QWidget {
  Q_OBJECT
 public:
  explicit HeatmapLegend(QWidget* parent = nullptr);
  void setRange(double lo, double hi);
  double lo() const { return m_lo; }
  double hi() const { return m_hi; }
  QSize sizeHint() const override;
  QSize minimumSizeHint() const override;

 protected:
  void paintEvent(QPaintEvent* event) override;

 private:
  void rebuild();
  double m_lo = 0, m_hi = 1;
  QImage m_ramp;
};

class PreviewPanel : public QWidget {
  Q_OBJECT
 public:
  explicit PreviewPanel(QWidget* parent = nullptr);
  ~PreviewPanel() override;

  // The project (its sources fill the chooser; read through `project`, owned by the caller, on
  // the GUI thread) and its file path (the worker opens its own connection). nullptr: none.
  void setProject(Project* project, const QString& path);
  void setSearch(const QString& search, double holdSeconds);
  // Re-reads the project's sources into the chooser (after an import); the frame shown stays.
  void refreshSources();
  // The search's exemplars changed: recompute the frame on screen.
  void exemplarsChanged();
  // Shows a project source (by id) or a file; then frame 0 (or `frame`).
  bool openSource(qint64 sourceId, qint64 frame = 0);
  void openFile(const QString& path, qint64 frame = 0);
  // Asks for a frame of the current source (latest request wins).
  void showFrame(qint64 index);
  void setPlaying(bool on);
  bool isPlaying() const;
  // The overlay's colour scale: values <= lo get its first colour, >= hi its last (default 0, 1).
  void setColourRange(double lo, double hi);
  // Fit (default, remembered): each frame's scale is its own map's 2nd-98th percentile; a fixed range
  // (setColourRange, a value typed into the scale's boxes) turns it off (remembered too).
  void setColourFit(bool fit);
  bool colourFit() const;

  PreviewView* view() const { return m_view; }
  HeatmapWorker* worker() const { return m_worker; }
  const PreviewSource& source() const { return m_source; }
  qint64 currentFrame() const { return m_frameIndex; }
  // The last result shown (serial 0 before the first).
  const HeatmapFrame& lastResult() const { return m_last; }
  QString fpsText() const;
  QString statusText() const;
  // Results received since the panel was made (tests wait on it).
  quint64 resultsReceived() const { return m_results; }
  // True when the latest request has been answered (and shown).
  bool idle() const { return m_last.serial == m_requested; }
  // Heatmaps per second over the last results while playing (0 before two of them).
  double achievedFps() const;

 Q_SIGNALS:
  // The user asks to add the drawn box as an exemplar (the search panel stores it).
  void boxExemplarRequested(const reef::ui::PreviewSource& source, qint64 frame, const QRect& box, bool negative);
  void statusMessage(const QString& message);

 public:
  // Emits boxExemplarRequested for the current selection; false (with a status message) when
  // there is no box or no frame.
  bool requestBoxExemplar(bool negative);
  // Exemplar boxes to draw on frames (source id or file path, frame, box, sign, rank).
  struct KnownBox {
    qint64 sourceId = 0;
    QString file;
    qint64 frame = 0;
    QRect rect;
    bool negative = false;
    int rank = 0;
  };
  void setKnownBoxes(const QVector<KnownBox>& boxes);
  // The colour scale's spin boxes (for tests: E and K act from inside them too).
  QDoubleSpinBox* scaleLowBox() const { return m_lo; }

 protected:
  // E, Shift+E and K reach the panel's actions from inside the scale's spin boxes (which would
  // take the letters as text and ignore them: a number field has no use for them).
  bool eventFilter(QObject* watched, QEvent* event) override;

 private:
  void fillSources();
  void onResult(const HeatmapFrame& r);
  void updateBoxes();
  void tick();
  void setSource(const PreviewSource& s, qint64 frame);

  Project* m_project = nullptr;
  QString m_projectPath;
  HeatmapWorker* m_worker;
  PreviewView* m_view;
  HeatmapLegend* m_legend;
  QComboBox* m_sources;
  QPushButton* m_openButton;
  QPushButton* m_playButton;
  QPushButton* m_addButton;
  QPushButton* m_addNegativeButton;
  QSlider* m_slider;
  QSlider* m_alpha;
  QDoubleSpinBox* m_lo;
  QDoubleSpinBox* m_hi;
  QCheckBox* m_fit;  // the colour scale fitted to each frame's map (2nd-98th percentile)
  QLabel* m_frameLabel;
  QLabel* m_fpsLabel;
  QLabel* m_timingLabel;
  QLabel* m_decisionLabel;
  QTimer* m_playTimer;
  PreviewSource m_source;
  qint64 m_frameIndex = 0;
  HeatmapFrame m_last;
  quint64 m_results = 0;
  quint64 m_requested = 0;  // serial of the latest request
  std::deque<qint64> m_resultTimes;  // ms of the last results while playing
  QElapsedTimer m_clock;
  // Playback: frame = start + elapsed * fps.
  qint64 m_playStartFrame = 0;
  qint64 m_playStartMs = 0;
  Steering m_steering;
  double m_lastSteerTime = -1;
  QVector<KnownBox> m_known;
  QStringList m_files;  // files opened in this session (listed after the sources)
};

}  // namespace reef::ui
