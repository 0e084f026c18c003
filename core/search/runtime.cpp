#include "core/search/runtime.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <atomic>
#include <cctype>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <exception>
#include <limits>
#include <mutex>
#include <sstream>
#include <thread>

#include "core/search/overlay.h"
#include "core/util/error.h"
#include "core/util/fileio.h"
#include "core/util/job.h"
#include "core/video/frame_source.h"

namespace reef {

namespace {

using Clock = std::chrono::steady_clock;

bool endsWith(const std::string& s, const std::string& suffix) {
  if (s.size() < suffix.size()) return false;
  for (std::size_t i = 0; i < suffix.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(s[s.size() - suffix.size() + i])) != suffix[i]) return false;
  return true;
}

SteerOptions steerOptionsFor(const DivePack& pack, const RuntimeOptions& o) {
  SteerOptions s = pack.steer;
  if (o.holdSeconds > 0) s.holdSeconds = o.holdSeconds;
  return s;
}

}  // namespace

const OptionTable<RuntimeOptions>& RuntimeOptions::table() {
  using O = RuntimeOptions;
  static const OptionTable<O> t =
      OptionTable<O>()
          .integer("threads", &O::threads, "compute threads (0 = all cores)", 0, 4096)
          .metavar("T")
          .text("mode", &O::mode, "resnet18 execution: script (fastest), channels_last or eager", {"script", "channels_last", "eager"})
          .metavar("M")
          .text("precision", &O::precision, "resnet18 arithmetic: auto, fp32 or bf16 (default: what the pack says)",
                {"auto", "fp32", "bf16"}, /*allowEmpty=*/true)
          .metavar("P")
          .real("hold_seconds", &O::holdSeconds, "replace the pack's hold time (seconds; 0 = the pack's)", 0,
                std::numeric_limits<double>::infinity(), false, false)
          .cliFlag("hold")
          .metavar("S")
          .flag("heatmap_while_held", &O::heatmapWhileHeld, "compute heatmaps of held frames too (for overlays)")
          .cliFlag("");
  return t;
}

void RuntimeOptions::check() const { table().check(*this); }

const OptionTable<ReplayOptions>& ReplayOptions::table() {
  using O = ReplayOptions;
  static const OptionTable<O> t =
      OptionTable<O>()
          .text("csv_path", &O::csvPath, "write the decisions as CSV")
          .cliFlag("out")
          .metavar("CSV")
          .text("overlay_path", &O::overlayPath, "write an overlay video (.avi or .mp4)")
          .cliFlag("overlay")
          .metavar("VIDEO")
          .real("overlay_fps", &O::overlayFps, "the overlay video's rate (0 = the source's)", 0, 1000, false, false)
          .cliFlag("")
          .integer("max_frames", &O::maxFrames, "stop after N frames (0 = all)", 0, kOptionUnbounded)
          .real("folder_fps", &O::folderFps, "nominal frame rate of an image folder", 0, 1000, true, false)
          .cliFlag("fps")
          .metavar("F");
  return t;
}

void ReplayOptions::check() const { table().check(*this); }

std::unique_ptr<DiveRuntime> DiveRuntime::load(const std::string& packPath, const RuntimeOptions& options) {
  options.check();  // before the pack is read
  return std::make_unique<DiveRuntime>(readPackFile(packPath), options);
}

