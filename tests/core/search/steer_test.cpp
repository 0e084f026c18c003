// The steering decision on hand-made maps: equal-area thirds, argmax, the hold time state machine.
#include "core/search/steer.h"

#include <gtest/gtest.h>

#include "core/util/error.h"

namespace reef {
namespace {

cv::Mat thirds(int width, float l, float c, float r, int rows = 4) {
  cv::Mat m(rows, width, CV_32F);
  for (int x = 0; x < width; ++x) {
    const double centre = x + 0.5;
    m.col(x).setTo(centre < width / 3.0 ? l : centre < 2 * width / 3.0 ? c : r);
  }
  return m;
}

TEST(RegionSums, EqualAreasEvenWhenTheWidthIsNotAMultipleOfThree) {
  cv::Mat ones(5, 10, CV_32F, cv::Scalar(1));
  RegionSums s = regionSums(ones);
  EXPECT_NEAR(s.left, 50.0 / 3, 1e-9);
  EXPECT_NEAR(s.centre, 50.0 / 3, 1e-9);
  EXPECT_NEAR(s.right, 50.0 / 3, 1e-9);
  // Column 3 (covering [3, 4)) is split 1/3 left, 2/3 centre for width 10 (border at 3.333).
  cv::Mat one = cv::Mat::zeros(5, 10, CV_32F);
  one.col(3).setTo(3);
  s = regionSums(one);
  EXPECT_NEAR(s.left, 5.0, 1e-9);
  EXPECT_NEAR(s.centre, 10.0, 1e-9);
  EXPECT_NEAR(s.right, 0.0, 1e-12);
  EXPECT_THROW(regionSums(cv::Mat(3, 3, CV_8U)), Error);
  EXPECT_THROW(regionSums(cv::Mat()), Error);
}

TEST(RegionSums, BestRegionAndTies) {
  EXPECT_EQ(regionSums(thirds(30, 1, 0, 0)).best(), Roll::Left);
  EXPECT_EQ(regionSums(thirds(30, 0, 0, 2)).best(), Roll::Right);
  EXPECT_EQ(regionSums(thirds(30, 0, 1, 0)).best(), Roll::None);
  EXPECT_EQ(regionSums(thirds(30, 1, 1, 1)).best(), Roll::None);    // all equal: centre
  EXPECT_EQ(regionSums(thirds(30, 2, 1, 2)).best(), Roll::Left);    // left/right tie: left
  EXPECT_EQ(regionSums(thirds(30, -1, -3, -2)).best(), Roll::Left);  // negative maps work too
}

TEST(Steering, HoldTimeStateMachine) {
  SteerOptions o;
  o.holdSeconds = 10;
  Steering s(o);
  const cv::Mat right = thirds(30, 0, 0, 1), left = thirds(30, 1, 0, 0), centre = thirds(30, 0, 1, 0);
  // Centre: no roll, and nothing is held: the next frame decides again.
  SteerDecision d = s.update(0.0, centre);
  EXPECT_TRUE(d.evaluated);
  EXPECT_EQ(d.decision, Roll::None);
  EXPECT_TRUE(s.wantsMap(0.1));
  d = s.update(0.1, right);
  EXPECT_TRUE(d.evaluated);
  EXPECT_EQ(d.decision, Roll::Right);
  EXPECT_DOUBLE_EQ(d.holdUntil, 10.1);
  // During the hold, maps are ignored (even a clear "left").
  for (double t : {0.2, 5.0, 10.0}) {
    EXPECT_FALSE(s.wantsMap(t));
    d = s.update(t, left);
    EXPECT_FALSE(d.evaluated) << t;
    EXPECT_EQ(d.decision, Roll::Right) << t;
  }
  // At the end of the hold the robot is level and the next frame decides.
  EXPECT_TRUE(s.wantsMap(10.1));
  d = s.update(10.1, left);
  EXPECT_TRUE(d.evaluated);
  EXPECT_EQ(d.decision, Roll::Left);
  EXPECT_NEAR(d.sums.left, 4 * 10.0, 1e-9);
  // Time going backwards is refused; equal times are fine.
  EXPECT_NO_THROW(s.update(10.1, left));
  EXPECT_THROW(s.update(3.0, left), Error);
  // A shorter hold changes when the next decision comes.
  SteerOptions shortHold;
  shortHold.holdSeconds = 0.5;
  Steering q(shortHold);
  EXPECT_EQ(q.update(0.0, right).decision, Roll::Right);
  EXPECT_FALSE(q.update(0.4, left).evaluated);
  EXPECT_EQ(q.update(0.5, left).decision, Roll::Left);
  // updateWith holds an external choice the same way (the random policy).
  Steering r(o);
  EXPECT_EQ(r.updateWith(0.0, Roll::Left).decision, Roll::Left);
  EXPECT_FALSE(r.updateWith(9.9, Roll::Right).evaluated);
  EXPECT_EQ(r.updateWith(10.0, Roll::Right).decision, Roll::Right);
  r.reset();
  EXPECT_TRUE(r.wantsMap(0.0));
  SteerOptions bad;
  bad.holdSeconds = 0;
  EXPECT_THROW(Steering{bad}, Error);
}

TEST(Steering, CsvLines) {
  Steering s;
  SteerDecision d = s.update(1.5, thirds(30, 0, 0, 2));
  EXPECT_EQ(steerCsvHeader(), "frame,time,left,centre,right,evaluated,decision");
  EXPECT_EQ(steerCsvLine(15, d), "15,1.500000,0,0,80,1,right");
  EXPECT_EQ(steerDecisionJson(15, d)["decision"].asString(), "right");
  EXPECT_EQ(parseRoll("left"), Roll::Left);
  EXPECT_THROW(parseRoll("up"), Error);
}

}  // namespace
}  // namespace reef
