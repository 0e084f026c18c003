#include "core/eval/classify.h"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <optional>
#include <random>
#include <regex>
#include <set>

#include "core/embed/descriptor.h"
#include "core/eval/image_io.h"
#include "core/util/error.h"
#include "core/util/job.h"

namespace reef {

namespace fs = std::filesystem;

namespace {

constexpr int kDescribeChunk = 256;

// A class folder's images: core/video's one image-folder listing (regular files with an image
// extension), sorted by path as before. `recursive` (only to recognise a split root) also looks
// into sub-folders.
std::vector<fs::path> imagesUnder(const fs::path& dir, bool recursive) {
  std::vector<fs::path> out;
  if (recursive) {
    std::error_code ec;
    for (fs::recursive_directory_iterator it(dir, fs::directory_options::skip_permission_denied, ec), end;
         !ec && it != end; it.increment(ec))
      if (it->is_regular_file(ec) && isImageFileName(it->path().string())) out.push_back(it->path());
    REEF_CHECK(!ec, dir.string(), ": cannot list the folder (", ec.message(), ")");
  } else {
    for (const auto& name : listImageNames(dir.string())) out.push_back(dir / name);
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace

PatchSet readImageFolder(const std::string& dir, const std::string& groupPattern, JobContext* ctx) {
  std::error_code ec;
  REEF_CHECK(fs::exists(dir, ec), dir, ": no such folder");
  REEF_CHECK(fs::is_directory(dir, ec), dir, ": not a folder (an ImageFolder is DIR/<class>/<image>)");
  std::optional<std::regex> re;
  if (!groupPattern.empty()) {
    try {
      re.emplace(groupPattern, std::regex::ECMAScript);
    } catch (const std::regex_error& e) {
      REEF_FAIL("group pattern '", groupPattern, "': not a valid regular expression (", e.what(), ")");
    }
  }
  std::vector<fs::path> classDirs;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    if (it->is_directory(ec)) classDirs.push_back(it->path());
  REEF_CHECK(!ec, dir, ": cannot list the folder (", ec.message(), ")");
  std::sort(classDirs.begin(), classDirs.end());
  REEF_CHECK(!classDirs.empty(), dir, ": no class folders (an ImageFolder is DIR/<class>/<image>)");
  // A split root (DIR/train/<class>/..., DIR/test/<class>/...) has no images directly in its
  // top-level folders: refuse it rather than take "train" and "test" for classes.
  bool anyDirect = false;
  for (const auto& c : classDirs) anyDirect = anyDirect || !imagesUnder(c, false).empty();
  if (!anyDirect) {
    bool nested = false;
    for (const auto& c : classDirs) nested = nested || !imagesUnder(c, true).empty();
    REEF_CHECK(!nested, dir, ": its folders (", classDirs.front().filename().string(),
               ", ...) hold only sub-folders of images; this looks like a split root: point at one split, e.g. ",
               (fs::path(dir) / classDirs.front().filename()).string());
  }
  PatchSet set;
  set.root = dir;
  std::map<std::string, int> groupIds;
  for (const auto& c : classDirs) {
    auto images = imagesUnder(c, true);
    if (images.empty()) {
      if (ctx) ctx->note("class folder " + c.string() + " holds no images; left out");
      continue;
    }
    const int label = static_cast<int>(set.classes.size());
    set.classes.push_back(c.filename().string());
    for (const auto& p : images) {
      const std::string rel = fs::relative(p, dir, ec).string();
      const std::string relPath = ec ? p.string() : rel;
      std::string group = "#" + relPath;  // own group: cannot collide with a matched id (no '#' prefix)
      if (re) {
        std::smatch m;
        if (std::regex_search(relPath, m, *re)) group = (m.size() > 1 && m[1].matched) ? m[1].str() : m[0].str();
      }
      auto [it, inserted] = groupIds.emplace(group, static_cast<int>(set.groupNames.size()));
      if (inserted) set.groupNames.push_back(group);
      set.paths.push_back(relPath);
      set.labels.push_back(label);
      set.groups.push_back(it->second);
    }
  }
  REEF_CHECK(!set.classes.empty(), dir, ": no images in any class folder (", classDirs.size(), " folders)");
  return set;
}

PatchDescriptors describePatches(const PatchSet& set, DescriptorBackend& backend, JobContext& ctx) {
  PatchDescriptors d;
  d.n = static_cast<int>(set.size());
  REEF_CHECK(d.n > 0, set.root, ": no patches to describe");
  const int total = d.n;
  for (int b = 0; b < total; b += kDescribeChunk) {
    ctx.checkCancelled();
    const int e = std::min(total, b + kDescribeChunk);
    std::vector<cv::Mat> images;
    images.reserve(static_cast<std::size_t>(e - b));
    for (int i = b; i < e; ++i) {
      const std::string path = (fs::path(set.root) / set.paths[static_cast<std::size_t>(i)]).string();
      images.push_back(resizeForDescriptor(readImageFile(path), cv::Size(kEvalPatchSize, kEvalPatchSize)));
    }
    DescriptorBatch batch = backend.describe(images);
    weightPatchCells(batch, backend.centreSigma());  // a model's centre weighting (descriptor.h)
    const int dim = static_cast<int>(batch.imageSize());
    if (d.dim == 0) {
      d.dim = dim;
      d.data.assign(static_cast<std::size_t>(total) * dim, 0.f);
    }
    REEF_CHECK(dim == d.dim, "describe: the backend changed its descriptor size");
    for (int i = 0; i < batch.n; ++i) {
      const float* src = batch.image(i);
      double sq = 0;
      for (int k = 0; k < dim; ++k) sq += static_cast<double>(src[k]) * src[k];
      const double inv = sq > 0 ? 1.0 / std::sqrt(sq) : 0.0;
      float* dst = d.data.data() + static_cast<std::size_t>(b + i) * dim;
      for (int k = 0; k < dim; ++k) dst[k] = static_cast<float>(src[k] * inv);
    }
    ctx.report(e, total, "describing patches");
  }
  return d;
}

Split drawSplit(const PatchSet& set, int shots, std::uint64_t seed, int repeat, std::vector<int>* skipped) {
  REEF_CHECK(shots >= 1, "shots must be >= 1 (got ", shots, ")");
  const std::size_t k = set.classes.size();
  std::vector<std::vector<int>> members(k);
  std::vector<std::set<int>> groupsOf(k);
  for (std::size_t i = 0; i < set.size(); ++i) {
    members[static_cast<std::size_t>(set.labels[i])].push_back(static_cast<int>(i));
    groupsOf[static_cast<std::size_t>(set.labels[i])].insert(set.groups[i]);
  }
  std::seed_seq seq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                    static_cast<std::uint32_t>(repeat), static_cast<std::uint32_t>(shots)};
  std::mt19937_64 rng(seq);
  Split s;
  s.exemplars.assign(k, {});
  std::set<int> exemplarGroups;
  for (std::size_t c = 0; c < k; ++c) {
    auto& m = members[c];
    if (static_cast<int>(m.size()) < shots + 1 || groupsOf[c].size() < 2) {
      if (skipped) skipped->push_back(static_cast<int>(c));
      continue;
    }
    s.keptClasses.push_back(static_cast<int>(c));
    // Partial Fisher-Yates: the first `shots` of a random permutation.
    std::vector<int> pool = m;
    for (int j = 0; j < shots; ++j) {
      std::uniform_int_distribution<std::size_t> pick(static_cast<std::size_t>(j), pool.size() - 1);
      std::swap(pool[static_cast<std::size_t>(j)], pool[pick(rng)]);
      s.exemplars[c].push_back(pool[static_cast<std::size_t>(j)]);
      exemplarGroups.insert(set.groups[static_cast<std::size_t>(pool[static_cast<std::size_t>(j)])]);
    }
    std::sort(s.exemplars[c].begin(), s.exemplars[c].end());
  }
  for (int c : s.keptClasses)
    for (int i : members[static_cast<std::size_t>(c)])
      if (!exemplarGroups.count(set.groups[static_cast<std::size_t>(i)])) s.queries.push_back(i);
  std::sort(s.queries.begin(), s.queries.end());
  return s;
}

const OptionTable<ClassifyOptions>& ClassifyOptions::table() {
  using O = ClassifyOptions;
  static const OptionTable<O> t = OptionTable<O>()
                                      .intList("shots", &O::shots, "exemplars per class", 1, 100000, 1, 1000)
                                      .integer("repeats", &O::repeats, "random draws of the exemplars per shot count", 1,
                                               100000)
                                      .metavar("R")
                                      .uint64("seed", &O::seed, "seed of the exemplar draws")
                                      .metavar("S");
  return t;
}

void ClassifyOptions::check() const { table().check(*this); }

std::vector<ShotResult> classifyPatches(const PatchSet& set, const PatchDescriptors& desc, const ClassifyOptions& options,
                                        JobContext& ctx, std::vector<std::vector<Split>>* splitsOut) {
  options.check();
  REEF_CHECK(desc.n == static_cast<int>(set.size()) && desc.dim > 0, "classify: ", desc.n, " descriptors for ",
             set.size(), " patches");
  const int k = static_cast<int>(set.classes.size());
  std::vector<ShotResult> out;
  const std::int64_t steps = static_cast<std::int64_t>(options.shots.size()) * options.repeats;
  std::int64_t step = 0;
  for (int shots : options.shots) {
    const auto t0 = std::chrono::steady_clock::now();
    ShotResult r;
    r.shots = shots;
    r.confusion.assign(static_cast<std::size_t>(k), std::vector<std::int64_t>(static_cast<std::size_t>(k), 0));
    std::vector<Split> splits;
    std::int64_t queries = 0;
    for (int rep = 0; rep < options.repeats; ++rep) {
      ctx.checkCancelled();
      std::vector<int> skipped;
      Split s = drawSplit(set, shots, options.seed, rep, &skipped);
      if (rep == 0) {
        r.keptClasses = s.keptClasses;
        for (int c : skipped) {
          r.skippedClasses.push_back(set.classes[static_cast<std::size_t>(c)]);
          ctx.note("class " + set.classes[static_cast<std::size_t>(c)] + " has too few patches for " +
                   std::to_string(shots) + " shots (needs " + std::to_string(shots + 1) +
                   " in at least 2 groups); skipped at this shot count");
        }
      }
      REEF_CHECK(s.keptClasses.size() >= 2, "classify: fewer than two classes have enough patches for ", shots,
                 " shots");
      REEF_CHECK(!s.queries.empty(), "classify: no patch is left to classify at ", shots,
                 " shots (every patch shares a group with an exemplar)");
      // Mean cosine to a class's exemplars = dot product with the mean of their unit vectors.
      const std::size_t kept = s.keptClasses.size(), dim = static_cast<std::size_t>(desc.dim);
      std::vector<double> centroids(kept * dim, 0.0);
      for (std::size_t j = 0; j < kept; ++j) {
        const auto& ex = s.exemplars[static_cast<std::size_t>(s.keptClasses[j])];
        double* c = centroids.data() + j * dim;
        for (int i : ex) {
          const float* row = desc.row(i);
          for (std::size_t d = 0; d < dim; ++d) c[d] += row[d];
        }
        for (std::size_t d = 0; d < dim; ++d) c[d] /= static_cast<double>(ex.size());
      }
      std::vector<int> yTrue, yPred;
      yTrue.reserve(s.queries.size());
      yPred.reserve(s.queries.size());
      for (int qi : s.queries) {
        const float* q = desc.row(qi);
        int best = 0;
        double bestScore = -std::numeric_limits<double>::infinity();
        for (std::size_t j = 0; j < kept; ++j) {
          const double* c = centroids.data() + j * dim;
          double dot = 0;
          for (std::size_t d = 0; d < dim; ++d) dot += q[d] * c[d];
          if (dot > bestScore) {  // ties: the first class
            bestScore = dot;
            best = static_cast<int>(j);
          }
        }
        yTrue.push_back(set.labels[static_cast<std::size_t>(qi)]);
        yPred.push_back(s.keptClasses[static_cast<std::size_t>(best)]);
        ++r.confusion[static_cast<std::size_t>(yTrue.back())][static_cast<std::size_t>(yPred.back())];
      }
      queries += static_cast<std::int64_t>(yTrue.size());
      r.repeats.push_back(classificationReport(yTrue, yPred));
      if (splitsOut) splits.push_back(std::move(s));
      ctx.report(++step, steps, "classifying (" + std::to_string(shots) + " shots)");
    }
    auto series = [&](double ClassificationReport::*field) {
      std::vector<double> v;
      for (const auto& rep : r.repeats) v.push_back(rep.*field);
      return meanStd(v);
    };
    r.accuracy = series(&ClassificationReport::accuracy);
    r.weightedPrecision = series(&ClassificationReport::weightedPrecision);
    r.weightedRecall = series(&ClassificationReport::weightedRecall);
    r.weightedF1 = series(&ClassificationReport::weightedF1);
    r.macroPrecision = series(&ClassificationReport::macroPrecision);
    r.macroRecall = series(&ClassificationReport::macroRecall);
    r.macroF1 = series(&ClassificationReport::macroF1);
    r.queriesPerRepeat = (queries + options.repeats / 2) / options.repeats;
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (splitsOut) splitsOut->push_back(std::move(splits));
    out.push_back(std::move(r));
  }
  return out;
}

ClassifyResult evaluateClassification(const std::string& dir, const std::string& groupPattern,
                                      DescriptorBackend& backend, const ClassifyOptions& options, JobContext& ctx) {
  options.check();
  ClassifyResult res;
  PatchSet set = readImageFolder(dir, groupPattern, &ctx);
  res.model = backend.modelName();
  res.dataset = dir;
  res.classes = set.classes;
  res.classCounts.assign(set.classes.size(), 0);
  for (int l : set.labels) ++res.classCounts[static_cast<std::size_t>(l)];
  res.patches = static_cast<std::int64_t>(set.size());
  const auto t0 = std::chrono::steady_clock::now();
  PatchDescriptors desc = describePatches(set, backend, ctx);
  res.describeSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  res.dim = desc.dim;
  res.results = classifyPatches(set, desc, options, ctx);
  return res;
}

namespace {
Json meanStdJson(const MeanStd& m) { return Json::object().set("mean", m.mean).set("std", m.std); }
}  // namespace

Json ClassifyResult::toJson() const {
  Json classesJ = Json::array();
  for (std::size_t i = 0; i < classes.size(); ++i)
    classesJ.push(Json::object().set("name", classes[i]).set("patches", classCounts[i]));
  Json rows = Json::array();
  for (const auto& r : results) {
    Json confusionJ = Json::array();
    for (const auto& row : r.confusion) {
      Json rj = Json::array();
      for (auto v : row) rj.push(v);
      confusionJ.push(rj);
    }
    Json skipped = Json::array();
    for (const auto& s : r.skippedClasses) skipped.push(s);
    Json reps = Json::array();
    for (const auto& rep : r.repeats) reps.push(rep.toJson(classes));
    rows.push(Json::object()
                  .set("model", model)
                  .set("shots", r.shots)
                  .set("repeats", static_cast<int>(r.repeats.size()))
                  .set("queries_per_repeat", r.queriesPerRepeat)
                  .set("accuracy", meanStdJson(r.accuracy))
                  .set("weighted", Json::object()
                                       .set("precision", meanStdJson(r.weightedPrecision))
                                       .set("recall", meanStdJson(r.weightedRecall))
                                       .set("f1", meanStdJson(r.weightedF1)))
                  .set("macro", Json::object()
                                    .set("precision", meanStdJson(r.macroPrecision))
                                    .set("recall", meanStdJson(r.macroRecall))
                                    .set("f1", meanStdJson(r.macroF1)))
                  .set("skipped_classes", skipped)
                  .set("confusion", confusionJ)
                  .set("seconds", r.seconds)
                  .set("per_repeat", reps));
  }
  return Json::object()
      .set("task", "classify")
      .set("dataset", dataset)
      .set("model", model)
      .set("patches", patches)
      .set("dim", dim)
      .set("patch_size", kEvalPatchSize)
      .set("classes", classesJ)
      .set("describe_seconds", describeSeconds)
      .set("results", rows);
}

}  // namespace reef