DiveRuntime::DiveRuntime(DivePack pack, const RuntimeOptions& options)
    : m_pack(std::move(pack)), m_options(options), m_steering(steerOptionsFor(m_pack, options)) {
  options.check();
  BackendOptions runtime;
  runtime.threads = options.threads;
  runtime.mode = options.mode;
  runtime.batchSize = 1;
  const std::string asked = options.precision.empty() ? m_pack.precision : options.precision;
  Precision run = resolvePrecision(asked);
  if (m_pack.model.backend != "resnet18") {
    run = Precision::FP32;
  } else if (run == Precision::BF16 && !cpuHasBf16()) {
    if (options.precision.empty()) {  // the pack's wish: this robot cannot, so fp32
      run = Precision::FP32;
      m_precisionNote = "this CPU has no bf16 instructions (avx512_bf16 or AMX): the pack asks for bf16, fp32 runs";
    } else {  // asked for here: honoured, as createBackend does
      m_precisionNote = "this CPU has no bf16 instructions (avx512_bf16 or AMX): bf16 as asked, emulated by LibTorch "
                        "(slower than fp32)";
    }
  }
  m_precision = precisionName(run);
  runtime.precision = m_precision;
  std::shared_ptr<DescriptorBackend> backend = createBackendFromBlob(m_pack.model, runtime);
  m_engine = std::make_unique<SearchEngine>(backend, m_pack.exemplars, m_pack.engine);
}

HeatmapResult DiveRuntime::heatmap(const cv::Mat& bgr) { return m_engine->heatmap(bgr); }

RuntimeOutput DiveRuntime::process(const cv::Mat& bgr, double timestamp) {
  REEF_CHECK(!bgr.empty() && bgr.type() == CV_8UC3, "dive runtime: the frame must be a non-empty BGR image");
  const bool wants = m_steering.wantsMap(timestamp) || m_options.heatmapWhileHeld;
  return wants ? process(m_engine->fitFrame(bgr), timestamp) : process(FittedFrame{}, timestamp);
}

RuntimeOutput DiveRuntime::process(const FittedFrame& fitted, double timestamp) {
  RuntimeOutput out;
  const bool wants = m_steering.wantsMap(timestamp);
  if ((wants || m_options.heatmapWhileHeld) && !fitted.square.empty()) {
    HeatmapResult r = m_engine->heatmap(fitted);
    out.heatmap = r.map;
    out.timings = r.timings;
  }
  REEF_CHECK(!wants || !out.heatmap.empty(), "dive runtime: a frame to evaluate came without its fitted image");
  out.decision = wants ? m_steering.update(timestamp, out.heatmap) : m_steering.updateWith(timestamp, Roll::None);
  return out;
}

Json ReplayReport::toJson() const {
  Json j = Json::object();
  j.set("source", source).set("precision", precision).set("frames", frames).set("evaluated", evaluated);
  Json d = Json::object();
  d.set("left", left).set("none", none).set("right", right);
  j.set("decisions", d);
  j.set("truncated", truncated);
  if (truncated) j.set("claimed_frames", claimedFrames);
  j.set("seconds", seconds);
  j.set("mean_ms", meanTimings.toJson());
  return j;
}

cv::VideoWriter openOverlayWriter(const std::string& path, double fps, cv::Size size) {
  int fourcc = 0;
  std::string codec;
  if (endsWith(path, ".avi")) {
    fourcc = cv::VideoWriter::fourcc('M', 'J', 'P', 'G');
    codec = "MJPG";
  } else if (endsWith(path, ".mp4")) {
    fourcc = cv::VideoWriter::fourcc('m', 'p', '4', 'v');
    codec = "MPEG-4 (mp4v)";
  } else {
    REEF_FAIL(path, ": the overlay video must be .avi (MJPG) or .mp4 (MPEG-4)");
  }
  cv::VideoWriter w;
  try {
    w.open(path, cv::CAP_FFMPEG, fourcc, fps > 0 ? fps : 10.0, size, true);
  } catch (const cv::Exception&) {
  }
  if (!w.isOpened()) {
    if (endsWith(path, ".mp4"))
      REEF_FAIL(path, ": no ", codec, " encoder in this OpenCV/FFmpeg build; write an .avi (MJPG) overlay instead");
    REEF_FAIL(path, ": cannot open the overlay video for writing (", codec, "; folder missing or not writable?)");
  }
  return w;
}

