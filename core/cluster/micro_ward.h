#pragma once
// Ward over-clustering at survey scale (10^5 - 10^6 sequences): exact Ward on micro-clusters,
// exact within each micro-cluster.
//
//  1. Coarse cells by k-means (Lloyd, squared Euclidean, seeded) of about cellSize points each:
//     n / cellSize centres, cost per iteration n (n / cellSize) d multiply-adds.
//  2. Exact Ward (wardLinkage) of each cell, cut into the cell's share of the m micro-clusters
//     (cutToK): the micro-clusters are Ward's own at that scale, and the merges below each one
//     are its true Ward dendrogram. Cost about n cellSize d, instead of exact Ward's n^2 d.
//  3. Exact weighted Ward (wardLinkageWeighted) of the micro-cluster centroids with their sizes:
//     the dendrogram above them is the true Ward dendrogram of the micro-clusters (Ward's distance
//     between two groups depends only on their centroids and sizes).
// The three join into one dendrogram of all n points in SciPy's format (n - 1 merges, sorted by
// height, a merge never below its children), so every cut, the workbench's splits and the stored
// dendrogram work as with exact Ward. Where it differs from exact Ward: points in different cells
// are never merged before their micro-clusters are; measured agreement in core/cluster/README.md.
// Memory O(n d): the input, n labels, m x d centroids, one cell per thread.

#include <cstdint>
#include <string>

#include "core/cluster/ward.h"
#include "core/util/job.h"

namespace reef {

struct MicroWardOptions {
  std::int64_t microClusters = 0;  // m; 0 = defaultMicroClusters(n)
  std::int64_t cellSize = 16000;   // points per coarse cell (k-means), each clustered by exact Ward
  int iterations = 8;              // Lloyd iterations of the coarse k-means, 1..100
  std::uint64_t seed = 1;          // the k-means initial centres
  int numThreads = 0;              // 0 = all cores
  // Each field bound once (core/util/options.h): its key, range and check.
  static const OptionTable<MicroWardOptions>& table();
  void check() const;              // the first bad field, as an OptionError whose message starts with its key
};

struct MicroWardStats {
  std::int64_t microClusters = 0, coarseCells = 0, largestMicro = 0;
  double secondsKmeans = 0, secondsInner = 0, secondsTop = 0, secondsTotal = 0;
};

// n / 10, at least 1,000 and at most 40,000 (never more than n).
std::int64_t defaultMicroClusters(std::int64_t n);

// Throws reef::Error for the inputs wardLinkage refuses; reef::Cancelled when ctx is cancelled.
// Progress: "ward: coarse cells" (iterations), "ward: inside the cells", then "ward".
WardLinkage microWardLinkage(const float* X, std::int64_t n, std::int64_t d, const MicroWardOptions& options,
                             JobContext& ctx, MicroWardStats* stats = nullptr);

// linkage/cluster --method: "exact" (wardLinkage), "micro" (microWardLinkage) or "auto": exact up to
// kAutoExactLimit observations, micro above.
constexpr std::int64_t kAutoExactLimit = 200000;
enum class WardMethod { Auto, Exact, Micro };
WardMethod parseWardMethod(const std::string& name);  // reef::Error naming the choices
const char* wardMethodName(WardMethod m);
bool usesMicro(WardMethod m, std::int64_t n);

}  // namespace reef
