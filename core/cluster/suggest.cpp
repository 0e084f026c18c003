#include "core/cluster/suggest.h"

#include <algorithm>
#include <cmath>
#include <tuple>

#include "core/cluster/cut.h"
#include "core/cluster/neighbours.h"
#include "core/cluster/parallel.h"
#include "core/util/error.h"

namespace reef {

ClusterCentroids clusterCentroids(const float* X, std::int64_t n, std::int64_t d, const std::int32_t* labels,
                                  std::int64_t k) {
  REEF_CHECK(n >= 0 && d >= 1 && k >= 0, "cluster centroids: bad sizes (n ", n, ", d ", d, ", k ", k, ")");
  REEF_CHECK(n == 0 || (X && labels), "cluster centroids: no data (null pointer)");
  ClusterCentroids out;
  out.k = k;
  out.d = d;
  out.centroids.assign(static_cast<std::size_t>(k * d), 0.0);
  out.sizes.assign(static_cast<std::size_t>(k), 0.0);
  for (std::int64_t i = 0; i < n; ++i) {
    const std::int32_t l = labels[i];
    REEF_CHECK(l >= 0 && l < k, "cluster centroids: observation ", i, " has label ", l, " outside 0..", k - 1);
    double* c = out.centroids.data() + static_cast<std::int64_t>(l) * d;
    for (std::int64_t j = 0; j < d; ++j) c[j] += X[i * d + j];
    out.sizes[static_cast<std::size_t>(l)] += 1;
  }
  for (std::int64_t l = 0; l < k; ++l) {
    const double s = out.sizes[static_cast<std::size_t>(l)];
    if (s > 0)
      for (std::int64_t j = 0; j < d; ++j) out.centroids[static_cast<std::size_t>(l * d + j)] /= s;
  }
  return out;
}

std::vector<MergeSuggestion> mergeSuggestions(const double* centroids, const double* sizes, std::int64_t k,
                                              std::int64_t d, std::int64_t topN, JobContext& ctx,
                                              int numThreads) {
  REEF_CHECK(k >= 0 && d >= 1, "merge suggestions: bad sizes (k ", k, ", d ", d, ")");
  REEF_CHECK(topN >= 0, "merge suggestions: topN must be >= 0, got ", topN);
  REEF_CHECK(k == 0 || (centroids && sizes), "merge suggestions: no data (null pointer)");
  REEF_CHECK(k < (std::int64_t{1} << 30), "merge suggestions: too many clusters (", k, ")");
  std::vector<std::int64_t> live;
  double total = 0;
  for (std::int64_t c = 0; c < k; ++c) {
    REEF_CHECK(std::isfinite(sizes[c]) && sizes[c] >= 0, "merge suggestions: cluster ", c, " has size ", sizes[c]);
    for (std::int64_t j = 0; j < d; ++j)
      REEF_CHECK(std::isfinite(centroids[c * d + j]), "merge suggestions: cluster ", c,
                 " has a non-finite centroid value in dimension ", j);
    if (sizes[c] > 0) {
      live.push_back(c);
      total += sizes[c];
    }
  }
  const auto m = static_cast<std::int64_t>(live.size());
  if (m < 2 || topN == 0) return {};

  // Centre on the weighted mean and scale by a power of two, as wardLinkage does.
  std::vector<double> mean(static_cast<std::size_t>(d), 0.0);
  for (std::int64_t c : live)
    for (std::int64_t j = 0; j < d; ++j) mean[j] += sizes[c] * centroids[c * d + j];
  for (auto& v : mean) v /= total;
  double maxAbs = 0;
  for (std::int64_t c : live)
    for (std::int64_t j = 0; j < d; ++j) maxAbs = std::max(maxAbs, std::abs(centroids[c * d + j] - mean[j]));
  const int e = maxAbs > 0 ? std::ilogb(maxAbs) : 0;
  const double scale = std::ldexp(1.0, -e), unscale = std::ldexp(1.0, e);

  const int listLen = static_cast<int>(std::min<std::int64_t>(topN, m - 1));
  cluster_internal::ThreadPool pool(numThreads);
  cluster_internal::NeighbourIndex idx(m, d, listLen, pool);
  std::vector<double> row(static_cast<std::size_t>(d));
  for (std::int64_t s = 0; s < m; ++s) {
    const std::int64_t c = live[static_cast<std::size_t>(s)];
    for (std::int64_t j = 0; j < d; ++j) row[j] = (centroids[c * d + j] - mean[j]) * scale;
    idx.append(row.data(), sizes[c], static_cast<std::int32_t>(s));
  }
  ctx.checkCancelled();
  if (!idx.searchAll(&ctx, "merge suggestions")) ctx.checkCancelled();

  // Every pair among the topN overall has each member among the other's topN nearest.
  std::vector<std::tuple<double, std::int64_t, std::int64_t>> pairs;
  for (std::int64_t s = 0; s < m; ++s) {
    const std::int32_t* ids = idx.listIds(s);
    const double* d2 = idx.listWard2(s);
    for (std::int32_t j = 0; j < idx.listLen(s); ++j) {
      const std::int64_t a = live[static_cast<std::size_t>(s)], b = live[static_cast<std::size_t>(ids[j])];
      pairs.emplace_back(d2[j], std::min(a, b), std::max(a, b));
    }
  }
  std::sort(pairs.begin(), pairs.end(), [](const auto& x, const auto& y) {
    return std::tie(std::get<1>(x), std::get<2>(x), std::get<0>(x)) < std::tie(std::get<1>(y), std::get<2>(y), std::get<0>(y));
  });
  pairs.erase(std::unique(pairs.begin(), pairs.end(),
                          [](const auto& x, const auto& y) {
                            return std::get<1>(x) == std::get<1>(y) && std::get<2>(x) == std::get<2>(y);
                          }),
              pairs.end());
  std::sort(pairs.begin(), pairs.end());
  if (static_cast<std::int64_t>(pairs.size()) > topN) pairs.resize(static_cast<std::size_t>(topN));
  std::vector<MergeSuggestion> out;
  out.reserve(pairs.size());
  for (const auto& [d2, a, b] : pairs) {
    MergeSuggestion s;
    s.a = a;
    s.b = b;
    s.height = std::sqrt(std::max(0.0, d2)) * unscale;
    s.deltaSse = 0.5 * s.height * s.height;
    out.push_back(s);
  }
  return out;
}

std::vector<std::int32_t> splitCluster(const float* rows, std::int64_t n, std::int64_t d, std::int64_t k,
                                       JobContext& ctx, const WardOptions& options) {
  REEF_CHECK(n >= 1, "split: the cluster has no members");
  REEF_CHECK(k >= 1 && k <= n, "split: the number of parts must be 1..", n, ", got ", k);
  if (k == 1) return std::vector<std::int32_t>(static_cast<std::size_t>(n), 0);
  const WardLinkage z = wardLinkage(rows, n, d, options, ctx);
  return cutToK(z, k);
}

}  // namespace reef
