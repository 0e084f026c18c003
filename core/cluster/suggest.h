#pragma once
// Helpers for the merge workbench: which clusters to merge next, and splitting one cluster.

#include <cstdint>
#include <vector>

#include "core/cluster/ward.h"
#include "core/util/job.h"

namespace reef {

// Centroids (means, k x d row-major, double) and sizes of the clusters of a labelling.
struct ClusterCentroids {
  std::int64_t k = 0, d = 0;
  std::vector<double> centroids;
  std::vector<double> sizes;
};

// labels[i] in [0, k) for each of the n rows of X (n x d floats); throws reef::Error for a label
// out of range. Empty clusters get size 0 and a zero centroid.
ClusterCentroids clusterCentroids(const float* X, std::int64_t n, std::int64_t d, const std::int32_t* labels,
                                  std::int64_t k);

struct MergeSuggestion {
  std::int64_t a = 0, b = 0;  // cluster indices, a < b
  double height = 0;          // the Ward distance (dendrogram height) if a and b merged
  double deltaSse = 0;        // increase of the within-cluster sum of squares: height^2 / 2
};

// The topN cluster pairs with the smallest Ward distance, ascending (ties by a, then b); fewer when
// there are fewer pairs. Exact (same search as wardLinkage). centroids: k x d, sizes: k values > 0.
// Clusters of size 0 are skipped. Throws reef::Error for non-finite input, a negative size or
// topN < 0; reef::Cancelled if ctx is cancelled. numThreads 0 = all cores.
std::vector<MergeSuggestion> mergeSuggestions(const double* centroids, const double* sizes, std::int64_t k,
                                              std::int64_t d, std::int64_t topN, JobContext& ctx,
                                              int numThreads = 0);

// Splits one cluster (its n member rows, n x d floats) into k parts by Ward clustering of the
// members alone cut at k clusters; labels 0..k-1 as cutToK. 1 <= k <= n (else reef::Error).
std::vector<std::int32_t> splitCluster(const float* rows, std::int64_t n, std::int64_t d, std::int64_t k,
                                       JobContext& ctx, const WardOptions& options = {});

}  // namespace reef
