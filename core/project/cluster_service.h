#pragma once
// Clustering services over the project's stored sequence embeddings: the automatic Ward
// over-clustering (`reefsearch cluster`) and the split proposal of the workbench (Ward on one
// cluster's members). Merge candidates and class suggestions are in core/project/assist.h.

#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "core/util/json.h"

namespace reef {

class Project;
class Curation;
class JobContext;

constexpr int kAutoPcaAbove = 1024;
constexpr int kAutoPcaDims = 256;

struct ClusterOptions {
  // Model whose embeddings are clustered: its name, or empty for the newest model with embeddings.
  std::string model;
  // Cut into this many clusters; 0 with height 0 = the default rule (see defaultClusterCount()).
  int clusters = 0;
  // Or cut at this Ward height (> 0).
  double height = 0;
  // PCA to this many dimensions before clustering: 0 = off, -1 = automatic (kAutoPcaDims when
  // the embeddings have more than kAutoPcaAbove dimensions, e.g. flattened ResNet18 grids; off
  // otherwise). Measured in docs/status.md.
  int pca = -1;
  int threads = 0;  // 0 = all cores
  void check() const;
  Json toJson() const;
};

// The default over-clustering size for n sequences (documented in docs/architecture.md with the
// purity measurements behind it).
int defaultClusterCount(std::int64_t n);

struct ClusterReport {
  std::int64_t clusteringId = 0;
  std::int64_t modelId = 0;
  std::string model;
  std::int64_t sequences = 0;
  std::int64_t clusters = 0;
  std::int64_t dimensions = 0;  // clustered (after PCA)
  int pca = 0;                  // PCA dimensions used (0 = none)
  std::map<std::int64_t, std::int64_t> sizeHistogram;  // size bucket (1, 2, 3-5, 6-10, ...) lower bound -> count
  std::int64_t largest = 0, smallest = 0;
  double medianSize = 0;
  double seconds = 0, secondsLinkage = 0;
  Json toJson() const;
};

// Ward over-clustering of every embedded sequence of a model; stores the dendrogram, the cut, the
// clusters and memberships with the parameters, and makes it the current clustering. Refuses
// (reef::Error, nothing stored) fewer than two embedded sequences, non-finite embeddings, a cut
// larger than n. Progress and cancel through ctx.
ClusterReport clusterProject(Project& project, const ClusterOptions& options, JobContext& ctx);

// Member sequences of `cluster` split into k groups by Ward on their embeddings (the clustering's
// model). The first group is the largest. Throws when the cluster has fewer than k members or its
// members have no embeddings.
std::vector<std::vector<std::int64_t>> proposeSplit(Project& project, Curation& curation, std::int64_t cluster, int k);

// The sequences given, most atypical first: by increasing cosine similarity of their embedding to
// the mean of the given set (sequences without an embedding come last, in id order).
std::vector<std::int64_t> orderByAtypicality(Project& project, Curation& curation,
                                             const std::vector<std::int64_t>& sequences);

// Cohesion of every cluster of the clustering: the mean cosine similarity of its members'
// (L2-normalised) embeddings to their mean direction, in [-1, 1]; 1 = all alike. Clusters without
// embeddings are absent.
std::map<std::int64_t, double> clusterCohesion(Project& project, Curation& curation);

}  // namespace reef
