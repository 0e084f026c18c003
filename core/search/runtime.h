#pragma once
// The dive-pack runtime: the small C++ API a robot (e.g. a ROS node) calls. It needs the pack file
// only — no project, no weights file, no Qt. Typical use in a camera callback:
//
//   #include "core/search/runtime.h"
//   auto rt = reef::DiveRuntime::load("reef.pack");            // once; throws reef::Error
//   ...
//   reef::RuntimeOutput out = rt->process(bgr, stampSeconds);   // per frame (BGR CV_8UC3, any size)
//   if (out.decision.evaluated) publishRoll(out.decision.decision);  // Roll::Left / None / Right
//   // out.heatmap: CV_32F at the frame's size (empty when the frame was skipped during a hold)
//
// process() follows the steering state machine of core/search/steer.h: while a roll is held (the
// pack's hold time, 10 s by default) frames are not evaluated and, unless
// RuntimeOptions::heatmapWhileHeld, no heatmap is computed for them (the paper's robot rolled and did
// not look). Not thread-safe: call from one thread (or guard it).
//
// replay() runs the runtime over a video or an image folder (core/video FrameSource) at the
// source's timestamps (frame index / fps; image folders at FrameSourceOptions::folderFps) and writes
// a CSV of decisions (steerCsvHeader()) and optionally an overlay video.

#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include <memory>
#include <string>

#include "core/search/engine.h"
#include "core/search/pack.h"
#include "core/search/steer.h"
#include "core/util/json.h"
#include "core/util/options.h"

namespace reef {

class JobContext;

struct RuntimeOptions {
  int threads = 0;              // compute threads (0 = all cores)
  std::string mode = "script";  // resnet18 execution mode (script, channels_last, eager)
  // "auto", "fp32", "bf16"; "" = what the pack says (a pack's bf16 runs fp32 on a CPU without bf16;
  // a bf16 asked for here is honoured, emulated, with a note).
  std::string precision;
  double holdSeconds = 0;       // > 0 replaces the pack's hold time
  bool heatmapWhileHeld = false;  // compute heatmaps of held frames too (for overlays)
  static const OptionTable<RuntimeOptions>& table();  // each field bound once
  void check() const;  // the first bad field, as an OptionError whose message starts with its key
};

struct RuntimeOutput {
  cv::Mat heatmap;          // CV_32F, frame size; empty when not computed
  SteerDecision decision;
  StageTimings timings;     // zeros when not computed
};

class DiveRuntime {
 public:
  // Reads and checks a pack file (parsePack) and builds its backend. reef::Error naming the file.
  static std::unique_ptr<DiveRuntime> load(const std::string& packPath, const RuntimeOptions& options = {});
  DiveRuntime(DivePack pack, const RuntimeOptions& options = {});

  // One camera frame at `timestamp` seconds (non-decreasing). reef::Error for an empty/non-BGR
  // frame or a timestamp going backwards.
  RuntimeOutput process(const cv::Mat& bgr, double timestamp);
  // The same for a frame already fitted (engine().fitFrame, e.g. on a reader thread while the
  // previous frame was described): what replay() does, so decode and fit overlap the descriptor.
  RuntimeOutput process(const FittedFrame& fitted, double timestamp);
  // The heatmap alone (no steering state change).
  HeatmapResult heatmap(const cv::Mat& bgr);

  const DivePack& pack() const { return m_pack; }
  SearchEngine& engine() { return *m_engine; }
  Steering& steering() { return m_steering; }
  const RuntimeOptions& options() const { return m_options; }
  // The resnet18 arithmetic that runs ("fp32" or "bf16"; always "fp32" for classic packs), and why
  // it is not what was asked when it is not ("" otherwise).
  const std::string& precision() const { return m_precision; }
  const std::string& precisionNote() const { return m_precisionNote; }

 private:
  DivePack m_pack;
  RuntimeOptions m_options;
  std::unique_ptr<SearchEngine> m_engine;
  Steering m_steering;
  std::string m_precision, m_precisionNote;
};

struct ReplayOptions {
  std::string csvPath;       // "" = no CSV
  std::string overlayPath;   // "" = none; .avi (MJPG) always works, .mp4 needs an mp4v/avc1 encoder
  double overlayFps = 0;     // 0 = the source's rate
  std::int64_t maxFrames = 0;  // 0 = all
  double folderFps = 10.0;   // nominal rate of image folders
  static const OptionTable<ReplayOptions>& table();  // each field bound once
  void check() const;  // the first bad field, as an OptionError whose message starts with its key
};

struct ReplayReport {
  std::string source;
  std::string precision;     // what ran (DiveRuntime::precision)
  std::int64_t frames = 0, evaluated = 0;
  std::int64_t left = 0, none = 0, right = 0;  // decisions taken on evaluated frames
  bool truncated = false;    // the video ended before the frame count in its header
  std::int64_t claimedFrames = 0;
  double seconds = 0;        // wall time
  StageTimings meanTimings;  // over frames whose heatmap was computed
  Json toJson() const;
};

// Replays `source` (video file or image folder) through the runtime. Writes the CSV / overlay
// atomically enough to be useful: the CSV via writeFileAtomic at the end, the overlay as it goes
// (removed on failure). reef::Error naming the file for an unreadable source, an overlay path
// whose codec is missing ("... .mp4: no MPEG-4 encoder in this OpenCV build; use .avi"), an image
// of a folder that fails to decode. A video that ends early is not an error: the report says so
// (truncated, claimedFrames) and ctx.note() tells.
ReplayReport replay(DiveRuntime& runtime, const std::string& source, const ReplayOptions& options, JobContext& ctx);

// The overlay frame of a replay: heatmap colours with legend, the two region borders, the
// region sums and the decision in effect.
cv::Mat steeringOverlay(const cv::Mat& frame, const cv::Mat& heatmap, const SteerDecision& decision);

// Opens a cv::VideoWriter for `path` (.avi: MJPG; .mp4: mp4v) or throws a clear reef::Error.
cv::VideoWriter openOverlayWriter(const std::string& path, double fps, cv::Size size);

}  // namespace reef
