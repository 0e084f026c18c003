#include "core/embed/image_input.h"
#include "core/search/exemplars.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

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

void SearchSettings::check() const {
  REEF_CHECK(!name.empty(), "search: the name must not be empty");
  rankWeight(rankRule, 1, 1);  // throws for an unknown rule
  REEF_CHECK(std::isfinite(negativeGain) && negativeGain >= 0, "search ", name, ": negative gain must be >= 0 (got ",
             negativeGain, ")");
  REEF_CHECK(size >= 4 * kCell && size <= 4096 && size % kCell == 0, "search ", name,
             ": the square size must be a multiple of 32 in [128, 4096] (got ", size, ")");
  REEF_CHECK(exemplarSize >= kCell && exemplarSize <= size && exemplarSize % kCell == 0, "search ", name,
             ": the exemplar size must be a multiple of 32 in [32, ", size, "] (got ", exemplarSize, ")");
  REEF_CHECK(std::isfinite(holdSeconds) && holdSeconds > 0, "search ", name, ": hold time must be > 0 s (got ",
             holdSeconds, ")");
}

Json SearchSettings::toJson() const {
  Json j = Json::object();
  j.set("name", name)
      .set("rank_rule", rankRule)
      .set("negative_gain", negativeGain)
      .set("fit", fitModeName(fit))
      .set("size", size)
      .set("exemplar_size", exemplarSize)
      .set("model", model)
      .set("hold_seconds", holdSeconds)
      .set("centre", centreName(centre));
  return j;
}

SearchSettings SearchSettings::fromJson(const Json& j) {
  SearchSettings s;
  REEF_CHECK(j.isObject(), "search settings: expected a JSON object");
  if (auto* v = j.find("name")) s.name = v->asString("search settings name");
  if (auto* v = j.find("rank_rule")) s.rankRule = v->asString("search settings rank_rule");
  if (auto* v = j.find("negative_gain")) s.negativeGain = v->asDouble("search settings negative_gain");
  if (auto* v = j.find("fit")) s.fit = parseFitMode(v->asString("search settings fit"));
  if (auto* v = j.find("size")) s.size = static_cast<int>(v->asInt("search settings size"));
  if (auto* v = j.find("exemplar_size")) s.exemplarSize = static_cast<int>(v->asInt("search settings exemplar_size"));
  if (auto* v = j.find("model")) s.model = v->asString("search settings model");
  if (auto* v = j.find("hold_seconds")) s.holdSeconds = v->asDouble("search settings hold_seconds");
  if (auto* v = j.find("centre")) s.centre = parseCentre(v->asString("search settings centre"));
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
