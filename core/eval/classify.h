#pragma once
// Few-shot classification, the paper's protocol (section "Classification"): for every repeat and
// class, N exemplars are drawn at random; every other patch is classified as the class whose
// exemplars have the highest MEAN cosine similarity to it. Accuracy, precision, recall and F1
// (core/eval/metrics.h: scikit-learn's classification_report) per repeat, then mean and spread.
//
// Data: an ImageFolder tree DIR/<class>/<image> (.jpg .jpeg .png .bmp .tif .tiff, any case;
// sub-folders of a class folder are walked too). Classes are the class folders in sorted order.
// Each patch is resized to kEvalPatchSize x kEvalPatchSize (INTER_AREA when shrinking, INTER_LINEAR
// when enlarging: seathru's 112x112 patches are enlarged), described once (a 4 x 4 x C grid),
// flattened and L2-normalised; every shot count and repeat reuses these vectors.
//
// Leakage rules (instrumented by drawSplit, which the evaluation itself uses):
//  - a patch is never classified against itself: the queries of a repeat are the patches that are
//    not exemplars;
//  - with a group pattern (a std::regex, ECMAScript, searched in the patch's path relative to DIR;
//    capture group 1, else the whole match, is the group id; a path without a match is its own
//    group), a query never shares a group with ANY exemplar of the repeat (of any class): e.g. all
//    patches cut from one source image, or one tracked sequence.
// A class with fewer than N + 1 patches (or, with groups, fewer than 2 groups) is skipped for that
// shot count: it gets no exemplars and its patches are not classified (a note says so).

#include <cstdint>
#include <string>
#include <vector>

#include "core/eval/metrics.h"
#include "core/util/json.h"
#include "core/util/options.h"

namespace reef {

class DescriptorBackend;
class JobContext;

constexpr int kEvalPatchSize = 128;

struct PatchSet {
  std::string root;                  // the ImageFolder
  std::vector<std::string> classes;  // class folder names, sorted
  std::vector<std::string> paths;    // relative to root, sorted within a class
  std::vector<int> labels;           // index into classes, per patch
  std::vector<int> groups;           // group id per patch (index into groupNames)
  std::vector<std::string> groupNames;
  std::size_t size() const { return paths.size(); }
};

// Lists an ImageFolder. Throws reef::Error naming DIR when it is missing, not a folder, has no class
// folder, or no image at all; a bad group pattern is named too. Class folders without images are
// left out with a note (ctx may be null).
PatchSet readImageFolder(const std::string& dir, const std::string& groupPattern = "", JobContext* ctx = nullptr);

// n x dim row-major, each row L2-normalised (a zero descriptor stays zero).
struct PatchDescriptors {
  int n = 0, dim = 0;
  std::vector<float> data;
  const float* row(int i) const { return data.data() + static_cast<std::size_t>(i) * dim; }
};

// Reads, resizes and describes every patch of the set (in chunks of 256, progress and cancellation
// through ctx). An image that cannot be decoded is a reef::Error naming its path.
PatchDescriptors describePatches(const PatchSet& set, DescriptorBackend& backend, JobContext& ctx);

// One repeat's split: per class (index into set.classes) its exemplars; the queries; the classes
// kept (those with enough patches).
struct Split {
  std::vector<std::vector<int>> exemplars;  // per class; empty for a skipped class
  std::vector<int> queries;                 // patch indices, ascending
  std::vector<int> keptClasses;             // ascending
};

// Draws the split of repeat `repeat` for `shots` exemplars per class, deterministically from
// `seed`. Classes without enough patches are skipped (listed in `skipped` when not null).
Split drawSplit(const PatchSet& set, int shots, std::uint64_t seed, int repeat, std::vector<int>* skipped = nullptr);

struct ClassifyOptions {
  std::vector<int> shots = {1, 5, 10};
  int repeats = 10;
  std::uint64_t seed = 0;
  // Each field bound once (core/util/options.h): the CLI's options and the checks.
  static const OptionTable<ClassifyOptions>& table();
  void check() const;  // the first bad field, as an OptionError whose message starts with its key
};

struct ShotResult {
  int shots = 0;
  std::vector<int> keptClasses;
  std::vector<std::string> skippedClasses;
  std::vector<ClassificationReport> repeats;  // one per repeat
  MeanStd accuracy, weightedPrecision, weightedRecall, weightedF1, macroPrecision, macroRecall, macroF1;
  // Summed over repeats, classes x classes of the set (rows = truth, columns = prediction).
  std::vector<std::vector<std::int64_t>> confusion;
  std::int64_t queriesPerRepeat = 0;  // mean over repeats, rounded
  double seconds = 0;                 // classification only (descriptors excluded)
};

struct ClassifyResult {
  std::string model;       // DescriptorBackend::modelName() or a project model's name
  std::string dataset;     // the ImageFolder
  std::vector<std::string> classes;
  std::vector<std::int64_t> classCounts;
  std::int64_t patches = 0;
  int dim = 0;
  double describeSeconds = 0;
  std::vector<ShotResult> results;  // one per shot count, in the order asked
  Json toJson() const;
};

// Classifies with precomputed descriptors (the rows of `desc` are the patches of `set`).
// With `splitsOut`, every repeat's split is appended there (for tests and audits).
std::vector<ShotResult> classifyPatches(const PatchSet& set, const PatchDescriptors& desc,
                                        const ClassifyOptions& options, JobContext& ctx,
                                        std::vector<std::vector<Split>>* splitsOut = nullptr);

// readImageFolder + describePatches + classifyPatches.
ClassifyResult evaluateClassification(const std::string& dir, const std::string& groupPattern,
                                      DescriptorBackend& backend, const ClassifyOptions& options, JobContext& ctx);

}  // namespace reef
