#pragma once
// The live preview's worker: decodes frames and computes their heatmaps OFF the GUI thread, with
// its own read-only project connection, its own descriptor backend and its own SearchEngine
// (core/search/engine.h; engines are not thread-safe, so this one never leaves the worker).
//
// Latest frame wins: there is one request slot; a request that arrives while the worker is busy
// replaces the one still waiting (counted in dropped()), so a slow frame never builds a queue and
// the GUI never waits. Results come back on the GUI thread through ready().
//
// Reading ahead: when the last two requests of a source step forward by at most 8 frames (playing,
// stepping), the next frame at that step is decoded and fitted into the engine's square on a thread
// of its own while the backend describes the current one, as `steer` does (HeatmapFrame::readAhead
// says a result used it). A request for any other frame waits for that read, then reads its own.
//
// Caching: the last decoded frame and its descriptor grid are kept, so a change of the exemplars,
// their ranks, weights or signs (exemplarsChanged()) recomputes only the cheap part (sliding cosine,
// fusion, upsampling) for the frame on screen. The backend is reopened only when the search's model
// changes. Every failure (a file that does not decode, a video that ends before its header's frame
// count, a search without a positive exemplar, a missing model) becomes a message in the result.

#include <QImage>
#include <QObject>
#include <QString>

#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <optional>
#include <thread>

#include <opencv2/core.hpp>

#include "core/search/engine.h"
#include "core/search/steer.h"

namespace reef::ui {

// What the preview shows: one of the project's sources or any file.
struct PreviewSource {
  QString path;
  QString kind;            // "video", "image_folder" (project sources) or "image" (one still)
  qint64 sourceId = 0;     // the project's source id; 0 for a file opened from disk
  qint64 frameCount = 0;   // as far as known (project: sources.frame_count); 0 = ask the file
  double fps = 0;          // native rate; 0 = ask the file (image folders and stills: 10)

  bool isFile() const { return sourceId == 0; }
  bool sameAs(const PreviewSource& o) const { return path == o.path && kind == o.kind && sourceId == o.sourceId; }
  // "video" for a path that is not an image file name, else "image".
  static PreviewSource file(const QString& path);
};

struct HeatmapFrame {
  quint64 serial = 0;          // of the request it answers
  PreviewSource source;        // with frameCount / fps as found by the worker
  qint64 frameIndex = -1;
  QImage frame;                // the decoded frame (null when it failed)
  QString error;               // why there is no frame (decode failure, video ended early)
  cv::Mat map;                 // CV_32F heatmap of the frame's size (empty when none)
  QImage colours;              // the map through the overlay's colour scale (ARGB32, opaque)
  QString searchMessage;       // why there is no heatmap (no exemplar, only negatives, model error)
  StageTimings timings;        // decode + fit + descriptor (0 when cached) + sliding + fusion + upsample
  bool descriptorCached = false;
  bool readAhead = false;      // decoded and fitted while the frame before it was described
  RegionSums sums;             // the three steering regions of the map
  QString model;               // model the heatmap came from
  int exemplars = 0;           // exemplars fused
  double peakValue = 0;        // the map's maximum and where it lies (frame pixels)
  QPoint peak;
  double lo = 0, hi = 1;        // the colour scale `colours` was drawn with
  bool fitted = false;          // lo / hi fitted to this map
};

class HeatmapWorker : public QObject {
  Q_OBJECT
 public:
  explicit HeatmapWorker(QObject* parent = nullptr);
  ~HeatmapWorker() override;

  // The project (empty: none; sources still decode, but there is no search) and the search to run.
  void setProject(const QString& path);
  void setSearch(const QString& search);
  QString search() const { return m_searchName; }
  // The search's exemplars or settings changed in the project: the next result uses the new ones.
  void exemplarsChanged();
  // The colour scale of HeatmapFrame::colours (see core/search/overlay.h; default [0, 1]).
  void setColourRange(double lo, double hi);
  // Fit: each frame's colour scale is the 2nd to 98th percentile of its own map (robustRange);
  // the range used comes back in HeatmapFrame::lo / hi.
  void setColourFit(bool fit);
  // Reading ahead on (the default) or off (for side-by-side measurement: tests/bench/workbench).
  void setReadAhead(bool on);
  // Asks for frame `index` of `source`. Replaces a request not yet started (latest wins). Returns
  // the request's serial (results carry it).
  quint64 request(const PreviewSource& source, qint64 index);
  // Requests replaced before the worker started them, since construction.
  quint64 dropped() const;
  // True while a request is waiting or being computed.
  bool busy() const;

 Q_SIGNALS:
  void ready(const reef::ui::HeatmapFrame& result);

 private:
  struct Request {
    quint64 serial = 0;
    PreviewSource source;
    qint64 index = 0;
  };
  void run();

  mutable std::mutex m_mutex;
  std::condition_variable m_wake;
  std::optional<Request> m_pending;
  bool m_working = false;
  bool m_stop = false;
  quint64 m_serial = 0;
  quint64 m_dropped = 0;
  std::string m_projectPath;
  std::string m_search = "default";
  quint64 m_specGeneration = 1;  // bumped by every change of project, search or exemplars
  double m_lo = 0.0, m_hi = 1.0;
  bool m_fit = false;
  bool m_readAhead = true;
  QString m_searchName = QStringLiteral("default");
  std::thread m_thread;
};

}  // namespace reef::ui
