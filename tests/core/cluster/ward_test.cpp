#include "core/cluster/ward.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/cluster/cut.h"
#include "core/util/error.h"
#include "core/util/npy.h"
#include "tests/core/cluster/cluster_test_util.h"

namespace reef {
namespace {

using test::Rng;

// O(n^2) memory reference: the greedy algorithm on the full matrix of squared Ward distances,
// updated by Lance-Williams, in double. Returns the sorted heights.
std::vector<double> naiveWardHeights(const std::vector<float>& x, std::int64_t n, std::int64_t d) {
  std::vector<double> D(static_cast<std::size_t>(n * n), 0.0);
  for (std::int64_t i = 0; i < n; ++i)
    for (std::int64_t j = 0; j < n; ++j) {
      double s = 0;
      for (std::int64_t t = 0; t < d; ++t) {
        const double v = static_cast<double>(x[i * d + t]) - x[j * d + t];
        s += v * v;
      }
      D[i * n + j] = s;  // ward2 of two singletons = |xi - xj|^2
    }
  std::vector<double> size(static_cast<std::size_t>(n), 1.0);
  std::vector<char> alive(static_cast<std::size_t>(n), 1);
  std::vector<double> heights;
  for (std::int64_t step = 0; step + 1 < n; ++step) {
    std::int64_t bi = -1, bj = -1;
    double best = std::numeric_limits<double>::infinity();
    for (std::int64_t i = 0; i < n; ++i)
      for (std::int64_t j = i + 1; j < n; ++j)
        if (alive[i] && alive[j] && D[i * n + j] < best) {
          best = D[i * n + j];
          bi = i;
          bj = j;
        }
    heights.push_back(std::sqrt(best));
    for (std::int64_t k = 0; k < n; ++k) {
      if (!alive[k] || k == bi || k == bj) continue;
      const double nk = size[k], ni = size[bi], nj = size[bj];
      const double v = ((ni + nk) * D[bi * n + k] + (nj + nk) * D[bj * n + k] - nk * best) / (ni + nj + nk);
      D[bi * n + k] = D[k * n + bi] = v;
    }
    size[bi] += size[bj];
    alive[bj] = 0;
  }
  std::sort(heights.begin(), heights.end());
  return heights;
}

double maxRelDiff(const std::vector<double>& a, const std::vector<double>& b) {
  double worst = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double scale = std::max(std::abs(a[i]), std::abs(b[i]));
    if (scale > 0) worst = std::max(worst, std::abs(a[i] - b[i]) / scale);
  }
  return worst;
}

std::vector<double> heights(const WardLinkage& z) {
  std::vector<double> h;
  for (std::int64_t i = 0; i < z.rows(); ++i) h.push_back(z.height(i));
  return h;
}

WardLinkage ward(const std::vector<float>& x, std::int64_t n, std::int64_t d, WardOptions o = {}) {
  SilentJobContext ctx;
  return wardLinkage(x.data(), n, d, o, ctx);
}

TEST(WardLinkage, SmallExampleInScipyFormat) {
  const std::vector<float> x = {0, 1, 5, 6};
  const WardLinkage z = ward(x, 4, 1);
  ASSERT_EQ(z.n, 4);
  ASSERT_EQ(z.z.size(), 12u);
  const std::vector<double> expect = {0, 1, 1, 2, 2, 3, 1, 2, 4, 5, 5 * std::sqrt(2.0), 4};
  for (std::size_t i = 0; i < expect.size(); ++i) EXPECT_NEAR(z.z[i], expect[i], 1e-12) << i;
  EXPECT_NO_THROW(checkLinkage(z.z.data(), z.n));
}

TEST(WardLinkage, MatchesNaiveReference) {
  for (std::int64_t d : {1, 3, 17, 64}) {
    const std::int64_t n = 150;
    const auto x = test::mixture(n, d, 6, 10 + d);
    const WardLinkage z = ward(x, n, d);
    EXPECT_NO_THROW(checkLinkage(z.z.data(), z.n));
    EXPECT_LT(maxRelDiff(heights(z), naiveWardHeights(x, n, d)), 1e-10) << "d = " << d;
  }
}

TEST(WardLinkage, RowsAreSortedAndSizesAddUp) {
  const std::int64_t n = 700, d = 24;
  const auto x = test::gaussian(n, d, 3);
  const WardLinkage z = ward(x, n, d);
  for (std::int64_t i = 1; i < z.rows(); ++i) EXPECT_LE(z.height(i - 1), z.height(i));
  EXPECT_EQ(z.size(z.rows() - 1), n);
  EXPECT_NO_THROW(checkLinkage(z.z.data(), z.n));  // children before parents, sizes = sums
}

TEST(WardLinkage, IndependentOfThreadsAndListLength) {
  const std::int64_t n = 1200, d = 40;
  const auto x = test::mixture(n, d, 12, 5);
  WardOptions base;
  base.numThreads = 1;
  const WardLinkage ref = ward(x, n, d, base);
  for (int threads : {2, 3}) {
    WardOptions o = base;
    o.numThreads = threads;
    EXPECT_EQ(ward(x, n, d, o).z, ref.z) << threads << " threads";  // bit-identical
  }
  for (int k : {1, 2, 7, 100}) {
    WardOptions o = base;
    o.neighbours = k;
    const WardLinkage z = ward(x, n, d, o);
    EXPECT_LT(maxRelDiff(heights(z), heights(ref)), 1e-12) << "neighbours " << k;
    EXPECT_TRUE(test::samePartition(cutToK(z, 12), cutToK(ref, 12))) << "neighbours " << k;
  }
}

TEST(WardLinkage, AllDuplicates) {
  const std::int64_t n = 50, d = 7;
  std::vector<float> x(static_cast<std::size_t>(n * d), 0.25f);
  const WardLinkage z = ward(x, n, d);
  for (std::int64_t i = 0; i < z.rows(); ++i) EXPECT_EQ(z.height(i), 0.0);
  EXPECT_EQ(z.size(z.rows() - 1), n);
  EXPECT_NO_THROW(checkLinkage(z.z.data(), z.n));
}

TEST(WardLinkage, TwoGroupsOfDuplicates) {
  const std::int64_t n = 50, d = 3;
  std::vector<float> x(static_cast<std::size_t>(n * d));
  for (std::int64_t i = 0; i < n; ++i)
    for (std::int64_t t = 0; t < d; ++t) x[i * d + t] = (i % 2) ? 1.0f : 3.0f;  // 25 and 25 copies
  const WardLinkage z = ward(x, n, d);
  for (std::int64_t i = 0; i + 1 < z.rows(); ++i) EXPECT_EQ(z.height(i), 0.0);
  // sqrt(2 * 25 * 25 / 50) * |(3,3,3) - (1,1,1)| = 5 * 2 sqrt(3)
  EXPECT_NEAR(z.height(z.rows() - 1), 10 * std::sqrt(3.0), 1e-12);
  const auto labels = cutToK(z, 2);
  for (std::int64_t i = 0; i < n; ++i) EXPECT_EQ(labels[i], i % 2);
}

TEST(WardLinkage, ScalesExactlyByPowersOfTwo) {
  const std::int64_t n = 400, d = 16;
  const auto x = test::mixture(n, d, 5, 8);
  const WardLinkage ref = ward(x, n, d);
  for (int e : {-100, -60, 40, 100}) {
    std::vector<float> y(x);
    for (auto& v : y) v = std::ldexp(v, e);
    const WardLinkage z = ward(y, n, d);
    ASSERT_EQ(z.rows(), ref.rows());
    for (std::int64_t i = 0; i < z.rows(); ++i) {
      EXPECT_EQ(z.height(i), std::ldexp(ref.height(i), e)) << "2^" << e << " row " << i;
      EXPECT_EQ(z.a(i), ref.a(i));
      EXPECT_EQ(z.b(i), ref.b(i));
    }
  }
}

TEST(WardLinkage, NearDuplicatesFarFromTheOrigin) {
  // Two far groups (+-1000 in every coordinate, so |x| stays ~5700 after centring), each of 10
  // tight clumps whose members are 1e-2 apart: the float screening values (error ~1e-5 |x|^2) are
  // pure cancellation noise at that scale; only the exact double recomputation gets them right.
  const std::int64_t n = 300, d = 32;
  Rng r(4);
  std::vector<double> clump(static_cast<std::size_t>(20 * d));
  for (auto& v : clump) v = r.normal();
  std::vector<float> x(static_cast<std::size_t>(n * d));
  for (std::int64_t i = 0; i < n; ++i) {
    const double side = (i % 2) ? 1000.0 : -1000.0;
    for (std::int64_t t = 0; t < d; ++t)
      x[i * d + t] = static_cast<float>(side + clump[(i % 20) * d + t] + 1e-2 * r.normal());
  }
  const WardLinkage z = ward(x, n, d);
  EXPECT_LT(maxRelDiff(heights(z), naiveWardHeights(x, n, d)), 1e-8);
}

// Replays z row by row with exact centroids: each merge must be a minimum-cost merge of its step.
// Returns the largest relative excess of a merge height over that minimum.
double greedyExcess(const std::vector<float>& x, std::int64_t n, std::int64_t d, const WardLinkage& z) {
  std::vector<std::vector<double>> cent(static_cast<std::size_t>(2 * n - 1));
  std::vector<double> size(static_cast<std::size_t>(2 * n - 1), 1.0);
  std::vector<std::int64_t> live;
  for (std::int64_t i = 0; i < n; ++i) {
    cent[i].assign(x.begin() + i * d, x.begin() + (i + 1) * d);
    live.push_back(i);
  }
  double worst = 0;
  for (std::int64_t r = 0; r < z.rows(); ++r) {
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t p = 0; p < live.size(); ++p)
      for (std::size_t q = p + 1; q < live.size(); ++q) {
        const std::int64_t a = live[p], b = live[q];
        double s = 0;
        for (std::int64_t t = 0; t < d; ++t) s += (cent[a][t] - cent[b][t]) * (cent[a][t] - cent[b][t]);
        best = std::min(best, std::sqrt(2 * size[a] * size[b] / (size[a] + size[b]) * s));
      }
    const auto a = static_cast<std::int64_t>(z.a(r)), b = static_cast<std::int64_t>(z.b(r));
    worst = std::max(worst, (z.height(r) - best) / std::max(best, 1e-300));
    const std::int64_t c = n + r;
    size[c] = size[a] + size[b];
    cent[c].resize(static_cast<std::size_t>(d));
    for (std::int64_t t = 0; t < d; ++t) cent[c][t] = (size[a] * cent[a][t] + size[b] * cent[b][t]) / size[c];
    live.erase(std::remove_if(live.begin(), live.end(), [&](std::int64_t v) { return v == a || v == b; }), live.end());
    live.push_back(c);
  }
  return worst;
}

