#pragma once
// Principal component analysis to reduce embeddings before clustering (e.g. 8192-D conv5
// descriptors to a few hundred dimensions: Ward's cost and memory are linear in d).

#include <cstdint>
#include <vector>

#include "core/util/job.h"
#include "core/util/options.h"

namespace reef {

struct PcaOptions {
  std::int64_t dims = 256;  // components kept, 1..d (beyond the data's rank: zero variance)
  // d <= exactMaxDim: eigen-decomposition of the exact d x d covariance (in double; O(n d^2 + d^3)).
  // Larger d: randomized subspace iteration (Halko, Martinsson & Tropp 2011) with powerIterations
  // passes and `oversampling` extra vectors, O(n d dims) per pass, in float: the leading
  // components to about single precision when the spectrum decays, an orthonormal basis in any case.
  std::int64_t exactMaxDim = 1024;
  int powerIterations = 4;
  int oversampling = 16;
  std::uint64_t seed = 1;  // of the random start (results are deterministic for a given seed)
  int numThreads = 0;      // 0 = all cores
  // Each field bound once (core/util/options.h): its key, range and check.
  static const OptionTable<PcaOptions>& table();
  void check() const;      // the first bad field, as an OptionError whose message starts with its key
};

struct PcaModel {
  std::int64_t d = 0, dims = 0;
  std::vector<double> mean;        // d
  std::vector<double> components;  // dims x d row-major, orthonormal rows, by descending variance
  std::vector<double> variance;    // dims: the variance along each component (divisor n - 1)
  double totalVariance = 0;        // sum of the variances of all d coordinates

  // (x - mean) projected on the components: n x dims floats into out. Throws for a null pointer.
  void project(const float* X, std::int64_t n, float* out) const;
};

// Fits the model to the n rows of X (n x d floats, n >= 2). Throws reef::Error for bad sizes,
// non-finite values (naming row and column) or bad options; reef::Cancelled when ctx is cancelled.
// Progress: ctx.report(done, total, "pca").
PcaModel fitPca(const float* X, std::int64_t n, std::int64_t d, const PcaOptions& options, JobContext& ctx);

// fitPca then project: the n x dims reduced rows.
std::vector<float> pcaReduce(const float* X, std::int64_t n, std::int64_t d, const PcaOptions& options,
                             JobContext& ctx);

}  // namespace reef
