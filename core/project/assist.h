#pragma once
// Assistance for the merge workbench, shared by the GUI and the simulated annotator: which clusters
// look like the same thing (merge candidates), which class an unlabelled cluster most likely belongs
// to (class suggestions), and which cluster is least like anything labelled so far (novelty).
//
// Everything is computed from cluster centroids: the mean of the member embeddings of the
// clustering's model (embeddings table, float32 blobs of rows x cols, row-major; an embedding with
// several rows, e.g. a 4x4x512 conv5 descriptor stored as 16 x 512, is first averaged over its rows
// into one vector of `cols` values, which bounds memory to cols floats per sequence). Cosine similarity
// of centroids; a class centroid is the mean over the member sequences of all non-junk clusters of
// that class. Sequences without an embedding of that model are ignored; a cluster none of whose
// members has one has no centroid and is never suggested.
//
// An Assistant loads the embeddings once (100k x 64 floats: ~25 MB, well under a second) and keeps
// per-cluster sums; after each edit, undo or redo pass its EditResult to update(), which re-reads
// only the affected clusters. Each query then costs one K x K (merge) or K x classes (suggestion)
// product: ~10 ms for K = 1000. Not thread-safe; bound to the Project/Curation given (one thread).

#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

namespace reef {

class Project;
class Curation;
struct EditResult;

// Two clusters that look alike. `a` is the suggested merge target (Curation::merge({a, b})): the
// one with a class if exactly one has a class, otherwise the larger (ties: smaller id).
struct MergeCandidate {
  std::int64_t a = 0, b = 0;
  double similarity = 0;  // cosine of the centroids, in [-1, 1]
  std::int64_t sizeA = 0, sizeB = 0;
};

// The most likely class of an unlabelled cluster.
struct ClassSuggestion {
  std::int64_t cluster = 0;
  std::int64_t size = 0;            // member sequences
  std::int64_t classId = 0;         // nearest labelled class centroid
  double similarity = 0;            // cosine to that class centroid
  std::int64_t runnerUpClassId = 0; // second nearest (0 when only one class is labelled)
  double runnerUpSimilarity = -1;
  // Margin between the best and the runner-up similarity, in [0, 2]; 0 when only one class has
  // labelled clusters (nothing to tell it from). Higher = more confident.
  double confidence = 0;
  // False when no existing class fits well: the cluster is less like its nearest class
  // (similarity) than `fitBar`. The bar is the labelled classes' own spread where a class has two
  // or more labelled clusters (fitBarFromSpread: the lowest cosine of such a cluster to its class
  // centroid), else the cosine of the two most alike class centroids. Always true with one class
  // and one labelled cluster (no yardstick; fitBar -2).
  bool fits = true;
  double fitBar = -2;
  bool fitBarFromSpread = false;
};

class Assistant {
 public:
  // Loads the embeddings of the clustering's model for every member sequence. Throws reef::Error
  // when the clustering has no model or none of its sequences has an embedding of that model, or
  // when the embeddings disagree in size.
  Assistant(Project& project, Curation& curation);
  ~Assistant();
  Assistant(const Assistant&) = delete;
  Assistant& operator=(const Assistant&) = delete;

  // Brings the per-cluster sums up to date after an edit, undo or redo (re-reads the changed and
  // added clusters' members, forgets removed clusters).
  void update(const EditResult& edit);
  // Re-reads all memberships (after changes made outside this Assistant's knowledge).
  void reload();

  // The topN most similar pairs of non-junk clusters, most similar first (ties by ids), excluding
  // pairs linked as "rejected" or "not_same" and pairs whose clusters both already have a class
  // (the classes decide those). topN <= 0 gives an empty list.
  std::vector<MergeCandidate> mergeCandidates(int topN);

  // One suggestion per unlabelled non-junk cluster that has a centroid, least confident first
  // (ties: larger cluster first, then id). Empty when no cluster has a class yet.
  std::vector<ClassSuggestion> classSuggestions();

  // The unlabelled non-junk cluster least like every labelled cluster: maximises
  // (1 - max cosine to a labelled cluster centroid) * log(2 + size), so tiny outliers do not win
  // over sizeable new material (ties: smaller id). With nothing labelled: the largest cluster. 0 when
  // none is left.
  std::int64_t mostNovelCluster();

  // Cosine similarity of two clusters' centroids (throws when either has no centroid).
  double similarity(std::int64_t a, std::int64_t b);
  // Every other cluster with a centroid (junk included) and its cosine to `cluster`, most similar
  // first (ties: id order): one product for a "most similar" sort, instead of K similarity() calls.
  // Throws when `cluster` has no centroid.
  std::vector<std::pair<std::int64_t, double>> similarTo(std::int64_t cluster);

  int dims() const;                        // values per sequence vector (the embeddings' cols)
  std::int64_t embeddedSequences() const;  // member sequences with an embedding

 private:
  struct Impl;
  std::unique_ptr<Impl> m;
};

// One-shot conveniences: build an Assistant (loading the embeddings) and ask once. Prefer a
// long-lived Assistant when asking repeatedly.
std::vector<MergeCandidate> mergeCandidates(Project& project, Curation& curation, int topN);
std::vector<ClassSuggestion> classSuggestions(Project& project, Curation& curation);

}  // namespace reef
