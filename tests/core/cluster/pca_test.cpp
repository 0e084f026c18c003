#include "core/cluster/pca.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/util/error.h"
#include "tests/core/cluster/cluster_test_util.h"

namespace reef {
namespace {

// n rows with variance sigma_j^2 = 4 * 0.7^j along orthonormal directions (a random rotation),
// plus a mean of 3.
std::vector<float> anisotropic(std::int64_t n, std::int64_t d, std::uint64_t seed, std::vector<double>& dirs) {
  test::Rng r(seed);
  dirs.assign(static_cast<std::size_t>(d * d), 0.0);  // Gram-Schmidt of random vectors
  for (std::int64_t i = 0; i < d; ++i) {
    double* v = dirs.data() + i * d;
    for (std::int64_t t = 0; t < d; ++t) v[t] = r.normal();
    for (std::int64_t p = 0; p < i; ++p) {
      const double* u = dirs.data() + p * d;
      double dot = 0;
      for (std::int64_t t = 0; t < d; ++t) dot += u[t] * v[t];
      for (std::int64_t t = 0; t < d; ++t) v[t] -= dot * u[t];
    }
    double norm = 0;
    for (std::int64_t t = 0; t < d; ++t) norm += v[t] * v[t];
    for (std::int64_t t = 0; t < d; ++t) v[t] /= std::sqrt(norm);
  }
  std::vector<float> x(static_cast<std::size_t>(n * d));
  std::vector<double> row(static_cast<std::size_t>(d));
  for (std::int64_t i = 0; i < n; ++i) {
    std::fill(row.begin(), row.end(), 3.0);
    for (std::int64_t j = 0; j < d; ++j) {
      const double z = 2.0 * std::pow(0.7, 0.5 * static_cast<double>(j)) * r.normal();
      for (std::int64_t t = 0; t < d; ++t) row[t] += z * dirs[j * d + t];
    }
    for (std::int64_t t = 0; t < d; ++t) x[i * d + t] = static_cast<float>(row[t]);
  }
  return x;
}

void expectGoodModel(const PcaModel& m, const std::vector<double>& dirs, std::int64_t checkTop, double tol) {
  const std::int64_t d = m.d;
  for (std::int64_t c = 0; c < m.dims; ++c)
    for (std::int64_t e = 0; e <= c; ++e) {
      double dot = 0;
      for (std::int64_t t = 0; t < d; ++t) dot += m.components[c * d + t] * m.components[e * d + t];
      EXPECT_NEAR(dot, c == e ? 1.0 : 0.0, 1e-5) << c << "," << e;
    }
  for (std::int64_t c = 1; c < m.dims; ++c) EXPECT_LE(m.variance[c], m.variance[c - 1] * (1 + 1e-9));
  for (std::int64_t c = 0; c < checkTop; ++c) {
    double dot = 0;
    for (std::int64_t t = 0; t < d; ++t) dot += m.components[c * d + t] * dirs[c * d + t];
    EXPECT_GT(std::abs(dot), 1 - tol) << "component " << c;
    EXPECT_NEAR(m.variance[c], 4 * std::pow(0.7, static_cast<double>(c)), 0.1 * 4 * std::pow(0.7, static_cast<double>(c)));
  }
}

TEST(Pca, ExactFindsTheDirections) {
  const std::int64_t n = 6000, d = 24;
  std::vector<double> dirs;
  const auto x = anisotropic(n, d, 3, dirs);
  PcaOptions o;
  o.dims = 8;
  SilentJobContext ctx;
  const PcaModel m = fitPca(x.data(), n, d, o, ctx);
  EXPECT_EQ(m.dims, 8);
  for (double v : m.mean) EXPECT_NEAR(v, 3.0, 0.1);
  expectGoodModel(m, dirs, 4, 0.02);
  // The projection has the components' variances, uncorrelated.
  std::vector<float> y(static_cast<std::size_t>(n * o.dims));
  m.project(x.data(), n, y.data());
  for (std::int64_t c = 0; c < o.dims; ++c) {
    double s = 0, s2 = 0;
    for (std::int64_t i = 0; i < n; ++i) {
      s += y[i * o.dims + c];
      s2 += static_cast<double>(y[i * o.dims + c]) * y[i * o.dims + c];
    }
    EXPECT_NEAR(s / n, 0.0, 1e-3);
    EXPECT_NEAR((s2 - s * s / n) / (n - 1), m.variance[c], 1e-3 * m.variance[0]);
  }
}

TEST(Pca, RandomizedAgreesWithExact) {
  const std::int64_t n = 3000, d = 200;
  std::vector<double> dirs;
  const auto x = anisotropic(n, d, 5, dirs);
  SilentJobContext ctx;
  PcaOptions exact;
  exact.dims = 10;
  PcaOptions randomized = exact;
  randomized.exactMaxDim = 0;
  const PcaModel a = fitPca(x.data(), n, d, exact, ctx);
  const PcaModel b = fitPca(x.data(), n, d, randomized, ctx);
  expectGoodModel(b, dirs, 4, 0.02);
  for (std::int64_t c = 0; c < 6; ++c) {
    double dot = 0;
    for (std::int64_t t = 0; t < d; ++t) dot += a.components[c * d + t] * b.components[c * d + t];
    EXPECT_GT(dot, 0.99) << "component " << c;  // same sign convention too
    EXPECT_NEAR(b.variance[c], a.variance[c], 1e-3 * a.variance[c]);
  }
  EXPECT_NEAR(a.totalVariance, b.totalVariance, 1e-9 * a.totalVariance);
}

TEST(Pca, ReduceAndRankDeficientData) {
  // rank 3 in 10 dimensions: components beyond 3 have zero variance but stay orthonormal
  const std::int64_t n = 500, d = 10;
  test::Rng r(9);
  std::vector<float> x(static_cast<std::size_t>(n * d));
  for (std::int64_t i = 0; i < n; ++i) {
    const double a = r.normal(), b = r.normal(), c = r.normal();
    for (std::int64_t t = 0; t < d; ++t) x[i * d + t] = static_cast<float>(a * t + b * (t % 3) + c * (t == 4));
  }
  SilentJobContext ctx;
  for (std::int64_t maxExact : {1024, 0}) {
    PcaOptions o;
    o.dims = 6;
    o.exactMaxDim = maxExact;
    const PcaModel m = fitPca(x.data(), n, d, o, ctx);
    for (std::int64_t c = 3; c < 6; ++c) EXPECT_LT(m.variance[c], 1e-6 * m.variance[0]);
    for (std::int64_t c = 0; c < 6; ++c) {
      double norm = 0;
      for (std::int64_t t = 0; t < d; ++t) norm += m.components[c * d + t] * m.components[c * d + t];
      EXPECT_NEAR(norm, 1.0, 1e-6);
    }
    const auto y = pcaReduce(x.data(), n, d, o, ctx);
    EXPECT_EQ(static_cast<std::int64_t>(y.size()), n * 6);
  }
}

TEST(Pca, BadInput) {
  SilentJobContext ctx;
  std::vector<float> x(40, 1.0f);
  PcaOptions o;
  o.dims = 2;
  EXPECT_THROW(fitPca(x.data(), 1, 4, o, ctx), Error);
  EXPECT_THROW(fitPca(x.data(), 10, 0, o, ctx), Error);
  EXPECT_THROW(fitPca(nullptr, 10, 4, o, ctx), Error);
  o.dims = 5;
  EXPECT_THROW(fitPca(x.data(), 10, 4, o, ctx), Error);
  o.dims = 0;
  EXPECT_THROW(fitPca(x.data(), 10, 4, o, ctx), Error);
  o.dims = 2;
  x[7] = std::nanf("");
  try {
    fitPca(x.data(), 10, 4, o, ctx);
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("observation 1"), std::string::npos) << e.what();
  }
  x[7] = 1;
  SilentJobContext cancelled;
  cancelled.cancel();
  EXPECT_THROW(fitPca(x.data(), 10, 4, o, cancelled), Cancelled);
}

}  // namespace
}  // namespace reef
