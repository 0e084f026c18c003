#include "core/embed/image_input.h"
#include "core/search/exemplars.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/util/error.h"

namespace reef {

namespace {
constexpr int kCell = 32;
}

const char* exemplarOriginName(ExemplarOrigin o) {
  switch (o) {
    case ExemplarOrigin::Patch: return "patch";
    case ExemplarOrigin::SourceFrame: return "source";
    case ExemplarOrigin::File: return "file";
  }
  return "?";
}

ExemplarOrigin parseExemplarOrigin(const std::string& s) {
  if (s == "patch") return ExemplarOrigin::Patch;
  if (s == "source") return ExemplarOrigin::SourceFrame;
  if (s == "file") return ExemplarOrigin::File;
  REEF_FAIL("unknown exemplar origin '", s, "' (patch, source or file)");
}

Json Exemplar::toJson() const {
  Json j = Json::object();
  j.set("id", id).set("search", search).set("origin", exemplarOriginName(origin));
  if (origin == ExemplarOrigin::Patch) j.set("patch_id", patchId);
  if (sourceId) j.set("source_id", sourceId);
  if (origin == ExemplarOrigin::File) j.set("file", filePath);
  j.set("frame", frameIndex);
  Json b = Json::array();
  b.push(box.x).push(box.y).push(box.width).push(box.height);
  j.set("box", b);
  if (classId) j.set("class_id", classId);
  j.set("rank", rank).set("weight", weight).set("negative", negative).set("label", label);
  return j;
}

const OptionTable<SearchSettings>& SearchSettings::table() {
  using O = SearchSettings;
  const double inf = std::numeric_limits<double>::infinity();
  static const OptionTable<O> t =
      OptionTable<O>()
          .text("name", &O::name, "the search")
          .cliFlag("search")
          .metavar("NAME")
          .also([](const O& o) -> std::string { return o.name.empty() ? "must not be empty" : ""; })
          .text("rank_rule", &O::rankRule, "rank weights: inverse (1/r), linear ((n-r+1)/n) or equal",
                {"inverse", "linear", "equal"})
          .metavar("R")
          .real("negative_gain", &O::negativeGain, "how strongly negatives are subtracted", 0, inf, false, false)
          .metavar("G")
          .named("fit", &O::fit, "frame to square: letterbox (default), crop or squash (the authors')", fitModeName,
                 parseFitMode, {"letterbox", "crop", "squash"})
          .metavar("F")
          .integer("size", &O::size, "square side in pixels (512: 16x16 cells)", 4 * kCell, 4096, kCell)
          .integer("exemplar_size", &O::exemplarSize, "long side of box exemplars", kCell, 4096, kCell)
          .also([](const O& o) -> std::string {
            return o.exemplarSize > o.size ? "must be at most the square size (" + std::to_string(o.size) + "), got " +
                                                 std::to_string(o.exemplarSize)
                                           : "";
          })
          .text("model", &O::model, "model name ('' = the current clustering's); a new one must be a classic or resnet18 model of the project")
          .metavar("NAME")
          .real("hold_seconds", &O::holdSeconds, "steering hold time in seconds", 0, inf, true, false)
          .cliFlag("hold")
          .metavar("S")
          .named("centre", &O::centre,
                 "heatmap centring: frame (subtract the frame's mean descriptor; new searches) or none (raw cosine)",
                 centreName, parseCentre, {"frame", "none"})
          .metavar("C");
  return t;
}

void SearchSettings::check() const { table().check(*this); }

Json SearchSettings::toJson() const { return table().toJson(*this); }

SearchSettings SearchSettings::fromJson(const Json& j) {
  REEF_CHECK(j.isObject(), "search settings: expected a JSON object");
  SearchSettings s = table().fromJson(j);
  s.check();
  return s;
}

cv::Rect normaliseExemplarBox(const cv::Rect& box, cv::Size frameSize) {
  REEF_CHECK(frameSize.width > 0 && frameSize.height > 0, "exemplar box: empty frame");
  const cv::Rect clipped = box & cv::Rect(0, 0, frameSize.width, frameSize.height);
  REEF_CHECK(clipped.area() > 0, "exemplar box ", box.width, "x", box.height, "+", box.x, "+", box.y,
             " lies outside the ", frameSize.width, "x", frameSize.height, " frame");
  REEF_CHECK(clipped.width >= kMinExemplarSide && clipped.height >= kMinExemplarSide, "exemplar box ",
             clipped.width, "x", clipped.height, (clipped == box ? "" : " (clipped to the frame)"),
             " is smaller than one descriptor cell (", kMinExemplarSide, "x", kMinExemplarSide,
             " pixels); draw a larger box");
  return clipped;
}

cv::Size exemplarImageSize(cv::Size box, int exemplarSize) {
  REEF_CHECK(exemplarSize >= kCell && exemplarSize % kCell == 0, "exemplar size must be a positive multiple of 32 (got ",
             exemplarSize, ")");
  REEF_CHECK(box.width >= kMinExemplarSide && box.height >= kMinExemplarSide, "exemplar ", box.width, "x", box.height,
             " is smaller than one descriptor cell (", kMinExemplarSide, "x", kMinExemplarSide, " pixels)");
  const int longSide = std::max(box.width, box.height), shortSide = std::min(box.width, box.height);
  const double scaled = static_cast<double>(shortSide) * exemplarSize / longSide;
  const int shortOut = std::max(kCell, static_cast<int>(std::lround(scaled / kCell)) * kCell);
  return box.width >= box.height ? cv::Size(exemplarSize, std::min(shortOut, exemplarSize))
                                 : cv::Size(std::min(shortOut, exemplarSize), exemplarSize);
}

cv::Mat exemplarImage(const cv::Mat& crop, int exemplarSize) {
  REEF_CHECK(!crop.empty() && crop.type() == CV_8UC3, "exemplar: the image must be a non-empty BGR image");
  const cv::Size target = exemplarImageSize(crop.size(), exemplarSize);
  if (crop.size() == target) return crop.clone();
  return resizeForDescriptor(crop, target);
}

cv::Mat exemplarImage(const cv::Mat& frame, const cv::Rect& box, int exemplarSize) {
  REEF_CHECK(!frame.empty() && frame.type() == CV_8UC3, "exemplar: the frame must be a non-empty BGR image");
  const cv::Rect b = normaliseExemplarBox(box, frame.size());
  return exemplarImage(frame(b), exemplarSize);
}

std::vector<double> fusionWeights(const std::vector<Exemplar>& exemplars, const std::string& rankRule) {
  std::vector<std::size_t> pos, neg;
  for (std::size_t i = 0; i < exemplars.size(); ++i) (exemplars[i].negative ? neg : pos).push_back(i);
  auto byRank = [&](std::size_t a, std::size_t b) {
    return exemplars[a].rank != exemplars[b].rank ? exemplars[a].rank < exemplars[b].rank : a < b;
  };
  std::sort(pos.begin(), pos.end(), byRank);
  std::sort(neg.begin(), neg.end(), byRank);
  std::vector<double> w(exemplars.size(), 0.0);
  for (const auto* group : {&pos, &neg}) {
    const int n = static_cast<int>(group->size());
    for (int r = 0; r < n; ++r) {
      const Exemplar& e = exemplars[(*group)[static_cast<std::size_t>(r)]];
      REEF_CHECK(std::isfinite(e.weight) && e.weight > 0, "exemplar ", e.id, ": weight must be > 0 (got ", e.weight,
                 ")");
      w[(*group)[static_cast<std::size_t>(r)]] = rankWeight(rankRule, r + 1, n) * e.weight;
    }
  }
  return w;
}

}  // namespace reef
