#pragma once
// The steering decision of the paper's field trial ("Informed rolling"): the heatmap is split into
// three vertical regions of equal area (left, centre, right thirds of the columns; a width that is
// not a multiple of 3 splits the border columns fractionally, so the areas are exactly equal); the
// region with the highest sum of heatmap values gives the roll direction: left, none (centre) or
// right. A roll is then held for `holdSeconds` (the paper: 10 s) during which no new decision is
// taken; afterwards the robot is level again and the next frame decides. "none" is not held: the
// next frame decides again. Ties go to the centre, then to the left.
//
// The state machine runs over timestamps (seconds, non-decreasing), not frame counts, so it works
// at any frame rate (the paper's front camera at ~10 Hz, its similarity operator at 4 Hz).

#include <opencv2/core.hpp>

#include <cstdint>
#include <string>

#include "core/util/json.h"
#include "core/util/options.h"

namespace reef {

enum class Roll { Left = -1, None = 0, Right = 1 };
const char* rollName(Roll r);        // "left", "none", "right"
Roll parseRoll(const std::string& s);  // reef::Error for anything else

struct RegionSums {
  double left = 0, centre = 0, right = 0;
  Roll best() const;  // argmax (ties: centre, then left)
};
// Sums of a CV_32F map over its three equal-area vertical regions (reef::Error for another type).
RegionSums regionSums(const cv::Mat& map);

struct SteerOptions {
  double holdSeconds = 10.0;  // > 0
  // Each field bound once (core/util/options.h): its key, range and check.
  static const OptionTable<SteerOptions>& table();
  void check() const;  // the first bad field, as an OptionError whose message starts with its key
};

struct SteerDecision {
  double time = 0;            // the frame's timestamp
  RegionSums sums;            // of this frame's map (zeros when the frame was not evaluated)
  bool evaluated = false;     // a decision was taken on this frame (false while a roll is held)
  Roll decision = Roll::None; // the roll in effect after this frame
  double holdUntil = 0;       // end of the current roll's hold (time when decision is None)
};

class Steering {
 public:
  explicit Steering(const SteerOptions& options = {});
  // True when the next update() at time t would evaluate a map (no roll held at t). Callers may
  // skip computing the heatmap when this is false.
  bool wantsMap(double t) const;
  // Feeds one frame's heatmap at time t (reef::Error when t goes backwards or is not finite).
  SteerDecision update(double t, const cv::Mat& map);
  // The same with the sums already computed (or no map at all while held: pass any sums).
  SteerDecision update(double t, const RegionSums& sums);
  // The same with an externally chosen roll (the random policy of the evaluation): held exactly
  // like an informed decision.
  SteerDecision updateWith(double t, Roll choice, const RegionSums& sums = {});
  void reset();
  Roll current() const { return m_roll; }
  const SteerOptions& options() const { return m_options; }

 private:
  SteerOptions m_options;
  Roll m_roll = Roll::None;
  double m_holdUntil = 0;
  double m_last = -1e300;
};

// One CSV line of a replay: frame,time,left,centre,right,evaluated,decision
std::string steerCsvHeader();
std::string steerCsvLine(std::int64_t frame, const SteerDecision& d);
Json steerDecisionJson(std::int64_t frame, const SteerDecision& d);

}  // namespace reef