cv::Mat steeringOverlay(const cv::Mat& frame, const cv::Mat& heatmap, const SteerDecision& d) {
  cv::Mat out = heatmap.empty() ? frame.clone() : heatmapOverlay(frame, heatmap);
  const int W = out.cols, H = out.rows;
  for (int k = 1; k <= 2; ++k) {
    const int x = static_cast<int>(std::lround(k * W / 3.0));
    cv::line(out, {x, 0}, {x, H - 1}, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  }
  const double scale = std::max(0.4, H / 720.0);
  char text[160];
  if (d.evaluated)
    std::snprintf(text, sizeof text, "t=%.1fs  L %.0f  C %.0f  R %.0f  -> %s", d.time, d.sums.left, d.sums.centre,
                  d.sums.right, rollName(d.decision));
  else
    std::snprintf(text, sizeof text, "t=%.1fs  holding %s until %.1fs", d.time, rollName(d.decision), d.holdUntil);
  cv::putText(out, text, {8, H - 10}, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
  cv::putText(out, text, {8, H - 10}, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  if (d.decision != Roll::None) {
    const int cx = W / 2, cy = H / 2, len = W / 6 * (d.decision == Roll::Left ? -1 : 1);
    cv::arrowedLine(out, {cx, cy}, {cx + len, cy}, cv::Scalar(255, 255, 255), std::max(2, W / 200), cv::LINE_AA, 0,
                    0.3);
  }
  return out;
}

ReplayReport replay(DiveRuntime& runtime, const std::string& source, const ReplayOptions& options, JobContext& ctx) {
  options.check();
  FrameSourceOptions fo;
  fo.targetFps = 1000;  // every frame
  fo.downscale = 1.0;
  fo.folderFps = options.folderFps;
  fo.maxFrames = options.maxFrames;
  FrameSource src(source, fo);
  ReplayReport rep;
  rep.source = source;
  rep.precision = runtime.precision();
  if (!runtime.precisionNote().empty()) ctx.note(runtime.precisionNote());
  const double fps = src.info().fps > 0 ? src.info().fps : options.folderFps;
  std::ostringstream csv;
  csv << steerCsvHeader() << "\n";
  cv::VideoWriter writer;
  const bool overlay = !options.overlayPath.empty();
  if (overlay) writer = openOverlayWriter(options.overlayPath, options.overlayFps > 0 ? options.overlayFps : fps, src.frameSize());
  const auto t0 = Clock::now();
  std::int64_t computed = 0;
  // Two stages overlap: a reader thread decodes and fits the next frames (at most kAhead ahead)
  // while this thread describes the current one. The reader fits only frames that will be
  // evaluated (or all, for an overlay); the steering's hold is published to it after each frame.
  constexpr std::size_t kAhead = 2;
  struct Item {
    Frame frame;
    FittedFrame fitted;  // empty when the reader skipped the fit (a held frame)
    double decodeMs = 0;
  };
  std::mutex mu;
  std::condition_variable cv;
  std::deque<Item> queue;
  bool done = false, stop = false;
  std::exception_ptr readerError;
  std::atomic<double> fitFrom{-std::numeric_limits<double>::infinity()};
  const SearchEngine& engine = runtime.engine();
  const std::int64_t expected = src.expectedSamples();  // read here: the reader may update the source
  // OpenCV's worker pool is made by the first parallel loop and its threads inherit that thread's
  // priority: make it here, at normal priority, before the reader (nice 10) can.
  cv::parallel_for_(cv::Range(0, 2), [](const cv::Range&) {});
  std::thread reader([&] {
    // Below the descriptor's threads: on a machine whose cores the backend's thread team fills, the
    // reader works in their gaps instead of descheduling one of them (a team waits for its slowest).
    ::setpriority(PRIO_PROCESS, static_cast<id_t>(::syscall(SYS_gettid)), 10);
    try {
      while (true) {
        {
          std::unique_lock<std::mutex> lock(mu);
          cv.wait(lock, [&] { return stop || queue.size() < kAhead; });
          if (stop) break;
        }
        Item it;
        const auto td = Clock::now();
        if (!src.read(it.frame)) break;
        it.decodeMs = std::chrono::duration<double, std::milli>(Clock::now() - td).count();
        const double t = static_cast<double>(it.frame.index) / fps;
        if (overlay || t >= fitFrom.load()) it.fitted = engine.fitFrame(it.frame.image, it.decodeMs);
        std::lock_guard<std::mutex> lock(mu);
        queue.push_back(std::move(it));
        cv.notify_all();
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(mu);
      readerError = std::current_exception();
    }
    std::lock_guard<std::mutex> lock(mu);
    done = true;
    cv.notify_all();
  });
  auto stopReader = [&] {
    {
      std::lock_guard<std::mutex> lock(mu);
      stop = true;
      cv.notify_all();
    }
    reader.join();
  };
  try {
    while (true) {
      ctx.checkCancelled();
      Item it;
      {
        std::unique_lock<std::mutex> lock(mu);
        cv.wait(lock, [&] { return done || !queue.empty(); });
        if (queue.empty()) break;  // the reader is done (at the end, or on an error rethrown below)
        it = std::move(queue.front());
        queue.pop_front();
        cv.notify_all();
      }
      const Frame& f = it.frame;
      const double t = static_cast<double>(f.index) / fps;
      const bool held = !runtime.steering().wantsMap(t);
      if ((overlay || !held) && it.fitted.square.empty()) it.fitted = engine.fitFrame(f.image, it.decodeMs);
      RuntimeOutput out;
      if (overlay && held) {
        // Held frame: still show its heatmap in the overlay video.
        HeatmapResult r = runtime.engine().heatmap(it.fitted);
        out = runtime.process(FittedFrame{}, t);
        out.heatmap = r.map;
      } else {
        out = runtime.process(held ? FittedFrame{} : it.fitted, t);
      }
      fitFrom.store(out.decision.decision != Roll::None ? out.decision.holdUntil
                                                         : -std::numeric_limits<double>::infinity());
      if (!out.heatmap.empty() && out.decision.evaluated) {
        out.timings.decodeMs = it.decodeMs;
        rep.meanTimings += out.timings;
        ++computed;
      }
      ++rep.frames;
      if (out.decision.evaluated) {
        ++rep.evaluated;
        (out.decision.decision == Roll::Left ? rep.left : out.decision.decision == Roll::Right ? rep.right : rep.none)++;
      }
      csv << steerCsvLine(f.index, out.decision) << "\n";
      if (overlay) writer.write(steeringOverlay(f.image, out.heatmap, out.decision));
      ctx.report(rep.frames, expected, "steering");
    }
    stopReader();
    if (readerError) std::rethrow_exception(readerError);
  } catch (...) {
    if (reader.joinable()) stopReader();
    if (overlay) {
      writer.release();
      std::remove(options.overlayPath.c_str());
    }
    throw;
  }
  if (overlay) writer.release();
  rep.truncated = src.truncated();
  rep.claimedFrames = src.claimedFrameCount();
  if (rep.truncated)
    ctx.note(source + ": the video ended early, after " + std::to_string(rep.frames) + " of the " +
             std::to_string(rep.claimedFrames) + " frames its header claims; decisions cover what was there");
  REEF_CHECK(rep.frames > 0, source, ": no frame could be read");
  if (computed > 0) {
    const double k = 1.0 / static_cast<double>(computed);
    StageTimings& m = rep.meanTimings;
    m.decodeMs *= k;
    m.fitMs *= k;
    m.descriptorMs *= k;
    m.slidingMs *= k;
    m.upsampleMs *= k;
    m.fusionMs *= k;
  }
  rep.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  if (!options.csvPath.empty()) writeFileAtomic(options.csvPath, csv.str());
  return rep;
}

}  // namespace reef
