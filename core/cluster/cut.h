#pragma once
// Flat clusterings from a dendrogram in SciPy's linkage format (WardLinkage or any (n-1) x 4
// row-major array whose rows merge existing clusters, children before parents).
//
// Labels are 0..K-1, numbered by first appearance in observation order (observation 0 has label
// 0, the next observation in another cluster label 1, ...). SciPy's fcluster numbers from 1 in
// another order; the partitions are what agree.

#include <cstdint>
#include <vector>

#include "core/cluster/ward.h"

namespace reef {

// Throws reef::Error naming the first bad row if z is not a valid linkage of n >= 1 observations:
// children out of range or used twice, a parent before its children, a non-finite or negative
// height, a size that is not the sum of its children's.
void checkLinkage(const double* z, std::int64_t n);

// Exactly k clusters (1 <= k <= n, else reef::Error): the last k - 1 merges undone. The same
// partition as scipy.cluster.hierarchy.fcluster(Z, k, criterion="maxclust") whenever the heights of
// rows n-k-1 and n-k differ; at an exact tie fcluster returns fewer than k clusters, this still k.
std::vector<std::int32_t> cutToK(const WardLinkage& linkage, std::int64_t k);
std::vector<std::int32_t> cutToK(const double* z, std::int64_t n, std::int64_t k);

// The clusters joined by merges at height <= h: the same partition as fcluster(Z, h,
// criterion="distance") (which cuts on the largest merge height below each node, so inversions in
// non-monotone linkages are handled the same way). h must not be NaN.
std::vector<std::int32_t> cutAtHeight(const WardLinkage& linkage, double h);
std::vector<std::int32_t> cutAtHeight(const double* z, std::int64_t n, double h);

}  // namespace reef
