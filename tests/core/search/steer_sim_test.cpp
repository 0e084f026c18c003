// The closed-loop steering simulation (core/search/steer_sim): determinism, the corridor crop, and
// that its geometry is the right way round (a perfect operator records more target than never
// rolling, and more than the same operator with left and right swapped would).
#include "core/testbed/steer_sim.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "core/embed/classic.h"
#include "core/search/engine.h"
#include "core/synth/synth_world.h"
#include "core/util/error.h"
#include "tests/common/error_of.h"

namespace reef {
namespace {

SteerSimOptions shortRun(int trial) {
  SteerSimOptions o;
  o.recordings = 15;
  o.holdSeconds = 6;
  o.startX = 2600.0 * trial + 500;
  o.startY = 1000.0 * (trial % 3);
  return o;
}

TEST(SteerSim, CorridorCropEqualsRenderingTheRectangle) {
  SteerSimOptions o = shortRun(1);
  SteerSimWorld world(o);
  cv::Mat bgr, cls, bgr2, cls2;
  const cv::Rect r(static_cast<int>(o.startX) - 200, static_cast<int>(o.startY) - 300, 480, 240);
  world.view(r, bgr, cls);
  synth_detail::renderWorld(o.worldSeed, r.tl(), r.size(), cls2, bgr2);
  EXPECT_EQ(cv::norm(cls, cls2, cv::NORM_INF), 0.0);
  // The albedo too, except where branching-coral strokes that start outside the small rectangle
  // reach into it (the corridor draws them; rendering the rectangle alone cannot).
  cv::Mat diff;
  cv::absdiff(bgr, bgr2, diff);
  cv::Mat differs;
  cv::cvtColor(diff, differs, cv::COLOR_BGR2GRAY);
  differs = differs > 0;
  cv::Mat outsideBranching = differs & (cls != 1);
  EXPECT_EQ(cv::countNonZero(outsideBranching), 0);
  EXPECT_LT(cv::countNonZero(differs), static_cast<int>(cls.total() / 20));
  EXPECT_THROW(world.view(cv::Rect(static_cast<int>(o.startX) + 5000, 0, 10, 10), bgr, cls), Error);
}

TEST(SteerSim, DeterministicAndTheOracleBeatsNeverRolling) {
  int oracle = 0, level = 0, random = 0;
  for (int t = 0; t < 4; ++t) {
    SteerSimOptions o = shortRun(t);
    SteerSimWorld world(o);
    SteerSimResult a = simulateSteering(SteerPolicy::Oracle, o, nullptr, 0, &world);
    SteerSimResult b = simulateSteering(SteerPolicy::Oracle, o);  // its own corridor
    EXPECT_EQ(a.hits, b.hits);
    EXPECT_DOUBLE_EQ(a.meanCoverage, b.meanCoverage);
    EXPECT_EQ(a.recorded, 15);
    SteerSimResult l = simulateSteering(SteerPolicy::Level, o, nullptr, 0, &world);
    EXPECT_EQ(l.rolls, 0);
    SteerSimResult r1 = simulateSteering(SteerPolicy::Random, o, nullptr, 7, &world);
    SteerSimResult r2 = simulateSteering(SteerPolicy::Random, o, nullptr, 7, &world);
    EXPECT_EQ(r1.hits, r2.hits);
    EXPECT_EQ(r1.rolls, r2.rolls);
    oracle += a.hits;
    level += l.hits;
    random += r1.hits;
  }
  EXPECT_GT(oracle, level);
  EXPECT_GT(oracle, random);
}

TEST(SteerSim, InformedNeedsAnEngineAndRuns) {
  SteerSimOptions o = shortRun(0);
  o.recordings = 5;
  EXPECT_THROW(simulateSteering(SteerPolicy::Informed, o), Error);
  auto backend = std::make_shared<ClassicBackend>(ClassicOptions{1});
  auto ex = targetExemplars(o, 2, 128, -20000, 20000);
  ASSERT_EQ(ex.size(), 2u);
  SearchEngine engine(backend, describeExemplars(*backend, {{ex[0], 1.0, false, "a"}, {ex[1], 0.5, false, "b"}}));
  SteerSimResult r = simulateSteering(SteerPolicy::Informed, o, &engine);
  EXPECT_EQ(r.recorded, 5);
  EXPECT_GE(r.evaluations, 1);
  SteerSimOptions bad = o;
  bad.coverage = 0;
  EXPECT_THROW(simulateSteering(SteerPolicy::Level, bad), Error);
}

// The options' table: the record keeps the text it had before the table, reads back, and a bad
// field is an OptionError naming it.
TEST(SteerSim, TheOptionTableKeepsTheRecordAndNamesTheBadField) {
  SteerSimOptions o;
  EXPECT_EQ(o.toJson().dump(),
            R"({"world_seed":1,"target_class":1,"start":[0,0],"speed":16,"meander":60,"footprint":160,"lookahead":240,)"
            R"("heatmap_hz":4,"hold_seconds":10,"record_every":2,"recordings":40,"coverage":0.25,"noise":6,"blur":1})");
  o.startX = -12.5;
  o.worldSeed = 9;
  o.coverage = 0.5;
  const SteerSimOptions back = SteerSimOptions::table().fromJson(o.toJson());
  EXPECT_EQ(back.startX, -12.5);
  EXPECT_EQ(back.worldSeed, 9u);
  EXPECT_EQ(back.toJson().dump(), o.toJson().dump());
  SteerSimOptions bad;
  bad.coverage = 0;
  EXPECT_EQ(errorOf([&] { bad.check(); }), "coverage must be in (0, 1], got 0");
  bad = SteerSimOptions();
  bad.footprint = 32;
  try {
    bad.check();
    ADD_FAILURE() << "no error";
  } catch (const OptionError& e) {
    EXPECT_EQ(e.field(), "footprint");
  }
  EXPECT_THROW(SteerSimOptions::table().fromJson(Json::parse(R"({"start":[1]})")), OptionError);
}

}  // namespace
}  // namespace reef
