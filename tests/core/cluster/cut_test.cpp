#include "core/cluster/cut.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "core/util/error.h"
#include "tests/core/cluster/cluster_test_util.h"

namespace reef {
namespace {

// Points 0, 1, 5, 6 on a line: (0,1) and (2,3) at height 1, then both at 5 sqrt(2).
WardLinkage example() {
  WardLinkage z;
  z.n = 4;
  z.z = {0, 1, 1, 2, 2, 3, 1, 2, 4, 5, 5 * std::sqrt(2.0), 4};
  return z;
}

using Labels = std::vector<std::int32_t>;

TEST(Cut, ToK) {
  const WardLinkage z = example();
  EXPECT_EQ(cutToK(z, 1), (Labels{0, 0, 0, 0}));
  EXPECT_EQ(cutToK(z, 2), (Labels{0, 0, 1, 1}));
  EXPECT_EQ(cutToK(z, 3), (Labels{0, 0, 1, 2}));  // the second merge (same height) is undone
  EXPECT_EQ(cutToK(z, 4), (Labels{0, 1, 2, 3}));
}

TEST(Cut, AtHeight) {
  const WardLinkage z = example();
  EXPECT_EQ(cutAtHeight(z, 0.5), (Labels{0, 1, 2, 3}));
  EXPECT_EQ(cutAtHeight(z, 1.0), (Labels{0, 0, 1, 1}));  // <= h merges
  EXPECT_EQ(cutAtHeight(z, 7.0), (Labels{0, 0, 1, 1}));
  EXPECT_EQ(cutAtHeight(z, 7.1), (Labels{0, 0, 0, 0}));
  EXPECT_EQ(cutAtHeight(z, -1.0), (Labels{0, 1, 2, 3}));
  EXPECT_EQ(cutAtHeight(z, std::numeric_limits<double>::infinity()), (Labels{0, 0, 0, 0}));
}

TEST(Cut, LabelsByFirstAppearance) {
  // (1, 3) merge first, then 0 joins: labels start at observation 0.
  WardLinkage z;
  z.n = 4;
  z.z = {1, 3, 1, 2, 0, 4, 2, 3, 2, 5, 9, 4};
  EXPECT_EQ(cutToK(z, 2), (Labels{0, 0, 1, 0}));
  EXPECT_EQ(cutToK(z, 3), (Labels{0, 1, 2, 1}));
}

TEST(Cut, HeightCutUsesMaximumBelow) {
  // An inversion: the parent (height 1) is lower than its child (height 2). fcluster's distance
  // criterion looks at the largest height in the subtree, so at 1.5 nothing is merged.
  WardLinkage z;
  z.n = 3;
  z.z = {0, 1, 2, 2, 2, 3, 1, 3};
  EXPECT_EQ(cutAtHeight(z, 1.5), (Labels{0, 1, 2}));
  EXPECT_EQ(cutAtHeight(z, 2.0), (Labels{0, 0, 0}));
}

TEST(Cut, SingleObservation) {
  WardLinkage z;
  z.n = 1;
  EXPECT_EQ(cutToK(z, 1), (Labels{0}));
  EXPECT_EQ(cutAtHeight(z, 3.0), (Labels{0}));
}

TEST(Cut, BadArguments) {
  const WardLinkage z = example();
  EXPECT_THROW(cutToK(z, 0), Error);
  EXPECT_THROW(cutToK(z, 5), Error);
  EXPECT_THROW(cutAtHeight(z, std::nan("")), Error);
  try {
    cutToK(z, 7);
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("1..4"), std::string::npos) << e.what();
  }
}

TEST(Cut, RejectsMalformedLinkage) {
  auto bad = [](std::vector<double> rows, const std::string& expect) {
    try {
      checkLinkage(rows.data(), static_cast<std::int64_t>(rows.size() / 4 + 1));
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(expect), std::string::npos) << e.what();
      return;
    }
    ADD_FAILURE() << "accepted: " << expect;
  };
  bad({0, 1, 1, 2, 0, 2, 1, 2, 3, 4, 2, 4}, "merged twice");
  bad({0, 1, 1, 2, 2, 5, 1, 2, 3, 4, 2, 4}, "not an existing cluster");
  bad({0, 1, 1, 3, 2, 3, 1, 2, 4, 5, 2, 4}, "not the children's sum");
  bad({0, 1, -1, 2, 2, 3, 1, 2, 4, 5, 2, 4}, "bad height");
  bad({0, 0.5, 1, 2, 2, 3, 1, 2, 4, 5, 2, 4}, "not an existing cluster");
}

}  // namespace
}  // namespace reef