TEST(WardLinkage, ExactTiesGiveAValidGreedyDendrogram) {
  // Integer grid points: duplicates and equal distances everywhere. Tie-breaking may differ from
  // SciPy (so may later heights), but every merge must be a minimum-cost merge of its step.
  for (std::uint64_t seed : {1, 2, 3}) {
    const std::int64_t n = 120, d = 3;
    Rng r(seed);
    std::vector<float> x(static_cast<std::size_t>(n * d));
    for (auto& v : x) v = static_cast<float>(r.below(3));
    for (int k : {1, 24}) {
      WardOptions o;
      o.neighbours = k;
      const WardLinkage z = ward(x, n, d, o);
      EXPECT_NO_THROW(checkLinkage(z.z.data(), z.n));
      EXPECT_LT(greedyExcess(x, n, d, z), 1e-12) << "seed " << seed << " k " << k;
    }
  }
}

TEST(WardLinkage, TightGroupsFarFromTheCentre) {
  // 2 x 1000 points within 1e-4 of +-100 (so about 13 float ulps of spread: heavy ties): the float
  // screening cannot separate any two members of a group. Must stay fast (it once took minutes)
  // and exact.
  const std::int64_t n = 2000, d = 32;
  Rng r(7);
  std::vector<float> x(static_cast<std::size_t>(n * d));
  for (std::int64_t i = 0; i < n; ++i)
    for (std::int64_t t = 0; t < d; ++t) x[i * d + t] = static_cast<float>((i % 2 ? 100.0 : -100.0) + 1e-4 * r.normal());
  WardStats stats;
  SilentJobContext ctx;
  const WardLinkage z = wardLinkage(x.data(), n, d, WardOptions{}, ctx, &stats);
  // Work, not time (a shared machine's seconds say little): screening that fails on ties falls back
  // to exact evaluations of every pair after every merge, O(n^3). Measured: 3.53M exact
  // evaluations (0.88 n^2), 4,095 full searches (2 n), 43 rounds.
  std::printf("tight groups: %lld exact evals, %lld screened pairs, %lld full searches, %lld rounds\n",
              static_cast<long long>(stats.exactEvals), static_cast<long long>(stats.screenedPairs),
              static_cast<long long>(stats.fullSearches), static_cast<long long>(stats.rounds));
  EXPECT_LE(stats.exactEvals, 2 * n * n);
  EXPECT_LE(stats.fullSearches, 4 * n);
  EXPECT_LE(stats.rounds, 200);
  // the top merge joins the two groups: sqrt(2 * 1000 * 1000 / 2000) * 200 sqrt(32)
  EXPECT_NEAR(z.height(n - 2), std::sqrt(1000.0) * 200 * std::sqrt(32.0), 1e-3);
  std::vector<float> half;  // each group's own dendrogram is a valid greedy one
  for (std::int64_t i = 0; i < 300; ++i) half.insert(half.end(), x.begin() + 2 * i * d, x.begin() + (2 * i + 1) * d);
  EXPECT_LT(greedyExcess(half, 300, d, ward(half, 300, d)), 1e-9);
}

