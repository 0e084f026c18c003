#pragma once
// A simulated annotator: a scripted, careful person who knows the true class of every sequence
// (from a CSV) and labels a project's current clustering through the real Curation service until
// at least `targetCoverage` of the sequences sit in a cluster assigned to their true class. Two
// flows are run, each on its own copy of the project (SQLite backup API; the user's project is
// only opened read-only), and every UI action is counted:
//
// paper flow (one view and one key per cluster, the paper's tool):
//   - create each class: 1 action (name typed); at most `paperMaxClasses` (digit keys);
//   - clusters in list order (largest first): view the cluster 1, press its class digit 1 (when
//     the true majority class has a digit; a cluster with no labelled member is skipped, i.e. no
//     digit), next 1; stops as soon as the coverage is reached.
//
// workbench flow (our assistance, core/project/assist.h):
//   a. create each class: 1 action;
//   b. merge queue: 1 action to open it; the top merge candidate (nearest centroids, not rejected,
//      not both labelled) is shown; 1 key to accept (merge, when the majority classes agree) or
//      reject (Curation::link "rejected"); the queue advances by itself. The person stops after
//      `mergeReview` candidates (default: clusters / 10), when the top similarity drops under
//      `mergeMinSimilarity`, or after 3 rejections in a row;
//   c. seeding: 1 action to open "show me something new"; the most novel cluster is shown, the
//      person looks (1) and presses its digit (1), until every class has `seedPerClass` labelled
//      clusters (or `seedMax` clusters were seeded);
//   d. suggestions: 1 action to open; pages of up to `pageSize` tiles, least confident first, each
//      tile showing its suggested class. A wrong tile is corrected by 1 click + 1 digit (a cluster
//      without a labelled member: 1 click + the junk key); a right tile marked "?" (no existing class
//      fits, left without a class by the dialog) takes 1 click; confirming the rest of the page (and
//      moving to the next) is 1 key. Repeats until the coverage is reached or nothing is left;
//   e. corrections (both flows, `corrections`): a labelled cluster most of whose members belong to
//      another class gets that class (1 digit); the workbench tries its split (S, Ward on the
//      members' embeddings with a preview, tried on clusters with six or more misplaced members: accepted when it separates at least two misplaced
//      sequences, then the new part's digit; else Esc), repeatedly; then misplaced sequences are
//      moved out to a new
//      cluster of their class (a click each, or click + Shift+click for a run of consecutive ones of
//      one class; N and a digit per class; a key per page scrolled). The
//      workbench visits clusters not reviewed first (what a re-clustering flagged), each part by
//      increasing cohesion, members most atypical first; the paper's tool in list order with
//      members as stored.
// The loop (`loopPass1Coverage` and a LoopStep): the workbench flow labels to that coverage, the
// step trains and re-clusters (the new clustering inherits every label), and a second pass labels
// to the target; its actions are the two passes' sum.
//
// The figures are time-independent: action counts by kind, edits written (journal entries),
// suggestion accuracy, merges accepted/rejected, final coverage measured afresh from the copy.

#include <cstdint>
#include <functional>
#include <map>
#include <string>

#include "core/util/json.h"
#include "core/util/options.h"

namespace reef {

class JobContext;
class Project;

struct SimulationOptions {
  double targetCoverage = 0.95;
  int paperMaxClasses = 10;
  int pageSize = 24;
  int mergeReview = -1;          // merge candidates looked at (-1: clusters / 10)
  double mergeMinSimilarity = 0.0;
  int seedPerClass = 1;
  int seedMax = -1;              // -1: 3 x classes
  std::string workDir;           // where the copies go ("" : a new folder under $TMPDIR or /tmp)
  bool keepCopies = false;       // leave the two copies behind (their paths are in the report)
  bool corrections = true;       // phase e of both flows: move misplaced sequences out (see above)
  // The loop (with a LoopStep): the workbench flow labels to this coverage, the step trains and
  // re-clusters, a second pass labels to the target on the new clustering. 0 = no loop.
  double loopPass1Coverage = 0;
  // Each field bound once (core/util/options.h): the CLI's options, the report's record, the checks.
  static const OptionTable<SimulationOptions>& table();
  void check() const;  // the first bad field, as an OptionError whose message starts with its key
  Json toJson() const;
};

struct FlowResult {
  std::string flow;              // "paper" or "workbench"
  std::int64_t actions = 0;      // everything below, summed
  std::int64_t classActions = 0; // creating classes
  std::int64_t viewActions = 0;  // opening a cluster or a mode
  std::int64_t keyActions = 0;   // digits, accept/reject, confirm page, next
  std::int64_t clickActions = 0; // clicking a tile to correct it
  std::int64_t clustersViewed = 0, clustersLabelled = 0, clustersJunked = 0;
  std::int64_t mergesAccepted = 0, mergesRejected = 0;
  std::int64_t seeded = 0, pages = 0, tilesShown = 0, tilesCorrect = 0, corrections = 0;
  // Tiles marked "?" (no existing class fits), and of those, the ones whose suggestion was right
  // (the person clicks them to take it: the dialog leaves "?" tiles without a class).
  std::int64_t tilesNoFit = 0, tilesNoFitCorrect = 0;
  std::int64_t clustersCorrected = 0, clustersRelabelled = 0, sequencesMoved = 0, splitsAccepted = 0;  // phase e
  std::int64_t edits = 0;        // journal entries written
  std::int64_t clustersAtEnd = 0;
  double coverage = 0;           // measured from the copy at the end
  bool reached = false;
  std::string copyPath;          // only when keepCopies
  Json toJson() const;
};

struct SimulationReport {
  std::string project, labels;
  std::int64_t sequences = 0;    // sequences of the clustering with a ground-truth class
  std::int64_t unknownSequences = 0;  // CSV rows naming no sequence of the clustering
  std::int64_t clusters = 0, classes = 0;
  FlowResult paper, ours;
  double ratio = 0;              // ours.actions / paper.actions
  double seconds = 0;
  SimulationOptions options;
  Json loop;                     // with the loop: pass1, between, coverage after re-clustering, pass2
  Json toJson() const;
};

// The step between the loop's passes, run on the workbench copy (e.g. core/train's weak training
// with --reembed, which re-clusters; the new clustering inherits the labels). Returns its report.
using LoopStep = std::function<Json(Project& copy, JobContext& ctx)>;

// Ground truth: a CSV with a header "sequence_id,class" (RFC 4180 quoting). Throws reef::Error
// naming the file and line of a malformed row or a sequence listed twice.
std::map<std::int64_t, std::string> readGroundTruth(const std::string& csvPath);

// Runs both flows on copies of the project; the project itself is not changed. With
// options.loopPass1Coverage > 0 and a `between` step, the workbench flow runs as the loop.
SimulationReport simulateAnnotator(const std::string& projectPath, const std::string& labelsCsv,
                                   const SimulationOptions& options, JobContext& ctx, const LoopStep& between = {});

}  // namespace reef
