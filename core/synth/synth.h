#pragma once
// A procedural underwater reef video with ground truth: the demo and the test bed of every stage.
//
// The world is a seabed plane (world units = pixels of the world texture at zoom 1) tiled with
// regions of kSynthClassCount visually distinct classes. A virtual camera looks down at it through a
// homography (translation, rotation, zoom, tilt); each frame gets lighting flicker, blur, turbidity
// and suspended particles. Everything is a pure function of (SynthOptions, frame index): two calls
// with the same options give bit-identical frames.
//
// The seabed content at a world point depends only on the seed, and the camera path of frame i only
// on the options other than `frames`: a shorter video with the same options is (up to sub-pixel
// resampling differences) a prefix of a longer one. No std:: random distributions are used (their
// output is implementation-defined) and the result does not depend on OpenCV's thread count.
//
// Looks: sand = pale beige, fine ripples, almost no texture; branching coral = pink/violet forking
// strokes on purple ground; brain coral = ochre domes with meandering valleys; table coral = green
// tiers of plates with radial spokes, rings and corallites; rubble = small grey Voronoi stones with
// dark cracks; open water = deep blue, smooth gradient. Regions are warped Voronoi cells of about
// 230 world px; every 3 x 2 block of cells holds each class once, so all classes recur.

#include <opencv2/core.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "core/util/job.h"

#include "core/util/options.h"

namespace reef {

// Ground-truth classes. The ids are the pixel values of the masks.
enum class SynthClass : std::uint8_t {
  Sand = 0,
  BranchingCoral = 1,
  BrainCoral = 2,
  TableCoral = 3,
  Rubble = 4,
  OpenWater = 5,
};
constexpr int kSynthClassCount = 6;
// "sand", "branching_coral", ... (stable, used in classes.csv and labels files).
// Throws reef::Error for an id outside [0, kSynthClassCount).
const char* synthClassName(int id);

struct SynthOptions {
  std::uint64_t seed = 1;      // every random choice derives from it
  int frames = 150;            // number of frames, in [2, 100000]
  int width = 640;             // frame size in pixels, each in [128, 4096]
  int height = 480;
  double fps = 10.0;           // frame rate written into the video, in (0, 240]
  double speed = 6.0;          // mean camera translation in world px per frame, in [0, 100]
  bool particles = true;       // suspended particles (not part of the masks)
  bool flicker = true;         // caustic / exposure flicker
  double turbidity = 0.25;     // 0 = clear water, 1 = opaque haze
  double blur = 0.6;           // Gaussian blur sigma in px (0 = none), in [0, 20]

  // Each field bound once (core/util/options.h): the CLI's options, options.json, the checks.
  static const OptionTable<SynthOptions>& table();
  // The first bad field, as an OptionError whose message starts with its key.
  void check() const;
  Json toJson() const;
};

struct SynthFrame {
  cv::Mat bgr;    // CV_8UC3, height x width
  cv::Mat mask;   // CV_8UC1, class id per pixel (SynthClass)
  // Maps world (seabed) coordinates to frame pixel coordinates (homogeneous, 3x3).
  cv::Matx33d worldToFrame;
  // CV_8UC1, 255 where a suspended particle visibly covers the pixel (particles are not in `mask`);
  // all zero when options.particles is off.
  cv::Mat particleMask;
};

class SynthReef {
 public:
  // Builds the world and the camera path (about 1 s of CPU for the default options; the world is
  // the union of the frames' footprints, and the path turns back beyond ~1400 world px from the
  // start, so it stays bounded for long videos). Throws reef::Error for bad options.
  explicit SynthReef(const SynthOptions& options);
  const SynthOptions& options() const { return m_options; }
  // Renders frame i (0 <= i < frames; otherwise throws reef::Error). Thread-safe (const).
  SynthFrame frame(int index) const;
  // Maps a pixel of frame `from` to where the same seabed point appears in frame `to`.
  cv::Point2d transfer(int from, int to, cv::Point2d p) const;
  cv::Matx33d worldToFrame(int index) const;

  // Maps a frame pixel to the seabed (inverse of worldToFrame).
  cv::Point2d frameToWorld(int index, cv::Point2d p) const;
  // Ground-truth class at any seabed point (also outside the rendered world): the value the masks
  // show wherever that point is seen.
  SynthClass worldClass(cv::Point2d world) const;
  // The rendered part of the world: albedo (CV_8UC3) and class map (CV_8UC1); pixel (x, y) is the
  // world point worldOrigin() + (x, y). For previews and debugging.
  const cv::Mat& worldTexture() const { return m_worldTexture; }
  const cv::Mat& worldClassMap() const { return m_worldClass; }
  cv::Point2d worldOrigin() const { return m_worldOrigin; }

 private:
  struct Particle {
    double x0, y0;      // start position, as a fraction of the padded frame
    double vx, vy;      // drift in frame px per frame
    double wobbleAmp, wobblePeriod, wobblePhase;
    double radius, alpha;
  };
  void checkIndex(int index, const char* what) const;
  void drawParticles(int index, cv::Mat& bgr, cv::Mat& particleMask) const;

  SynthOptions m_options;
  cv::Mat m_worldClass;    // CV_8UC1 class map of the world
  cv::Mat m_worldTexture;  // CV_8UC3 world albedo
  cv::Point2d m_worldOrigin;
  std::vector<cv::Matx33d> m_worldToFrame;  // per frame
  std::vector<cv::Vec2d> m_tilt;            // per frame perspective terms (a, b), for the haze
  std::vector<double> m_zoom;               // per frame zoom
  std::vector<Particle> m_particles;
};

// Writes a synthetic reef data set into `dir` (created if needed):
//   reef.avi                 the video (MJPG, options.fps)
//   masks/000000.png ...     class-id masks, one per frame (CV_8UC1 PNG)
//   camera.csv               frame,h00,h01,...,h22  (worldToFrame, row-major)
//   classes.csv              id,name,b,g,r (display colour)
//   options.json             the options used
// Reports progress per frame and honours cancellation (partial output is removed on cancel).
// Files of an earlier data set in `dir` are replaced (stale masks/NNNNNN.png beyond `frames` too).
// On any failure (reef::Error naming the path) or cancellation (reef::Cancelled) the files it wrote
// are removed, and `dir` too when this call created it; other files in `dir` are left alone.
void writeSynthDataset(const SynthOptions& options, const std::string& dir, JobContext& ctx);

// Display colour of a class for overlays and legends (BGR). Throws reef::Error for a bad id.
cv::Scalar synthClassColor(int id);

}  // namespace reef
