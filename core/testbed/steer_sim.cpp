#include "core/testbed/steer_sim.h"

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <limits>
#include <memory>

#include "core/search/engine.h"
#include "core/synth/synth_world.h"
#include "core/util/error.h"

namespace reef {

namespace {

constexpr double kPi = 3.14159265358979323846;

struct Pose {
  double x, y;
};

Pose poseAt(const SteerSimOptions& o, double t) {
  return {o.startX + o.meander * std::sin(2 * kPi * t / 60.0), o.startY - o.speed * t};
}

// The front view: 3 footprints wide, `lookahead` deep, ahead of the robot (image top = farthest).
void frontView(const SteerSimOptions& o, const SteerSimWorld& world, Pose p, double t, std::uint64_t frameSalt,
               cv::Mat& bgr, cv::Mat& cls) {
  const cv::Point origin(static_cast<int>(std::lround(p.x - 1.5 * o.footprint)),
                         static_cast<int>(std::lround(p.y - o.lookahead)));
  world.view(cv::Rect(origin, cv::Size(3 * o.footprint, o.lookahead)), bgr, cls);
  // Exposure flicker (+-8%), blur and sensor noise, from a generator seeded by the frame.
  synth_detail::SplitMix rng(synth_detail::mix64(o.worldSeed * 0x9E37u + frameSalt));
  const double gain = 1.0 + 0.08 * std::sin(2 * kPi * t / 1.7) + 0.02 * rng.normal();
  bgr.convertTo(bgr, -1, gain, 0);
  if (o.blur > 0) cv::GaussianBlur(bgr, bgr, cv::Size(0, 0), o.blur);
  if (o.noise > 0) {
    cv::Mat n(bgr.size(), CV_16SC3);
    cv::RNG cvRng(rng.next());
    cvRng.fill(n, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(o.noise));
    cv::Mat b16;
    bgr.convertTo(b16, CV_16SC3);
    b16 += n;
    b16.convertTo(bgr, CV_8UC3);
  }
}

double targetFraction(const cv::Mat& cls, int target) {
  return static_cast<double>(cv::countNonZero(cls == target)) / static_cast<double>(cls.total());
}

}  // namespace

const char* steerPolicyName(SteerPolicy p) {
  switch (p) {
    case SteerPolicy::Informed: return "informed";
    case SteerPolicy::Random: return "random";
    case SteerPolicy::Level: return "level";
    case SteerPolicy::Oracle: return "oracle";
  }
  return "?";
}

const OptionTable<SteerSimOptions>& SteerSimOptions::table() {
  using O = SteerSimOptions;
  const double inf = std::numeric_limits<double>::infinity();
  static const OptionTable<O> t =
      OptionTable<O>()
          .uint64("world_seed", &O::worldSeed, "core/synth world seed")
          .integer("target_class", &O::targetClass, "the SynthClass id searched for (1 = branching coral)", 0, 5)
          .custom(
              "start", "world position [x, y] of the robot at t = 0",
              [](const O& o) { return Json::array().push(o.startX).push(o.startY); },
              [](O& o, const Json& j) {
                const auto& v = j.items("start");
                if (v.size() != 2) throw OptionError("start", "start must be [x, y], got " + j.dump());
                o.startX = v[0].asDouble("start");
                o.startY = v[1].asDouble("start");
              },
              [](const O& o) {
                return std::isfinite(o.startX) && std::isfinite(o.startY) ? std::string() : std::string("must be finite");
              })
          .real("speed", &O::speed, "world px per second along the path", 0, 1000, false, false)
          .real("meander", &O::meander, "sideways meander amplitude, world px (the sign picks the first side)", -10000, 10000, false, false)
          .integer("footprint", &O::footprint, "recording camera footprint side, world px", 64, 1024)
          .integer("lookahead", &O::lookahead, "depth of the front view, world px", 64, 2048)
          .real("heatmap_hz", &O::heatmapHz, "evaluations per second while level", 0, 100, true, false)
          .real("hold_seconds", &O::holdSeconds, "the paper's hold time", 0, inf, true, false)
          .real("record_every", &O::recordEvery, "seconds between recordings", 0, inf, true, false)
          .integer("recordings", &O::recordings, "images recorded (the paper's 40)", 1, 100000)
          .real("coverage", &O::coverage, "target fraction for a recording to count", 0, 1, true, false)
          .real("noise", &O::noise, "front camera noise sigma (grey levels)", 0, 255, false, false)
          .real("blur", &O::blur, "front camera blur sigma (px)", 0, 50, false, false);
  return t;
}

void SteerSimOptions::check() const { table().check(*this); }

Json SteerSimResult::toJson() const {
  Json j = Json::object();
  j.set("policy", steerPolicyName(policy)).set("recorded", recorded).set("hits", hits);
  j.set("mean_coverage", meanCoverage).set("evaluations", evaluations).set("rolls", rolls);
  return j;
}

SteerSimWorld::SteerSimWorld(const SteerSimOptions& o) {
  o.check();
  const double duration = o.recordings * o.recordEvery + 1;
  const int margin = 4;
  const int x0 = static_cast<int>(std::floor(o.startX - std::abs(o.meander) - 2.5 * o.footprint)) - margin;
  const int x1 = static_cast<int>(std::ceil(o.startX + std::abs(o.meander) + 2.5 * o.footprint)) + margin;
  const int y0 = static_cast<int>(std::floor(o.startY - o.speed * duration - o.lookahead - o.footprint)) - margin;
  const int y1 = static_cast<int>(std::ceil(o.startY + o.footprint)) + margin;
  m_origin = cv::Point(x0, y0);
  synth_detail::renderWorld(o.worldSeed, m_origin, cv::Size(x1 - x0, y1 - y0), m_cls, m_albedo);
}

void SteerSimWorld::view(const cv::Rect& world, cv::Mat& bgr, cv::Mat& cls) const {
  const cv::Rect local(world.x - m_origin.x, world.y - m_origin.y, world.width, world.height);
  REEF_CHECK((local & cv::Rect(0, 0, m_cls.cols, m_cls.rows)) == local,
             "steering simulation: a view outside the rendered corridor");
  bgr = m_albedo(local).clone();
  cls = m_cls(local).clone();
}

SteerSimResult simulateSteering(SteerPolicy policy, const SteerSimOptions& o, SearchEngine* engine,
                                std::uint64_t policySeed, const SteerSimWorld* sharedWorld) {
  o.check();
  std::unique_ptr<SteerSimWorld> own;
  if (!sharedWorld) own = std::make_unique<SteerSimWorld>(o);
  const SteerSimWorld& world = sharedWorld ? *sharedWorld : *own;
  REEF_CHECK(policy != SteerPolicy::Informed || engine != nullptr,
             "steering simulation: the informed policy needs a search engine");
  SteerOptions so;
  so.holdSeconds = o.holdSeconds;
  Steering steering(so);
  synth_detail::SplitMix rng(synth_detail::mix64(policySeed + 0x5151));
  SteerSimResult r;
  r.policy = policy;
  const double dt = 1.0 / o.heatmapHz, end = o.recordings * o.recordEvery + 1e-9;
  int nextRecording = 1;
  std::int64_t step = 0;
  double coverageSum = 0;
  // Evaluation times (k dt) and recording times (k recordEvery) merged in time order.
  while (nextRecording <= o.recordings) {
    const double tEval = step * dt, tRec = nextRecording * o.recordEvery;
    if (tEval <= tRec + 1e-9 && tEval <= end) {
      const double t = tEval;
      ++step;
      if (!steering.wantsMap(t)) {
        steering.updateWith(t, Roll::None);  // held: the state machine keeps the roll
        continue;
      }
      Roll choice = Roll::None;
      RegionSums sums;
      if (policy == SteerPolicy::Informed || policy == SteerPolicy::Oracle) {
        cv::Mat bgr, cls;
        frontView(o, world, poseAt(o, t), t, static_cast<std::uint64_t>(step), bgr, cls);
        if (policy == SteerPolicy::Informed) {
          sums = regionSums(engine->heatmap(bgr).map);
        } else {
          cv::Mat truth;
          cv::Mat eq = cls == o.targetClass;
          eq.convertTo(truth, CV_32F, 1.0 / 255.0);
          sums = regionSums(truth);
        }
        choice = sums.best();
      } else if (policy == SteerPolicy::Random) {
        const int k = rng.below(3);
        choice = k == 0 ? Roll::Left : k == 1 ? Roll::None : Roll::Right;
      }
      const SteerDecision d = steering.updateWith(t, choice, sums);
      ++r.evaluations;
      if (d.decision != Roll::None) ++r.rolls;
      continue;
    }
    // A recording with the roll in effect now.
    const Pose p = poseAt(o, tRec);
    const int shift = static_cast<int>(steering.current()) * o.footprint;
    cv::Mat cls, albedo;
    world.view(cv::Rect(static_cast<int>(std::lround(p.x - o.footprint / 2.0)) + shift,
                        static_cast<int>(std::lround(p.y - o.footprint / 2.0)), o.footprint, o.footprint),
               albedo, cls);
    const double f = targetFraction(cls, o.targetClass);
    coverageSum += f;
    ++r.recorded;
    if (f >= o.coverage) ++r.hits;
    ++nextRecording;
  }
  r.meanCoverage = r.recorded ? coverageSum / r.recorded : 0;
  return r;
}

std::vector<cv::Mat> targetExemplars(const SteerSimOptions& o, int count, int side, double x, double y, double purity) {
  std::vector<cv::Mat> out;
  // Scan a grid around (x, y) in steps of a side; keep squares that are pure enough and not
  // overlapping (the grid guarantees that).
  for (int ring = 0; ring < 40 && static_cast<int>(out.size()) < count; ++ring) {
    for (int gy = -ring; gy <= ring && static_cast<int>(out.size()) < count; ++gy) {
      for (int gx = -ring; gx <= ring && static_cast<int>(out.size()) < count; ++gx) {
        if (std::max(std::abs(gx), std::abs(gy)) != ring) continue;
        cv::Mat cls, albedo;
        const cv::Point origin(static_cast<int>(x) + gx * side * 2, static_cast<int>(y) + gy * side * 2);
        synth_detail::renderWorld(o.worldSeed, origin, cv::Size(side, side), cls, albedo);
        if (targetFraction(cls, o.targetClass) < purity) continue;
        if (o.blur > 0) cv::GaussianBlur(albedo, albedo, cv::Size(0, 0), o.blur);
        out.push_back(albedo);
      }
    }
  }
  REEF_CHECK(static_cast<int>(out.size()) == count, "steering simulation: found only ", out.size(), " of ", count,
             " exemplars of class ", o.targetClass, " near (", x, ", ", y, ")");
  return out;
}

}  // namespace reef
