#pragma once
// A closed-loop simulation of the paper's field trial ("informed rolling", Fig. 8: 25/40 coral
// images recorded with the similarity operator vs 15/40 with random rolling), on the synthetic
// reef's seabed, where the true class of every point is known.
//
// The model (deliberately simple; what it does and does not capture):
//  - The robot follows a diver along a fixed path over the seabed (core/synth's procedural world,
//    top-down, 1 world px = 1 image px): straight "up" the world (decreasing y) at `speed` world px/s
//    with a gentle sideways meander (amplitude `meander`, period 60 s). Steering never changes the
//    path — as in the paper, the diver-tracking controller keeps running; rolling only points the
//    cameras.
//  - The front camera (what the heatmap sees) looks ahead: the world rectangle of 3 footprints width
//    (`footprint` world px each) and `lookahead` depth in front of the robot, rendered from the
//    synthetic world's albedo with exposure flicker, Gaussian blur and noise. Its left/centre/right
//    thirds are exactly the ground the recording camera will see when rolled left / level / right.
//  - The downward videography camera sees a footprint x footprint square under the robot, shifted by
//    one footprint to the side it is rolled to (a roll of roughly 45-60 deg at an altitude of ~half a
//    footprint: the geometry is folded into this one shift).
//  - Decisions: core/search/steer.h's state machine. While level the robot evaluates the front
//    camera at `heatmapHz` (the paper's operator ran at 4 Hz); a roll is held `holdSeconds` (10 s),
//    then the robot is level again and the next evaluation decides. The policies differ only in how
//    an evaluation chooses: Informed (region sums of the search engine's heatmap), Random (uniform
//    over left/none/right, the paper's baseline), Level (never rolls) and Oracle (region sums of the
//    true target mask of the front view: what a perfect similarity operator would choose).
//  - Every `recordEvery` seconds the videography camera records an image; a recording "shows the
//    target" when at least `coverage` of its footprint is of the target class (ground truth).
// The closed loop is in time: when a robot evaluates depends on what it decided before (a roll
// blocks evaluations for the hold time), so each policy sees different front-camera frames.
// Not modelled: perspective, altitude changes, the diver occluding the view, roll dynamics.

#include <opencv2/core.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "core/search/steer.h"
#include "core/util/json.h"
#include "core/util/options.h"

namespace reef {

class SearchEngine;

enum class SteerPolicy { Informed, Random, Level, Oracle };
const char* steerPolicyName(SteerPolicy p);  // "informed", "random", "level", "oracle"

struct SteerSimOptions {
  std::uint64_t worldSeed = 1;  // core/synth world seed
  int targetClass = 1;          // SynthClass id the search is for (1 = branching coral)
  double startX = 0, startY = 0;  // world position of the robot at t = 0
  double speed = 16.0;          // world px per second along the path
  double meander = 60.0;        // sideways meander amplitude, world px
  int footprint = 160;          // recording camera footprint side, world px
  int lookahead = 240;          // depth of the front view, world px
  double heatmapHz = 4.0;       // evaluations per second while level
  double holdSeconds = 10.0;    // the paper's hold time
  double recordEvery = 2.0;     // seconds between recordings
  int recordings = 40;          // the paper's 40 images
  double coverage = 0.25;       // target fraction for a recording to count
  double noise = 6.0;           // front camera noise sigma (grey levels)
  double blur = 1.0;            // front camera blur sigma (px)

  static const OptionTable<SteerSimOptions>& table();  // each field bound once ("start" is [x, y])
  void check() const;  // the first bad field, as an OptionError whose message starts with its key
  Json toJson() const { return table().toJson(*this); }
};

struct SteerSimResult {
  SteerPolicy policy = SteerPolicy::Level;
  int recorded = 0;         // images recorded
  int hits = 0;             // of them showing the target (>= coverage)
  double meanCoverage = 0;  // mean target fraction over the recordings
  int evaluations = 0, rolls = 0;
  Json toJson() const;
};

// The seabed of one trial: the corridor the path, the front views and the footprints can reach,
// rendered once (class map and albedo; core/synth's world is a function of absolute coordinates, so
// a crop has the class map of rendering the smaller rectangle, and its albedo but for branching-coral
// strokes reaching in from outside, which only the larger rendering draws). Share it between the
// policies of a trial.
class SteerSimWorld {
 public:
  explicit SteerSimWorld(const SteerSimOptions& options);
  // A world rectangle (must lie inside the corridor; reef::Error otherwise).
  void view(const cv::Rect& world, cv::Mat& bgr, cv::Mat& cls) const;

 private:
  cv::Point m_origin;
  cv::Mat m_albedo, m_cls;
};

// Runs one trial. `engine` is required for Informed (and ignored otherwise); `policySeed` drives
// the Random policy; `world` (made from the same options) avoids rendering the corridor again.
// Deterministic for given arguments.
SteerSimResult simulateSteering(SteerPolicy policy, const SteerSimOptions& options, SearchEngine* engine = nullptr,
                                std::uint64_t policySeed = 0, const SteerSimWorld* world = nullptr);

// Exemplar images for the target class: `count` squares of `side` world px whose ground truth is
// at least `purity` target, from the world region around (x, y) (far from the trial paths),
// rendered like the front camera (without noise). reef::Error when fewer are found.
std::vector<cv::Mat> targetExemplars(const SteerSimOptions& options, int count, int side, double x, double y,
                                     double purity = 0.9);

}  // namespace reef
