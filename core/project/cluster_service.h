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
#include "core/util/options.h"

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
  // Ward: "exact", "micro" (exact Ward on k-means micro-clusters, core/cluster/micro_ward.h) or
  // "auto" (exact up to kAutoExactLimit sequences, micro above).
  std::string wardMethod = "auto";
  // Carry the person's work of the previous current clustering over (inheritLabels).
  bool inherit = true;
  // Each field bound once (core/util/options.h): the CLI's options, the stored record, the checks.
  static const OptionTable<ClusterOptions>& table();
  void check() const;  // the first bad field, as an OptionError whose message starts with its key
  Json toJson() const;
};

// What a new clustering took over from the previous current one (inheritLabels).
struct InheritReport {
  std::int64_t fromClustering = 0;
  std::int64_t labelledSequences = 0;  // sequences with a class in the old clustering
  std::int64_t kept = 0;               // of them, with the same class in the new one (all, by design)
  std::int64_t clustersAssigned = 0;   // new clusters that got their members' majority class
  std::int64_t clustersReviewed = 0;   // of them, every member labelled that class before: reviewed
  std::int64_t clustersToReview = 0;   // of them, with unlabelled members: the class is a suggestion
  std::int64_t conflictsSplitOff = 0;  // labelled sequences moved out of a cluster of another class
  std::int64_t notEmbedded = 0;        // labelled sequences without an embedding, kept in a class cluster
  std::int64_t suggestionsNotCounted = 0;  // classes an earlier inheritance only suggested, unreviewed
  Json toJson() const;
};

// The label-train-recluster loop: a new clustering `to` inherits the classes of clustering `from`.
// Every sequence labelled in `from` keeps its class: a new cluster takes the majority class of its
// labelled members (ties: the class with the lower id) when they are at least half of it; labelled
// members of another class (or all of them, below half) are moved to a cluster of their own class
// split off next to it, named "conflict: check the class" and not reviewed (counted); a
// cluster whose members were all labelled with its class before is reviewed, one with unlabelled
// members gets the class unreviewed, for the person to confirm; labelled sequences missing from
// `to` (no embedding) join a reviewed cluster of their class. Junk clusters' sequences stay
// unlabelled. The unlabelled members that got a class only by their cluster's majority are listed
// in `to`'s params ("suggested_sequences"): a later inheritance counts them as labels only once their
// cluster is reviewed, so an unconfirmed guess never becomes a reviewed label. A cluster all of whose
// members were split off is removed. One transaction. Returns what it did.
InheritReport inheritLabels(Project& project, std::int64_t from, std::int64_t to);
// The same inside the caller's transaction (clusterProject: the clustering and its labels at once).
InheritReport inheritLabelsInTransaction(Project& project, std::int64_t from, std::int64_t to);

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
  std::string wardMethod;  // the one used: "exact" or "micro"
  Json inherited;  // InheritReport::toJson() when the previous clustering had classes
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
