#include "core/cluster/pca.h"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <mutex>

#include "core/cluster/parallel.h"
#include "core/util/error.h"

namespace reef {

const OptionTable<PcaOptions>& PcaOptions::table() {
  using O = PcaOptions;
  static const OptionTable<O> t =
      OptionTable<O>()
          .integer("dims", &O::dims, "principal components kept", 1, kOptionUnbounded)
          .integer("exact_max_dim", &O::exactMaxDim, "largest input dimension decomposed exactly", 0, kOptionUnbounded)
          .integer("power_iterations", &O::powerIterations, "randomized PCA: subspace iterations", 0, 100)
          .integer("oversampling", &O::oversampling, "randomized PCA: extra vectors", 0, 1000)
          .uint64("seed", &O::seed, "of the random start")
          .integer("threads", &O::numThreads, "threads (0 = all cores)", 0, 1024);
  return t;
}

void PcaOptions::check() const { table().check(*this); }

namespace {

using MatD = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic>;
using MatF = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic>;
using RowMatF = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
constexpr std::int64_t kRows = 512;  // rows per block

// Deterministic N(0, 1) values (SplitMix64 + Box-Muller), the same on every platform.
class Normal {
 public:
  explicit Normal(std::uint64_t seed) : m_state(seed) {}
  double next() {
    if (m_has) {
      m_has = false;
      return m_spare;
    }
    const double u1 = (static_cast<double>(bits() >> 11) + 1.0) * 0x1.0p-53;
    const double u2 = static_cast<double>(bits() >> 11) * 0x1.0p-53;
    const double r = std::sqrt(-2.0 * std::log(u1));
    m_spare = r * std::sin(2.0 * M_PI * u2);
    m_has = true;
    return r * std::cos(2.0 * M_PI * u2);
  }

 private:
  std::uint64_t bits() {
    std::uint64_t z = (m_state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }
  std::uint64_t m_state;
  double m_spare = 0;
  bool m_has = false;
};

// Orthonormal columns spanning those of Y (thin Householder QR).
MatD orthonormal(const MatD& Y) {
  Eigen::HouseholderQR<MatD> qr(Y);
  return qr.householderQ() * MatD::Identity(Y.rows(), Y.cols());
}

// Sign convention: the largest-magnitude coordinate of each component is positive.
void fixSigns(PcaModel& m) {
  for (std::int64_t c = 0; c < m.dims; ++c) {
    double* v = m.components.data() + c * m.d;
    std::int64_t best = 0;
    for (std::int64_t j = 1; j < m.d; ++j)
      if (std::abs(v[j]) > std::abs(v[best])) best = j;
    if (v[best] < 0)
      for (std::int64_t j = 0; j < m.d; ++j) v[j] = -v[j];
  }
}

class Fitter {
 public:
  Fitter(const float* X, std::int64_t n, std::int64_t d, const PcaOptions& o, JobContext& ctx)
      : m_x(X), m_n(n), m_d(d), m_opt(o), m_ctx(ctx), m_pool(o.numThreads) {}

  PcaModel fit();

 private:
  std::int64_t blocks() const { return (m_n + kRows - 1) / kRows; }
  // Centred rows [r0, r0 + rows) as a rows x d float matrix.
  RowMatF block(std::int64_t r0, std::int64_t rows) const {
    RowMatF B(rows, m_d);
    for (std::int64_t i = 0; i < rows; ++i)
      for (std::int64_t j = 0; j < m_d; ++j)
        B(i, j) = static_cast<float>(static_cast<double>(m_x[(r0 + i) * m_d + j]) - m_mean[j]);
    return B;
  }
  void exact(PcaModel& m);
  void randomized(PcaModel& m);
  // Y = A W (n x l) for W (d x l), A the centred data.
  MatD times(const MatD& W);
  // A^T Q (d x l) for Q (n x l).
  MatD transposeTimes(const MatD& Q);
  void step(const char* what);

