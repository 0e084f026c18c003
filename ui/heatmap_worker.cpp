#include "ui/heatmap_worker.h"

#include <QFileInfo>
#include <QMetaObject>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <algorithm>
#include <chrono>
#include <future>
#include <memory>

#include "core/project/frames.h"
#include "core/project/project.h"
#include "core/project/search_service.h"
#include "core/search/overlay.h"
#include "core/util/error.h"
#include "core/video/frame_source.h"
#include "ui/compute_settings.h"

namespace reef::ui {

PreviewSource PreviewSource::file(const QString& path) {
  PreviewSource s;
  s.path = path;
  s.kind = isImageFileName(QFileInfo(path).fileName().toStdString()) ? QStringLiteral("image") : QStringLiteral("video");
  return s;
}

namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

// Random access to the frames of one source for scrubbing and playing. Videos keep one open
// core/video VideoFrameReader (reads on for playback, grabs over short gaps, seeks otherwise); it
// corrects the frame count when a video ends before its header says. Image folders and stills go
// through readSourceFrame / readImageFile. Errors are reef::Error naming the file.
class FrameCursor {
 public:
  explicit FrameCursor(PreviewSource source) : m_source(std::move(source)) {
    const std::string path = m_source.path.toStdString();
    if (m_source.kind == QLatin1String("video")) {
      m_video = std::make_unique<VideoFrameReader>(path);
      if (m_source.frameCount <= 0) m_source.frameCount = m_video->frameCountClaimed();
      if (m_source.fps <= 0) m_source.fps = m_video->fps();
      if (m_source.frameCount <= 0) m_source.frameCount = 1;  // unknown: grows as frames decode
    } else if (m_source.kind == QLatin1String("image")) {
      m_source.frameCount = 1;
    }
    if (!(m_source.fps > 0 && m_source.fps < 1000)) m_source.fps = 10.0;
  }
  const PreviewSource& source() const { return m_source; }

  cv::Mat read(qint64 index) {
    const std::string path = m_source.path.toStdString();
    if (m_source.kind == QLatin1String("image")) {
      REEF_CHECK(index == 0, path, ": a still image has only frame 0");
      return readImageFile(path);
    }
    if (m_source.kind == QLatin1String("image_folder")) return readSourceFrame(path, "image_folder", index);
    REEF_CHECK(m_video, path, ": not a video");
    cv::Mat frame;
    std::int64_t present = 0;
    if (!m_video->read(index, frame, &present)) {
      const qint64 claimed = m_source.frameCount;
      m_source.frameCount = std::max<qint64>(1, present);
      REEF_FAIL(path, ": the video ends after ", present, " frames (its header says ", claimed, "); there is no frame ",
                index);
    }
    if (index + 1 > m_source.frameCount) m_source.frameCount = index + 1;
    return frame;
  }

 private:

  PreviewSource m_source;
  std::unique_ptr<VideoFrameReader> m_video;  // videos only
};

QImage toQImage(const cv::Mat& bgr) {
  QImage img(bgr.data, bgr.cols, bgr.rows, static_cast<int>(bgr.step), QImage::Format_BGR888);
  return img.convertToFormat(QImage::Format_RGB32);  // a deep copy in the format painting likes
}

// The frame the worker expects to be asked for next, read and fitted into the engine's square on a
// thread of its own while the worker describes the frame before it (as `steer` and DiveRuntime's
// replay do). The cursor belongs to that thread until the worker takes the result.
struct Ahead {
  cv::Mat frame;
  double decodeMs = 0;
  FittedFrame fitted;      // empty when no engine was there to say how to fit
  bool failed = false;     // the read failed: the worker reads it again itself and reports why
};
struct Prefetch {
  PreviewSource source;
  qint64 index = -1;
  int size = 0;            // the square it was fitted into (0: not fitted)
  FitMode mode = FitMode::Letterbox;
  std::future<Ahead> result;
  bool pending() const { return result.valid(); }
};

// Frames the preview reads ahead: the step between the last two requests of one source when it is
// forward and short (playing, or stepping with the arrow keys); anything else is a seek.
constexpr qint64 kMaxPrefetchStep = 8;

}  // namespace

HeatmapWorker::HeatmapWorker(QObject* parent) : QObject(parent) {
  m_thread = std::thread([this] { run(); });
}

HeatmapWorker::~HeatmapWorker() {
  {
    std::lock_guard<std::mutex> lock(m_mutex);
    m_stop = true;
    m_pending.reset();
  }
  m_wake.notify_all();
  m_thread.join();
}

void HeatmapWorker::setProject(const QString& path) {
  std::lock_guard<std::mutex> lock(m_mutex);
  m_projectPath = path.toStdString();
  ++m_specGeneration;
}

void HeatmapWorker::setSearch(const QString& search) {
  std::lock_guard<std::mutex> lock(m_mutex);
  m_searchName = search;
  m_search = search.toStdString();
  ++m_specGeneration;
}

void HeatmapWorker::exemplarsChanged() {
  std::lock_guard<std::mutex> lock(m_mutex);
  ++m_specGeneration;
}

