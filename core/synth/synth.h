#pragma once
// A procedural underwater reef video with ground truth: the demo and the test bed of every stage.
//
// The world is a seabed plane (world units = pixels of the world texture at zoom 1) tiled with
// regions of kSynthClassCount visually distinct classes. A virtual camera looks down at it through a
// homography (translation, rotation, zoom, tilt); each frame gets lighting flicker, blur, turbidity
// and suspended particles. Everything is a pure function of (SynthOptions, frame index): two calls
// with the same options give bit-identical frames.

#include <opencv2/core.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "core/util/job.h"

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
const char* synthClassName(int id);

struct SynthOptions {
  std::uint64_t seed = 1;      // every random choice derives from it
  int frames = 150;            // number of frames
  int width = 640;             // frame size in pixels (>= 128 each)
  int height = 480;
  double fps = 10.0;           // frame rate written into the video
  double speed = 6.0;          // mean camera translation in world px per frame
  bool particles = true;       // suspended particles (not part of the masks)
  bool flicker = true;         // caustic / exposure flicker
  double turbidity = 0.25;     // 0 = clear water, 1 = opaque haze
  double blur = 0.6;           // Gaussian blur sigma in px (0 = none)

  // Throws reef::Error naming the bad field.
  void check() const;
};

struct SynthFrame {
  cv::Mat bgr;    // CV_8UC3, height x width
  cv::Mat mask;   // CV_8UC1, class id per pixel (SynthClass)
  // Maps world (seabed) coordinates to frame pixel coordinates (homogeneous, 3x3).
  cv::Matx33d worldToFrame;
};

class SynthReef {
 public:
  explicit SynthReef(const SynthOptions& options);
  const SynthOptions& options() const { return m_options; }
  // Renders frame i (0 <= i < frames). Thread-safe (const).
  SynthFrame frame(int index) const;
  // Maps a pixel of frame `from` to where the same seabed point appears in frame `to`.
  cv::Point2d transfer(int from, int to, cv::Point2d p) const;
  cv::Matx33d worldToFrame(int index) const;

 private:
  SynthOptions m_options;
  cv::Mat m_worldClass;    // CV_8UC1 class map of the world
  cv::Mat m_worldTexture;  // CV_8UC3 world albedo
  cv::Point2d m_worldOrigin;
};

// Writes a synthetic reef data set into `dir` (created if needed):
//   reef.avi                 the video (MJPG, options.fps)
//   masks/000000.png ...     class-id masks, one per frame (CV_8UC1 PNG)
//   camera.csv               frame,h00,h01,...,h22  (worldToFrame, row-major)
//   classes.csv              id,name,b,g,r (display colour)
//   options.json             the options used
// Reports progress per frame and honours cancellation (partial output is removed on cancel).
void writeSynthDataset(const SynthOptions& options, const std::string& dir, JobContext& ctx);

// Display colour of a class for overlays and legends (BGR).
cv::Scalar synthClassColor(int id);

}  // namespace reef