  const float* m_x;
  std::int64_t m_n, m_d;
  PcaOptions m_opt;
  JobContext& m_ctx;
  cluster_internal::ThreadPool m_pool;
  std::vector<double> m_mean;
  std::int64_t m_done = 0, m_total = 1;
};

void Fitter::step(const char*) {
  m_ctx.checkCancelled();
  m_ctx.report(++m_done, m_total, "pca");
}

MatD Fitter::times(const MatD& W) {
  const MatF Wf = W.cast<float>();
  MatD Y(m_n, W.cols());
  m_pool.parallelFor(blocks(), [&](std::int64_t b, int) {
    const std::int64_t r0 = b * kRows, rows = std::min(kRows, m_n - r0);
    const MatF part = block(r0, rows) * Wf;
    Y.middleRows(r0, rows) = part.cast<double>();
  });
  return Y;
}

MatD Fitter::transposeTimes(const MatD& Q) {
  const std::int64_t l = Q.cols();
  std::vector<MatD> partial(static_cast<std::size_t>(m_pool.size()), MatD::Zero(m_d, l));
  m_pool.parallelFor(blocks(), [&](std::int64_t b, int worker) {
    const std::int64_t r0 = b * kRows, rows = std::min(kRows, m_n - r0);
    const MatF q = Q.middleRows(r0, rows).cast<float>();
    const MatF part = block(r0, rows).transpose() * q;
    partial[static_cast<std::size_t>(worker)] += part.cast<double>();
  });
  MatD Z = MatD::Zero(m_d, l);
  for (const auto& p : partial) Z += p;
  return Z;
}

void Fitter::exact(PcaModel& m) {
  std::vector<MatD> partial(static_cast<std::size_t>(m_pool.size()), MatD::Zero(m_d, m_d));
  std::mutex progress;
  m_pool.parallelFor(blocks(), [&](std::int64_t b, int worker) {
    if (m_ctx.cancelled()) return;
    const std::int64_t r0 = b * kRows, rows = std::min(kRows, m_n - r0);
    MatD B(rows, m_d);
    for (std::int64_t i = 0; i < rows; ++i)
      for (std::int64_t j = 0; j < m_d; ++j) B(i, j) = static_cast<double>(m_x[(r0 + i) * m_d + j]) - m_mean[j];
    partial[static_cast<std::size_t>(worker)].selfadjointView<Eigen::Lower>().rankUpdate(B.transpose());
  });
  step("covariance");
  MatD C = MatD::Zero(m_d, m_d);
  for (const auto& p : partial) C += p;
  C = C.selfadjointView<Eigen::Lower>();
  C /= static_cast<double>(m_n - 1);
  Eigen::SelfAdjointEigenSolver<MatD> eig(C);
  REEF_CHECK(eig.info() == Eigen::Success, "pca: the eigen-decomposition did not converge");
  step("eigen");
  const std::int64_t keep = std::min(m.dims, m_d);
  for (std::int64_t c = 0; c < keep; ++c) {
    const std::int64_t src = m_d - 1 - c;  // eigenvalues ascending
    m.variance[c] = std::max(0.0, eig.eigenvalues()(src));
    for (std::int64_t j = 0; j < m_d; ++j) m.components[static_cast<std::size_t>(c * m_d + j)] = eig.eigenvectors()(j, src);
  }
}

void Fitter::randomized(PcaModel& m) {
  const std::int64_t l = std::min(m_d, m.dims + m_opt.oversampling);
  Normal rng(m_opt.seed);
  MatD W(m_d, l);
  for (std::int64_t c = 0; c < l; ++c)
    for (std::int64_t j = 0; j < m_d; ++j) W(j, c) = rng.next();
  MatD Q = orthonormal(times(W));
  step("range");
  for (int it = 0; it < m_opt.powerIterations; ++it) {
    const MatD Z = orthonormal(transposeTimes(Q));
    Q = orthonormal(times(Z));
    step("power iteration");
  }
  // Rayleigh-Ritz: B = Q^T A (l x d); the components are the left singular vectors of B^T (d x l),
  // orthonormal also where the data has lower rank than l (zero singular values).
  const MatD Bt = transposeTimes(Q);
  step("projection");
  Eigen::BDCSVD<MatD> svd(Bt, Eigen::ComputeThinU);
  const std::int64_t keep = std::min(m.dims, l);
  for (std::int64_t c = 0; c < keep; ++c) {
    const double s = svd.singularValues()(c);  // descending
    m.variance[c] = s * s / static_cast<double>(m_n - 1);
    for (std::int64_t j = 0; j < m_d; ++j) m.components[static_cast<std::size_t>(c * m_d + j)] = svd.matrixU()(j, c);
  }
}

PcaModel Fitter::fit() {
  PcaModel m;
  m.d = m_d;
  m.dims = m_opt.dims;
  m_mean.assign(static_cast<std::size_t>(m_d), 0.0);
  std::vector<double> sq(static_cast<std::size_t>(m_d), 0.0);
  for (std::int64_t i = 0; i < m_n; ++i)
    for (std::int64_t j = 0; j < m_d; ++j) m_mean[j] += m_x[i * m_d + j];
  for (auto& v : m_mean) v /= static_cast<double>(m_n);
  for (std::int64_t i = 0; i < m_n; ++i)
    for (std::int64_t j = 0; j < m_d; ++j) {
      const double t = m_x[i * m_d + j] - m_mean[j];
      sq[j] += t * t;
    }
  for (double s : sq) m.totalVariance += s / static_cast<double>(m_n - 1);
  m.mean = m_mean;
  m.components.assign(static_cast<std::size_t>(m.dims * m_d), 0.0);
  m.variance.assign(static_cast<std::size_t>(m.dims), 0.0);
  const bool useExact = m_d <= m_opt.exactMaxDim;
  m_total = useExact ? 2 : m_opt.powerIterations + 2;
  m_ctx.report(0, m_total, "pca");
  if (useExact) {
    exact(m);
  } else {
    randomized(m);
  }
  fixSigns(m);
  return m;
}

}  // namespace

void PcaModel::project(const float* X, std::int64_t n, float* out) const {
  REEF_CHECK(n == 0 || (X && out), "pca: no data (null pointer)");
  const MatF W = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
                     components.data(), dims, d)
                     .transpose()
                     .cast<float>();  // d x dims
  for (std::int64_t r0 = 0; r0 < n; r0 += kRows) {
    const std::int64_t rows = std::min(kRows, n - r0);
    RowMatF B(rows, d);
    for (std::int64_t i = 0; i < rows; ++i)
      for (std::int64_t j = 0; j < d; ++j)
        B(i, j) = static_cast<float>(static_cast<double>(X[(r0 + i) * d + j]) - mean[static_cast<std::size_t>(j)]);
    Eigen::Map<RowMatF>(out + r0 * dims, rows, dims) = B * W;
  }
}

PcaModel fitPca(const float* X, std::int64_t n, std::int64_t d, const PcaOptions& options, JobContext& ctx) {
  options.check();
  REEF_CHECK(n >= 2, "pca needs at least 2 observations, got ", n);
  REEF_CHECK(d >= 1, "pca needs at least 1 dimension, got ", d);
  REEF_CHECK(X != nullptr, "pca: no data (null pointer)");
  REEF_CHECK(options.dims <= d, "pca: cannot keep ", options.dims, " components of ", d, "-dimensional data");
  for (std::int64_t i = 0; i < n; ++i)
    for (std::int64_t j = 0; j < d; ++j)
      if (!std::isfinite(X[i * d + j])) REEF_FAIL("pca: observation ", i, " has a non-finite value in dimension ", j);
  Fitter f(X, n, d, options, ctx);
  return f.fit();
}

std::vector<float> pcaReduce(const float* X, std::int64_t n, std::int64_t d, const PcaOptions& options,
                             JobContext& ctx) {
  const PcaModel m = fitPca(X, n, d, options, ctx);
  std::vector<float> out(static_cast<std::size_t>(n * m.dims));
  m.project(X, n, out.data());
  return out;
}

}  // namespace reef
