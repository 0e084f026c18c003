#pragma once
// Exemplars and searches: what the scientist shows the robot ("look for this", "not this") and the
// settings of one search. Plain data and the box rules here; storing them in a project is
// core/project/search_service.h; turning them into heatmaps is core/search/engine.h.
//
// An exemplar comes from
//  - a patch of the project (its stored 128x128 image; a sequence gives its middle patch or all),
//  - a box on a frame of one of the project's sources, or
//  - a box on a frame of any image or video file (a still image has only frame 0).
// Box exemplars keep the crop as an image in the project, so the search survives the file moving.
//
// Box rules (normaliseExemplarBox / exemplarImage):
//  - the box is clipped to the frame; a clipped box narrower or lower than one descriptor cell
//    (kMinExemplarSide = 32 px) is refused with a reef::Error that gives its size;
//  - the crop is resized (INTER_AREA when shrinking, INTER_LINEAR when enlarging) so that its long
//    side is `exemplarSize` pixels (128 by default: a patch's size, a 4x4-cell descriptor) and its
//    short side the nearest multiple of 32 to the scaled short side (at least 32). A 200x100 box
//    becomes 128x64 (4x2 cells), a 50x300 box 32x128 (1x4 cells).
// The descriptor grid of an exemplar is therefore (h/32) x (w/32) cells, at most the frame grid
// (16x16 at the default square size 512).
//
// Ranks: 1-based, dense (1..n) over all exemplars of a search, positives and negatives together,
// in the order the scientist arranged them. Fusion weights: each exemplar gets
//   rankWeight(rankRule, rank within its group (positives or negatives), group size) x weight
// (core/search/heatmap.h: "inverse" 1/r, "linear", "equal"), then fuseHeatmaps() takes the weighted
// mean of the positives minus negativeGain x the weighted mean of the negatives.

#include <opencv2/core.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "core/search/heatmap.h"
#include "core/util/json.h"
#include "core/util/options.h"

namespace reef {

constexpr int kMinExemplarSide = 32;        // one descriptor cell
constexpr int kDefaultExemplarSize = 128;   // long side of an exemplar image, as patches

enum class ExemplarOrigin {
  Patch,        // patchId (sourceId/frameIndex/box filled from the patch, for display)
  SourceFrame,  // sourceId + frameIndex + box
  File,         // filePath + frameIndex + box (image: frame 0; video: any frame)
};
const char* exemplarOriginName(ExemplarOrigin o);        // "patch", "source", "file"
ExemplarOrigin parseExemplarOrigin(const std::string& s);  // reef::Error for anything else

struct Exemplar {
  std::int64_t id = 0;
  std::string search = "default";
  ExemplarOrigin origin = ExemplarOrigin::Patch;
  std::int64_t patchId = 0;   // Patch
  std::int64_t sourceId = 0;  // SourceFrame (and Patch: the patch's source)
  std::string filePath;       // File
  std::int64_t frameIndex = 0;
  cv::Rect box;               // on the frame, in frame pixels, after clipping
  std::int64_t classId = 0;   // 0 = none
  int rank = 1;               // 1-based, dense within the search
  double weight = 1.0;        // user weight, > 0
  bool negative = false;      // "not this"
  std::string label;          // free text for lists ("" = none)

  Json toJson() const;
};

// Per-search settings (the searches table; defaults when a search has no row).
struct SearchSettings {
  std::string name = "default";
  std::string rankRule = "inverse";  // rankWeight rule: inverse, linear, equal
  double negativeGain = 1.0;         // >= 0
  FitMode fit = FitMode::Letterbox;  // how frames reach the square (letterbox: nothing cut, nothing stretched)
  int size = 512;                    // the square's side, a multiple of 32 (512: 16x16 cells)
  int exemplarSize = kDefaultExemplarSize;  // long side of box exemplars, multiple of 32, in [32, size]
  std::string model;                 // model name; "" = the model of the project's current clustering
  double holdSeconds = 10.0;         // steering hold time (the paper's 10 s), > 0
  Centre centre = Centre::Frame;     // heatmap centring (heatmap.h); searches stored before it: none

  // Each field bound once (core/util/options.h): the stored row, the CLI's options, the checks.
  static const OptionTable<SearchSettings>& table();
  void check() const;  // the first bad field, as an OptionError whose message starts with its key
  Json toJson() const;
  // Reads what toJson() wrote; missing keys keep their defaults; reef::Error for bad values.
  static SearchSettings fromJson(const Json& j);
};

// The box clipped to a frame of `frameSize`; reef::Error ("exemplar box 20x90 is smaller than one
// descriptor cell (32x32 pixels)") when the clipped box is narrower or lower than 32 pixels, or
// when it lies outside the frame.
cv::Rect normaliseExemplarBox(const cv::Rect& box, cv::Size frameSize);
// The size a crop of `box` is resized to (see the file comment); box sides >= 32.
cv::Size exemplarImageSize(cv::Size box, int exemplarSize = kDefaultExemplarSize);
// The exemplar image of a box on a frame (BGR CV_8UC3): normaliseExemplarBox, crop, resize to
// exemplarImageSize. Sides are multiples of 32, ready for DescriptorBackend::describe().
cv::Mat exemplarImage(const cv::Mat& frame, const cv::Rect& box, int exemplarSize = kDefaultExemplarSize);
// An image already cropped (a patch, an exemplar file): resized the same way when its sides are not
// multiples of 32 or its long side is not exemplarSize; reef::Error when smaller than 32 pixels.
cv::Mat exemplarImage(const cv::Mat& crop, int exemplarSize = kDefaultExemplarSize);

// The fusion weight of each exemplar (same order as `exemplars`): rankWeight(rule, rank within its
// group, group size) x weight, where the group is the positives or the negatives, ordered by rank.
std::vector<double> fusionWeights(const std::vector<Exemplar>& exemplars, const std::string& rankRule);

}  // namespace reef