TEST(WardLinkage, BadInput) {
  SilentJobContext ctx;
  WardOptions o;
  std::vector<float> x(20, 1.0f);
  auto message = [&](const float* data, std::int64_t n, std::int64_t d, const WardOptions& opt) {
    try {
      wardLinkage(data, n, d, opt, ctx);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  EXPECT_NE(message(x.data(), 1, 4, o).find("at least 2 observations"), std::string::npos);
  EXPECT_NE(message(x.data(), 0, 4, o).find("at least 2 observations"), std::string::npos);
  EXPECT_NE(message(x.data(), 5, 0, o).find("at least 1 dimension"), std::string::npos);
  EXPECT_NE(message(nullptr, 5, 4, o).find("no data"), std::string::npos);
  x[3 * 4 + 2] = std::numeric_limits<float>::quiet_NaN();
  const std::string nan = message(x.data(), 5, 4, o);
  EXPECT_NE(nan.find("observation 3"), std::string::npos) << nan;
  EXPECT_NE(nan.find("NaN"), std::string::npos) << nan;
  EXPECT_NE(nan.find("dimension 2"), std::string::npos) << nan;
  x[3 * 4 + 2] = 1;
  x[4 * 4 + 0] = -std::numeric_limits<float>::infinity();
  EXPECT_NE(message(x.data(), 5, 4, o).find("infinite"), std::string::npos);
  x[4 * 4 + 0] = 1;
  WardOptions bad;
  bad.neighbours = 0;
  EXPECT_NE(message(x.data(), 5, 4, bad).find("neighbours"), std::string::npos);
  bad = WardOptions{};
  bad.numThreads = -1;
  EXPECT_NE(message(x.data(), 5, 4, bad).find("threads must be in [0, 1024], got -1"), std::string::npos);
}

TEST(WardLinkage, CancelledBeforeStart) {
  const auto x = test::gaussian(100, 4, 1);
  SilentJobContext ctx;
  ctx.cancel();
  EXPECT_THROW(wardLinkage(x.data(), 100, 4, WardOptions{}, ctx), Cancelled);
}

TEST(WardLinkage, CancelledDuringNeighbourPass) {
  const std::int64_t n = 3000, d = 64;
  const auto x = test::gaussian(n, d, 2);
  CallbackJobContext* self = nullptr;
  CallbackJobContext ctx([&](std::int64_t, std::int64_t, const std::string& text) {
    if (text == "ward: neighbours") self->cancel();
  });
  self = &ctx;
  EXPECT_THROW(wardLinkage(x.data(), n, d, WardOptions{}, ctx), Cancelled);
}

TEST(WardLinkage, CancelledDuringMerges) {
  const std::int64_t n = 3000, d = 16;
  const auto x = test::gaussian(n, d, 2);
  CallbackJobContext* self = nullptr;
  std::int64_t merges = 0;
  CallbackJobContext ctx([&](std::int64_t done, std::int64_t, const std::string& text) {
    if (text == "ward" && done > 0) {
      merges = done;
      self->cancel();
    }
  });
  self = &ctx;
  EXPECT_THROW(wardLinkage(x.data(), n, d, WardOptions{}, ctx), Cancelled);
  EXPECT_GT(merges, 0);
  EXPECT_LT(merges, n - 1);
}

TEST(WardLinkage, ReportsProgress) {
  const std::int64_t n = 2000, d = 8;
  const auto x = test::gaussian(n, d, 6);
  std::vector<std::int64_t> done;
  bool neighbours = false, sane = true;
  CallbackJobContext ctx([&](std::int64_t dn, std::int64_t total, const std::string& text) {
    if (text == "ward: neighbours") {
      neighbours = true;
      sane = sane && total == n && dn >= 0 && dn <= n;
    } else {
      EXPECT_EQ(text, "ward");
      EXPECT_EQ(total, n - 1);
      done.push_back(dn);
    }
  });
  WardStats stats;
  wardLinkage(x.data(), n, d, WardOptions{}, ctx, &stats);
  EXPECT_TRUE(neighbours);
  EXPECT_TRUE(sane);
  ASSERT_FALSE(done.empty());
  EXPECT_TRUE(std::is_sorted(done.begin(), done.end()));
  EXPECT_EQ(done.back(), n - 1);
  EXPECT_EQ(stats.uniquePoints, n);
  EXPECT_GT(stats.rounds, 0);
  EXPECT_GE(stats.fullSearches, n);
}

// ---- against SciPy -------------------------------------------------------------------------

struct Case {
  const char* name;
  std::int64_t n, d;
  int kind;  // 0 gaussian, 1 mixture, 2 duplicates, 3 offset (mean 1000, sd 0.01)
  std::uint64_t seed;
};

std::ostream& operator<<(std::ostream& os, const Case& c) { return os << c.name; }

class WardVsScipy : public ::testing::TestWithParam<Case> {};

TEST_P(WardVsScipy, HeightsAndCutsAgree) {
  if (!test::scipyMissing().empty()) GTEST_SKIP() << test::scipyMissing();
  const Case c = GetParam();
  std::vector<float> x;
  switch (c.kind) {
    case 0: x = test::gaussian(c.n, c.d, c.seed); break;
    case 1: x = test::mixture(c.n, c.d, std::max<std::int64_t>(2, c.n / 100), c.seed); break;
    case 2: x = test::duplicates(c.n, c.d, c.seed); break;
    default: x = test::gaussian(c.n, c.d, c.seed, 0.01, 1000.0); break;
  }
  test::TempDir dir;
  writeNpyF32(dir.file("x.npy"), {c.n, c.d}, x.data());
  const std::vector<std::int64_t> ks = {2, 3, 5, 10, 20, 50};
  std::string kl;
  for (auto k : ks) kl += std::to_string(k) + ",";
  ASSERT_EQ(test::runPython("scipy_reference.py", {dir.file("x.npy"), dir.path(), kl}), 0);

  const WardLinkage ours = ward(x, c.n, c.d);
  const NpyArray ref = readNpy(dir.file("linkage.npy"));
  ASSERT_EQ(ref.shape, (std::vector<std::int64_t>{c.n - 1, 4}));
  const std::vector<double>& rz = ref.data;

  // Heights: the same sorted sequence.
  std::vector<double> rh;
  for (std::int64_t i = 0; i < c.n - 1; ++i) rh.push_back(rz[4 * i + 2]);
  const double rel = maxRelDiff(heights(ours), rh);
  EXPECT_LT(rel, 1e-4);
  RecordProperty("max_relative_height_difference", std::to_string(rel));
  double absTol = 0;  // heights that are zero in one are tiny in the other
  for (double h : rh) absTol = std::max(absTol, h);
  for (std::int64_t i = 0; i < c.n - 1; ++i) {
    const double a = ours.height(i), b = rh[static_cast<std::size_t>(i)];
    EXPECT_LE(std::abs(a - b), 1e-4 * std::max(std::abs(a), std::abs(b)) + 1e-12 * absTol) << "row " << i;
  }

  const NpyArray thresholds = readNpy(dir.file("thresholds.npy"));
  for (std::size_t t = 0; t < ks.size(); ++t) {
    const std::int64_t k = ks[t];
    const NpyArray maxclust = readNpy(dir.file("maxclust_" + std::to_string(k) + ".npy"));
    const NpyArray distance = readNpy(dir.file("distance_" + std::to_string(k) + ".npy"));
    // Our cuts of SciPy's own tree agree with fcluster exactly.
    EXPECT_TRUE(test::samePartition(cutAtHeight(rz.data(), c.n, thresholds.data[t]), distance.data)) << "k " << k;
    const double lo = rz[4 * (c.n - k - 1) + 2], hi = rz[4 * (c.n - k) + 2];
    if (hi > lo) {
      EXPECT_TRUE(test::samePartition(cutToK(rz.data(), c.n, k), maxclust.data)) << "k " << k;
    }
    // Our tree cut at k agrees with SciPy's wherever the cut is not at a (near-)tie.
    if (hi > lo * (1 + 1e-6)) {
      EXPECT_TRUE(test::samePartition(cutToK(ours, k), maxclust.data)) << "k " << k;
      EXPECT_TRUE(test::samePartition(cutAtHeight(ours, thresholds.data[t]), distance.data)) << "k " << k;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(
    Data, WardVsScipy,
    ::testing::Values(Case{"gauss_300x8", 300, 8, 0, 1}, Case{"gauss_1000x64", 1000, 64, 0, 2},
                      Case{"gauss_2000x512", 2000, 512, 0, 3}, Case{"mixture_1500x32", 1500, 32, 1, 4},
                      Case{"mixture_2000x512", 2000, 512, 1, 5}, Case{"duplicates_1000x16", 1000, 16, 2, 6},
                      Case{"duplicates_800x512", 800, 512, 2, 7}, Case{"offset_800x32", 800, 32, 3, 8},
                      Case{"line_500x1", 500, 1, 0, 9}, Case{"mixture_4000x16", 4000, 16, 1, 10}),
    [](const ::testing::TestParamInfo<Case>& info) { return std::string(info.param.name); });

}  // namespace
}  // namespace reef
