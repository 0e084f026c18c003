#include "core/cluster/suggest.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <tuple>

#include "core/cluster/cut.h"
#include "core/util/error.h"
#include "tests/core/cluster/cluster_test_util.h"

namespace reef {
namespace {

TEST(MergeSuggestions, MatchBruteForce) {
  const std::int64_t k = 80, d = 16;
  test::Rng r(12);
  std::vector<double> c(static_cast<std::size_t>(k * d)), s(static_cast<std::size_t>(k));
  for (auto& v : c) v = 5.0 + r.normal();
  for (auto& v : s) v = static_cast<double>(1 + r.below(50));
  s[7] = 0;  // an empty cluster is skipped
  std::vector<std::tuple<double, std::int64_t, std::int64_t>> all;
  for (std::int64_t a = 0; a < k; ++a)
    for (std::int64_t b = a + 1; b < k; ++b) {
      if (s[a] == 0 || s[b] == 0) continue;
      double d2 = 0;
      for (std::int64_t t = 0; t < d; ++t) d2 += (c[a * d + t] - c[b * d + t]) * (c[a * d + t] - c[b * d + t]);
      all.emplace_back(std::sqrt(2 * s[a] * s[b] / (s[a] + s[b]) * d2), a, b);
    }
  std::sort(all.begin(), all.end());
  SilentJobContext ctx;
  for (std::int64_t top : {1, 10, 40}) {
    const auto got = mergeSuggestions(c.data(), s.data(), k, d, top, ctx);
    ASSERT_EQ(static_cast<std::int64_t>(got.size()), top);
    for (std::int64_t i = 0; i < top; ++i) {
      EXPECT_EQ(got[i].a, std::get<1>(all[i])) << i;
      EXPECT_EQ(got[i].b, std::get<2>(all[i])) << i;
      EXPECT_NEAR(got[i].height, std::get<0>(all[i]), 1e-12 * std::get<0>(all[i]));
      EXPECT_NEAR(got[i].deltaSse, 0.5 * got[i].height * got[i].height, 1e-12 * got[i].deltaSse);
    }
  }
  // More than there are pairs: all of them.
  const auto every = mergeSuggestions(c.data(), s.data(), k, d, 100000, ctx);
  EXPECT_EQ(every.size(), all.size());
}

TEST(MergeSuggestions, EdgeCases) {
  SilentJobContext ctx;
  const std::vector<double> c = {0, 0, 1, 1}, s = {1, 2};
  EXPECT_TRUE(mergeSuggestions(c.data(), s.data(), 1, 2, 5, ctx).empty());
  EXPECT_TRUE(mergeSuggestions(c.data(), s.data(), 2, 2, 0, ctx).empty());
  const auto one = mergeSuggestions(c.data(), s.data(), 2, 2, 5, ctx);
  ASSERT_EQ(one.size(), 1u);
  EXPECT_NEAR(one[0].height, std::sqrt(2.0 * 2.0 / 3.0 * 2.0), 1e-12);
  EXPECT_THROW(mergeSuggestions(c.data(), s.data(), 2, 2, -1, ctx), Error);
  const std::vector<double> neg = {1, -1};
  EXPECT_THROW(mergeSuggestions(c.data(), neg.data(), 2, 2, 1, ctx), Error);
  const std::vector<double> nan = {0, std::nan(""), 1, 1};
  EXPECT_THROW(mergeSuggestions(nan.data(), s.data(), 2, 2, 1, ctx), Error);
}

TEST(ClusterCentroids, MeansAndSizes) {
  const std::vector<float> x = {0, 0, 2, 2, 10, 10, 4, 4};
  const std::vector<std::int32_t> labels = {0, 0, 2, 0};
  const ClusterCentroids c = clusterCentroids(x.data(), 4, 2, labels.data(), 3);
  EXPECT_EQ(c.sizes, (std::vector<double>{3, 0, 1}));
  EXPECT_EQ(c.centroids, (std::vector<double>{2, 2, 0, 0, 10, 10}));
  const std::vector<std::int32_t> bad = {0, 3, 0, 0};
  EXPECT_THROW(clusterCentroids(x.data(), 4, 2, bad.data(), 3), Error);
}

TEST(SplitCluster, IsWardOnTheMembers) {
  const std::int64_t n = 300, d = 8;
  const auto x = test::mixture(n, d, 4, 21);
  SilentJobContext ctx;
  const auto labels = splitCluster(x.data(), n, d, 4, ctx);
  ASSERT_EQ(static_cast<std::int64_t>(labels.size()), n);
  EXPECT_EQ(*std::max_element(labels.begin(), labels.end()), 3);
  EXPECT_EQ(labels, cutToK(wardLinkage(x.data(), n, d, WardOptions{}, ctx), 4));
  EXPECT_EQ(splitCluster(x.data(), n, d, 1, ctx), std::vector<std::int32_t>(n, 0));
  EXPECT_EQ(splitCluster(x.data(), 1, d, 1, ctx), std::vector<std::int32_t>{0});
  EXPECT_THROW(splitCluster(x.data(), n, d, 0, ctx), Error);
  EXPECT_THROW(splitCluster(x.data(), 3, d, 4, ctx), Error);
}

}  // namespace
}  // namespace reef
