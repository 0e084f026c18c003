// Ward at survey scale (core/cluster/micro_ward.h): the weighted exact Ward above micro-clusters is
// Ward's own (integer weights = duplicated rows; one cell = the exact dendrogram's top rows), the
// joined dendrogram is a valid SciPy linkage whose cuts recover what exact Ward recovers, and bad
// options or weights are refused.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/cluster/cut.h"
#include "core/cluster/micro_ward.h"
#include "core/cluster/ward.h"
#include "core/util/error.h"
#include "core/util/job.h"
#include "tests/core/cluster/cluster_test_util.h"

namespace reef {
namespace {

std::vector<double> heights(const WardLinkage& z) {
  std::vector<double> h;
  for (std::int64_t r = 0; r < z.rows(); ++r) h.push_back(z.height(r));
  return h;
}

TEST(WeightedWard, IntegerWeightsAreDuplicatedRows) {
  const std::int64_t n = 200, d = 6;
  const std::vector<float> x = test::mixture(n, d, 12, 5);
  std::vector<double> w(static_cast<std::size_t>(n));
  std::vector<float> dup;
  for (std::int64_t i = 0; i < n; ++i) {
    w[static_cast<std::size_t>(i)] = static_cast<double>(1 + i % 3);
    for (int k = 0; k < 1 + i % 3; ++k) dup.insert(dup.end(), x.begin() + i * d, x.begin() + (i + 1) * d);
  }
  SilentJobContext ctx;
  const WardLinkage weighted = wardLinkageWeighted(x.data(), w.data(), n, d, WardOptions{}, ctx);
  const WardLinkage expanded = wardLinkage(dup.data(), static_cast<std::int64_t>(dup.size()) / d, d, WardOptions{}, ctx);
  // The expanded run merges each point's copies at height 0 first; its other merges are the weighted run's.
  std::vector<double> a = heights(weighted), b;
  for (double h : heights(expanded))
    if (h > 0) b.push_back(h);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_NEAR(a[i], b[i], 1e-9 * std::max(1.0, b[i])) << i;
  EXPECT_DOUBLE_EQ(weighted.size(weighted.rows() - 1), static_cast<double>(dup.size() / d));
}

TEST(MicroWard, OneCellIsTheExactDendrogramAboveItsCut) {
  const std::int64_t n = 600, d = 8, m = 50;
  const std::vector<float> x = test::mixture(n, d, 20, 9);
  SilentJobContext ctx;
  const WardLinkage exact = wardLinkage(x.data(), n, d, WardOptions{}, ctx);
  MicroWardOptions o;
  o.cellSize = n;  // one cell: its exact Ward, cut into m, then Ward of the m parts
  o.microClusters = m;
  const WardLinkage micro = microWardLinkage(x.data(), n, d, o, ctx);
  checkLinkage(micro.z.data(), n);
  // Every row of the exact dendrogram comes back (below the cut inside the micro-clusters, above
  // it from the weighted Ward of their centroids), with the same heights.
  const std::vector<double> he = heights(exact), hm = heights(micro);
  for (std::size_t i = 0; i < he.size(); ++i) EXPECT_NEAR(hm[i], he[i], 1e-5 * std::max(1.0, he[i])) << i;
  for (std::int64_t k : {2, 5, 20, 50})
    EXPECT_TRUE(test::samePartition(cutToK(micro, k), cutToK(exact, k))) << k;
}

TEST(MicroWard, ManyCellsRecoverTheMixtureLikeExactWard) {
  const std::int64_t n = 6000, d = 16, centres = 40;
  const std::vector<float> x = test::mixture(n, d, centres, 3, 4.0);
  SilentJobContext ctx;
  const WardLinkage exact = wardLinkage(x.data(), n, d, WardOptions{}, ctx);
  MicroWardOptions o;
  o.cellSize = 500;
  MicroWardStats stats;
  const WardLinkage micro = microWardLinkage(x.data(), n, d, o, ctx, &stats);
  checkLinkage(micro.z.data(), n);
  EXPECT_NEAR(static_cast<double>(stats.microClusters), static_cast<double>(defaultMicroClusters(n)), 20);  // shares rounded per cell
  EXPECT_GE(stats.coarseCells, 10);
  for (std::int64_t r = 1; r < micro.rows(); ++r) EXPECT_LE(micro.height(r - 1), micro.height(r));
  EXPECT_DOUBLE_EQ(micro.size(micro.rows() - 1), static_cast<double>(n));
  // Well-separated centres: exact Ward's cut at their number is the mixture; the micro version's too.
  EXPECT_TRUE(test::samePartition(cutToK(micro, centres), cutToK(exact, centres)));
}

TEST(MicroWard, RefusesBadInputAndOptions) {
  SilentJobContext ctx;
  const std::vector<float> x = test::gaussian(10, 3, 1);
  std::vector<double> w(10, 1.0);
  w[4] = 0;
  EXPECT_THROW(wardLinkageWeighted(x.data(), w.data(), 10, 3, WardOptions{}, ctx), Error);
  w[4] = std::nan("");
  EXPECT_THROW(wardLinkageWeighted(x.data(), w.data(), 10, 3, WardOptions{}, ctx), Error);
  MicroWardOptions o;
  o.iterations = 0;
  EXPECT_THROW(microWardLinkage(x.data(), 10, 3, o, ctx), Error);
  o = MicroWardOptions{};
  o.cellSize = 1;
  EXPECT_THROW(microWardLinkage(x.data(), 10, 3, o, ctx), Error);
  std::vector<float> bad = x;
  bad[7] = std::nanf("");
  EXPECT_THROW(microWardLinkage(bad.data(), 10, 3, MicroWardOptions{}, ctx), Error);
  EXPECT_THROW(parseWardMethod("fast"), Error);
  EXPECT_FALSE(usesMicro(WardMethod::Auto, kAutoExactLimit));
  EXPECT_TRUE(usesMicro(WardMethod::Auto, kAutoExactLimit + 1));
  EXPECT_TRUE(usesMicro(WardMethod::Micro, 10));
  EXPECT_FALSE(usesMicro(WardMethod::Exact, 10000000));
}

}  // namespace
}  // namespace reef
