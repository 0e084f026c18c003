#include "core/search/steer.h"

#include <opencv2/core.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <cstdio>

#include "core/util/error.h"

namespace reef {

const char* rollName(Roll r) {
  switch (r) {
    case Roll::Left: return "left";
    case Roll::None: return "none";
    case Roll::Right: return "right";
  }
  return "?";
}

Roll parseRoll(const std::string& s) {
  if (s == "left") return Roll::Left;
  if (s == "none") return Roll::None;
  if (s == "right") return Roll::Right;
  REEF_FAIL("unknown roll '", s, "' (left, none or right)");
}

Roll RegionSums::best() const {
  if (centre >= left && centre >= right) return Roll::None;
  return left >= right ? Roll::Left : Roll::Right;
}

RegionSums regionSums(const cv::Mat& map) {
  REEF_CHECK(!map.empty() && map.type() == CV_32F, "steering: the heatmap must be a non-empty CV_32F map");
  cv::Mat cols;
  cv::reduce(map, cols, 0, cv::REDUCE_SUM, CV_64F);  // 1 x W column sums
  const int W = map.cols;
  double s[3] = {0, 0, 0};
  for (int x = 0; x < W; ++x) {
    const double v = cols.at<double>(0, x);
    // Column x covers [x, x + 1); region k covers [k W / 3, (k + 1) W / 3).
    for (int k = 0; k < 3; ++k) {
      const double a = std::max<double>(x, k * W / 3.0), b = std::min<double>(x + 1, (k + 1) * W / 3.0);
      if (b > a) s[k] += v * (b - a);
    }
  }
  return {s[0], s[1], s[2]};
}

const OptionTable<SteerOptions>& SteerOptions::table() {
  using O = SteerOptions;
  static const OptionTable<O> t = OptionTable<O>().real("hold_seconds", &O::holdSeconds, "steering hold time in seconds", 0,
                                                        std::numeric_limits<double>::infinity(), true, false);
  return t;
}

void SteerOptions::check() const { table().check(*this); }

Steering::Steering(const SteerOptions& options) : m_options(options) { m_options.check(); }

bool Steering::wantsMap(double t) const { return !(m_roll != Roll::None && t < m_holdUntil); }

SteerDecision Steering::updateWith(double t, Roll choice, const RegionSums& sums) {
  REEF_CHECK(std::isfinite(t), "steering: the frame time is not finite");
  REEF_CHECK(t >= m_last, "steering: frame time ", t, " s goes backwards (previous ", m_last, " s)");
  m_last = t;
  SteerDecision d;
  d.time = t;
  if (!wantsMap(t)) {
    d.decision = m_roll;
    d.holdUntil = m_holdUntil;
    return d;
  }
  d.evaluated = true;
  d.sums = sums;
  m_roll = choice;
  m_holdUntil = choice == Roll::None ? t : t + m_options.holdSeconds;
  d.decision = m_roll;
  d.holdUntil = m_holdUntil;
  return d;
}

SteerDecision Steering::update(double t, const RegionSums& sums) { return updateWith(t, sums.best(), sums); }

SteerDecision Steering::update(double t, const cv::Mat& map) {
  if (!wantsMap(t)) return updateWith(t, Roll::None);
  return update(t, regionSums(map));
}

void Steering::reset() {
  m_roll = Roll::None;
  m_holdUntil = 0;
  m_last = -1e300;
}

std::string steerCsvHeader() { return "frame,time,left,centre,right,evaluated,decision"; }

std::string steerCsvLine(std::int64_t frame, const SteerDecision& d) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "%lld,%.6f,%.9g,%.9g,%.9g,%d,%s", static_cast<long long>(frame), d.time, d.sums.left,
                d.sums.centre, d.sums.right, d.evaluated ? 1 : 0, rollName(d.decision));
  return buf;
}

Json steerDecisionJson(std::int64_t frame, const SteerDecision& d) {
  Json j = Json::object();
  j.set("frame", frame).set("time", d.time).set("evaluated", d.evaluated).set("decision", rollName(d.decision));
  if (d.evaluated) {
    Json s = Json::array();
    s.push(d.sums.left).push(d.sums.centre).push(d.sums.right);
    j.set("sums", s);
  }
  if (d.decision != Roll::None) j.set("hold_until", d.holdUntil);
  return j;
}

}  // namespace reef