void HeatmapWorker::setColourRange(double lo, double hi) {
  std::lock_guard<std::mutex> lock(m_mutex);
  m_lo = lo;
  m_hi = hi;
}

void HeatmapWorker::setColourFit(bool fit) {
  std::lock_guard<std::mutex> lock(m_mutex);
  m_fit = fit;
}

void HeatmapWorker::setReadAhead(bool on) {
  std::lock_guard<std::mutex> lock(m_mutex);
  m_readAhead = on;
}

quint64 HeatmapWorker::request(const PreviewSource& source, qint64 index) {
  quint64 serial;
  {
    std::lock_guard<std::mutex> lock(m_mutex);
    if (m_pending) ++m_dropped;
    serial = ++m_serial;
    m_pending = Request{serial, source, index};
  }
  m_wake.notify_one();
  return serial;
}

quint64 HeatmapWorker::dropped() const {
  std::lock_guard<std::mutex> lock(m_mutex);
  return m_dropped;
}

bool HeatmapWorker::busy() const {
  std::lock_guard<std::mutex> lock(m_mutex);
  return m_working || m_pending.has_value();
}

void HeatmapWorker::run() {
  std::unique_ptr<Project> project;
  std::string openPath;
  std::unique_ptr<FrameCursor> cursor;
  // The engine and what it was built from.
  std::shared_ptr<DescriptorBackend> backend;
  std::string backendModel;
  std::unique_ptr<SearchEngine> engine;
  quint64 engineGeneration = 0;
  QString engineMessage, engineModel;
  // The last frame and its descriptor.
  PreviewSource frameSource;
  qint64 frameIndex = -1;
  cv::Mat frame;
  double frameDecodeMs = 0;
  std::optional<FrameDescriptor> descriptor;
  std::string descriptorKey;
  FittedFrame fitted;  // the frame in the engine's square, when the read-ahead fitted it
  int fittedSize = 0;
  FitMode fittedMode = FitMode::Letterbox;
  Prefetch ahead;
  Ahead held;  // the read-ahead's frame, until a request takes it
  PreviewSource heldSource;
  qint64 heldIndex = -1;
  int heldSize = 0;
  FitMode heldMode = FitMode::Letterbox;
  qint64 lastIndex = -1;
  PreviewSource lastSource;
  // Starts reading (and fitting) frame `index` of the cursor's source on a thread of its own.
  const auto readAhead = [&](qint64 index, int size, FitMode mode) {
    ahead.source = cursor->source();
    ahead.index = index;
    ahead.size = size;
    ahead.mode = mode;
    FrameCursor* c = cursor.get();
    ahead.result = std::async(std::launch::async, [c, index, size, mode] {
      Ahead a;
      try {
        const auto t0 = Clock::now();
        a.frame = c->read(index);
        a.decodeMs = msSince(t0);
        const auto t1 = Clock::now();
        a.fitted.fit = FrameFit::make(a.frame.cols, a.frame.rows, size, mode);
        a.fitted.square = a.fitted.fit.apply(a.frame);
        a.fitted.fitMs = msSince(t1);
        a.fitted.decodeMs = a.decodeMs;
      } catch (...) {
        a = Ahead();
        a.failed = true;
      }
      return a;
    });
  };

  for (;;) {
    Request req;
    std::string path, search;
    quint64 generation;
    double lo, hi;
    bool fit = false, readAheadOn = true;
    {
      std::unique_lock<std::mutex> lock(m_mutex);
      m_working = false;
      m_wake.wait(lock, [this] { return m_stop || m_pending.has_value(); });
      if (m_stop) return;
      req = std::move(*m_pending);
      m_pending.reset();
      m_working = true;
      path = m_projectPath;
      search = m_search;
      generation = m_specGeneration;
      lo = m_lo;
      hi = m_hi;
      fit = m_fit;
      readAheadOn = m_readAhead;
    }
    HeatmapFrame out;
    out.serial = req.serial;
    out.source = req.source;
    out.frameIndex = req.index;

    // 1. The frame (cached when it is the one on screen, or read ahead while the last was described).
    bool haveFrame = false;
    if (ahead.pending()) {
      held = ahead.result.get();  // the cursor is the worker's again
      heldSource = ahead.source;
      heldIndex = held.failed ? -1 : ahead.index;
      heldSize = ahead.size;
      heldMode = ahead.mode;
    }
    if (frameIndex == req.index && frameSource.sameAs(req.source) && !frame.empty()) {
      haveFrame = true;
    } else if (heldIndex == req.index && heldSource.sameAs(req.source)) {
      descriptor.reset();
      frame = held.frame;
      frameDecodeMs = held.decodeMs;
      frameSource = req.source;
      frameIndex = req.index;
      fitted = held.fitted;
      fittedSize = fitted.square.empty() ? 0 : heldSize;
      fittedMode = heldMode;
      held = Ahead();
      heldIndex = -1;
      out.readAhead = true;
      haveFrame = true;
    } else {
      descriptor.reset();
      fitted = FittedFrame();
      fittedSize = 0;
      try {
        if (!cursor || !cursor->source().sameAs(req.source)) {
          cursor.reset();
          cursor = std::make_unique<FrameCursor>(req.source);
        }
        auto t0 = Clock::now();
        frame = cursor->read(req.index);
        frameDecodeMs = msSince(t0);
        frameSource = req.source;
        frameIndex = req.index;
        haveFrame = true;
      } catch (const std::exception& e) {
        frame.release();
        frameIndex = -1;
        out.error = QString::fromUtf8(e.what());
      } catch (...) {
        frame.release();
        frameIndex = -1;
        out.error = QStringLiteral("%1: cannot decode frame %2").arg(req.source.path).arg(req.index);
      }
    }
    const qint64 step = lastSource.sameAs(req.source) ? req.index - lastIndex : 0;
    lastSource = req.source;
    lastIndex = req.index;
    if (cursor && cursor->source().sameAs(req.source)) out.source = cursor->source();
    if (!haveFrame) {
      QMetaObject::invokeMethod(this, [this, out] { Q_EMIT ready(out); }, Qt::QueuedConnection);
      continue;
    }
    out.frame = toQImage(frame);
    out.timings.decodeMs = frameDecodeMs;

    // 2. The engine for the current search (rebuilt when the project, search or exemplars changed).
    if (engineGeneration != generation) {
      engineGeneration = generation;
      engine.reset();
      engineMessage.clear();
      try {
        if (path.empty()) {
          project.reset();
          openPath.clear();
          REEF_FAIL("open a project to compute heatmaps of its searches");
        }
        if (!project || openPath != path) {
          project.reset();
          project = Project::open(path, OpenMode::ReadOnly);
          openPath = path;
        }
        const auto exemplars = listExemplars(*project, search);
        REEF_CHECK(!exemplars.empty(), "search '", search,
                   "' has no exemplars yet: press E on a sequence in the workbench, or draw a box here");
        REEF_CHECK(std::any_of(exemplars.begin(), exemplars.end(), [](const Exemplar& e) { return !e.negative; }),
                   "search '", search, "' has only negative exemplars: add a positive one");
        const SearchSpec spec = loadSearchSpec(*project, search);
        BackendOptions runtime;
        runtime.precision = precisionSetting();  // Tools > ResNet18 precision
        const std::string wanted = spec.model.name + "@" + runtime.precision;
        if (!backend || backendModel != wanted) {
          backend.reset();
          backendModel.clear();
          descriptor.reset();
          backend = openSearchBackend(*project, spec.model, runtime);
          backendModel = wanted;
        }
        engine = std::make_unique<SearchEngine>(backend, describeExemplars(*backend, spec.inputs()), spec.engineSettings());
        engineModel = QString::fromStdString(spec.model.name);
      } catch (const std::exception& e) {
        engine.reset();
        engineMessage = QString::fromUtf8(e.what());
      }
    }
    out.model = engineModel;
    if (!engine) {
      out.searchMessage = engineMessage;
      QMetaObject::invokeMethod(this, [this, out] { Q_EMIT ready(out); }, Qt::QueuedConnection);
      continue;
    }

    // 3. The heatmap: the frame's descriptor once per frame (and fit), the rest every time. While
    //    the backend describes it, the next frame is read and fitted (readAhead).
    try {
      const EngineSettings& es = engine->settings();
      const std::string key = backendModel + "/" + fitModeName(es.fit) + "/" + std::to_string(es.size);
      if (!descriptor || descriptorKey != key) {
        if (readAheadOn && step > 0 && step <= kMaxPrefetchStep && cursor && cursor->source().sameAs(req.source) &&
            req.index + step < cursor->source().frameCount)
          readAhead(req.index + step, es.size, es.fit);
        if (fittedSize == es.size && fittedMode == es.fit && !fitted.square.empty()) {
          descriptor = engine->describeFitted(fitted);
        } else {
          descriptor = engine->describeFrame(frame);
          out.readAhead = false;  // fitted here after all (the engine's square changed): not overlapped
        }
        descriptorKey = key;
        out.descriptorCached = false;
      } else {
        out.descriptorCached = true;
      }
      HeatmapResult r = engine->heatmap(*descriptor);
      out.timings = r.timings;
      out.timings.decodeMs = frameDecodeMs;
      if (out.descriptorCached) out.timings.fitMs = out.timings.descriptorMs = 0;
      out.map = r.map;
      out.exemplars = static_cast<int>(engine->exemplars().size());
      OverlayOptions o;
      if (fit) std::tie(lo, hi) = robustRange(r.map);
      o.lo = lo;
      o.hi = hi;
      out.lo = lo;
      out.hi = hi;
      out.fitted = fit;
      out.colours = toQImage(colorizeHeatmap(r.map, o));
      out.sums = regionSums(r.map);
      double mx = 0;
      cv::Point at;
      cv::minMaxLoc(r.map, nullptr, &mx, nullptr, &at);
      out.peakValue = mx;
      out.peak = QPoint(at.x, at.y);
    } catch (const std::exception& e) {
      out.map.release();
      out.searchMessage = QString::fromUtf8(e.what());
    }
    QMetaObject::invokeMethod(this, [this, out] { Q_EMIT ready(out); }, Qt::QueuedConnection);
  }
}

}  // namespace reef::ui
