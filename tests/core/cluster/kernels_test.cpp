// The run-time selected kernels against the portable ones, and the screening bound.
#include "core/cluster/kernels.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <vector>

#include "core/cluster/neighbours.h"
#include "tests/core/cluster/cluster_test_util.h"

namespace reef::cluster_internal {
namespace {

TEST(Kernels, SelectedAgreesWithPortable) {
  const Kernels& fast = kernels();
  const Kernels& slow = portableKernels();
  RecordProperty("kernel", fast.name);
  test::Rng r(1);
  for (std::int64_t d : {1, 15, 16, 100, 512, 1300}) {
    const std::int64_t dp = ((d + kPad - 1) / kPad) * kPad;
    const int nq = 7, nc = 11;
    AlignedArray<float> q(nq * dp), c(nc * dp);
    AlignedArray<double> a(dp), b(dp);
    for (std::int64_t i = 0; i < nq * dp; ++i) q.data()[i] = (i % dp) < d ? static_cast<float>(r.normal()) : 0.0f;
    for (std::int64_t i = 0; i < nc * dp; ++i) c.data()[i] = (i % dp) < d ? static_cast<float>(r.normal()) : 0.0f;
    for (std::int64_t i = 0; i < dp; ++i) {
      a.data()[i] = i < d ? r.normal() : 0.0;
      b.data()[i] = i < d ? r.normal() : 0.0;
    }
    std::vector<float> o1(nq * nc), o2(nq * nc);
    fast.dotTile(q.data(), nq, c.data(), nc, dp, o1.data(), nc);
    slow.dotTile(q.data(), nq, c.data(), nc, dp, o2.data(), nc);
    const double u = std::ldexp(1.0, -24);
    for (int i = 0; i < nq; ++i)
      for (int j = 0; j < nc; ++j) {
        double exact = 0, mag = 0;
        for (std::int64_t t = 0; t < d; ++t) {
          exact += static_cast<double>(q.data()[i * dp + t]) * c.data()[j * dp + t];
          mag += std::abs(static_cast<double>(q.data()[i * dp + t]) * c.data()[j * dp + t]);
        }
        const double h = static_cast<double>(fast.roundingDepth(d));
        EXPECT_LE(std::abs(o1[i * nc + j] - exact), h * u / (1 - h * u) * mag + 1e-30) << d;
        const double hs = static_cast<double>(slow.roundingDepth(d));
        EXPECT_LE(std::abs(o2[i * nc + j] - exact), hs * u / (1 - hs * u) * mag + 1e-30) << d;
      }
    const double s1 = fast.sqDist(a.data(), b.data(), dp), s2 = slow.sqDist(a.data(), b.data(), dp);
    EXPECT_NEAR(s1, s2, 1e-13 * s2);
    EXPECT_EQ(fast.sqDist(a.data(), b.data(), dp), fast.sqDist(b.data(), a.data(), dp));  // symmetric
  }
}

TEST(Kernels, ScreensAgree) {
  test::Rng r(2);
  const int n = 37;
  std::vector<float> dots(n), tau(n);
  std::vector<double> H(n), G(n), I(n);
  for (int j = 0; j < n; ++j) {
    dots[j] = static_cast<float>(r.normal());
    H[j] = 2 + r.uniform();
    G[j] = 1e-3 * r.uniform();
    I[j] = 1.0 / (1 + r.below(5));
    tau[j] = static_cast<float>(2 + 4 * r.uniform());
  }
  for (const Kernels* k : {&kernels(), &portableKernels()}) {
    std::vector<int> idx(n);
    std::vector<double> t(n);
    const int c = k->screenRow(dots.data(), n, H.data(), G.data(), I.data(), 1.5, 1e-3, 0.5, 3.0, idx.data(), t.data());
    int expect = 0;
    for (int j = 0; j < n; ++j) {
      const double v = 1.5 + H[j] - 1e-3 * G[j] - 2.0 * dots[j];
      if (2 * v <= 3.0 * (0.5 + I[j])) {
        ASSERT_LT(expect, c);
        EXPECT_EQ(idx[expect], j);
        EXPECT_NEAR(t[expect], v, 1e-12);
        ++expect;
      }
    }
    EXPECT_EQ(c, expect) << k->name;
    const int c2 = k->screenCols(dots.data(), n, H.data(), G.data(), I.data(), tau.data(), 1.5, 1e-3, 0.5, idx.data(), t.data());
    expect = 0;
    for (int j = 0; j < n; ++j) {
      const double v = 1.5 + H[j] - 1e-3 * G[j] - 2.0 * dots[j];
      if (2 * v <= tau[j] * (0.5 + I[j])) ++expect;
    }
    EXPECT_EQ(c2, expect) << k->name;
  }
}

}  // namespace
}  // namespace reef::cluster_internal
