#pragma once
// Exact Ward agglomerative clustering of row vectors (embeddings), for tens of thousands of points
// of a few hundred to a few thousand dimensions, in O(n d) memory (never the n^2 distance matrix).
//
// The result equals scipy.cluster.hierarchy.linkage(X, method="ward") up to floating-point rounding
// of the heights (relative 1e-12 in practice) where no two candidate merges tie exactly. Exact ties
// (duplicate rows, which all merge at height 0, or heavily quantized coordinates) may be broken
// differently; later heights can then differ, and both results are valid Ward dendrograms (every
// merge is a minimum-cost merge among the clusters of its step).
//
// Ward distance between clusters a and b (SciPy's convention, the dendrogram height):
//   D(a, b) = sqrt(2 na nb / (na + nb)) * |ca - cb|,
// ca, cb their centroids, na, nb their sizes. The increase of the within-cluster sum of squares
// when a and b merge is D^2 / 2.

#include <cstdint>
#include <vector>

#include "core/util/job.h"
#include "core/util/options.h"

namespace reef {

// Options of wardLinkage(); the defaults suit embeddings. check() throws reef::Error naming the
// bad field.
struct WardOptions {
  // Threads for the neighbour searches; 0 = std::thread::hardware_concurrency(). The result does
  // not depend on it (bit-identical).
  int numThreads = 0;
  // Neighbours remembered per cluster between merges, 1..1024. More means fewer full searches over
  // all clusters but more exact distance evaluations per merge; the result does not depend on it.
  int neighbours = 24;

  // Each field bound once (core/util/options.h): its key, range and check.
  static const OptionTable<WardOptions>& table();
  void check() const;  // the first bad field, as an OptionError whose message starts with its key
};

// What a run cost (for benchmarks and tuning).
struct WardStats {
  std::int64_t uniquePoints = 0;   // after merging exact duplicate rows (at height 0)
  std::int64_t rounds = 0;         // rounds of simultaneous reciprocal-nearest-neighbour merges
  std::int64_t fullSearches = 0;   // nearest-neighbour searches over all active clusters
  std::int64_t listHits = 0;       // neighbours found from a cluster's remembered list instead
  std::int64_t exactEvals = 0;     // exact (double) Ward distance evaluations
  std::int64_t screenedPairs = 0;  // (cluster, cluster) pairs screened by the float GEMM
  std::int64_t freshMisses = 0;    // new clusters whose list could not certify a neighbour
  double secondsInitial = 0;       // the first k-nearest-neighbour pass over all points
  double secondsTotal = 0;
  const char* kernel = "";         // "avx512f", "avx2+fma" or "portable (Eigen GEMM)"
};

// A dendrogram in SciPy's linkage format: n - 1 rows (a, b, height, size), row-major in z. Row i
// merges clusters a < b into cluster n + i; clusters 0..n-1 are the observations. Rows are sorted
// by height (ascending; equal heights keep children before parents).
struct WardLinkage {
  std::int64_t n = 0;
  std::vector<double> z;  // (n - 1) x 4

  std::int64_t rows() const { return n > 1 ? n - 1 : 0; }
  double a(std::int64_t i) const { return z[static_cast<std::size_t>(4 * i)]; }
  double b(std::int64_t i) const { return z[static_cast<std::size_t>(4 * i + 1)]; }
  double height(std::int64_t i) const { return z[static_cast<std::size_t>(4 * i + 2)]; }
  double size(std::int64_t i) const { return z[static_cast<std::size_t>(4 * i + 3)]; }
};

// Ward linkage of the n rows of X (row-major n x d floats, not retained).
//
// Throws reef::Error for n < 2, d < 1, a null X, a NaN or infinite value (naming row and column) or
// bad options; reef::Cancelled when ctx is cancelled (checked at least every few hundred merges and
// during the first, longest, neighbour pass). Progress: ctx.report(done, total, text) with text
// "ward: neighbours" (done/total = points searched) during the first pass, then "ward" with
// done = merges made of total = n - 1. Reports come from the calling thread.
//
// Cost: about 12 d bytes per point of working memory (centroids in double and float) plus a few
// kB per point during the first pass. Time: one all-pairs float GEMM pass (n^2 d / 2 multiply-adds),
// then per round a batched search over all active clusters for those whose neighbour merged and
// whose remembered list cannot certify a new one: O(n^2 d) in practice (Gaussian data: about 1.5
// n^2 d in all), more only for inputs where many clusters share one nearest neighbour. Uses
// options.numThreads threads. Thread-safe for distinct calls.
WardLinkage wardLinkage(const float* X, std::int64_t n, std::int64_t d, const WardOptions& options,
                        JobContext& ctx, WardStats* stats = nullptr);

// Ward linkage of n weighted points: row i stands for weights[i] > 0 observations at that point
// (a micro-cluster's centroid and size). The distance between two clusters is Ward's with the
// summed weights as sizes, so on integer weights this is the exact Ward dendrogram above the
// micro-clusters; the size column holds the summed weights.
WardLinkage wardLinkageWeighted(const float* X, const double* weights, std::int64_t n, std::int64_t d,
                                const WardOptions& options, JobContext& ctx, WardStats* stats = nullptr);

}  // namespace reef
