#pragma once
// Segmentation by heatmaps, the paper's protocol (section "Semantic segmentation"): one fused heatmap
// per class from that class's exemplars, every pixel assigned to the class with the highest value;
// scored with the FCN metrics (core/eval/metrics.h) on the summed confusion matrix of all images.
//
// Everything spatial is core/search/heatmap.h, the code the search and the dive pack use:
//  - each image is fitted into a kFrame x kFrame square (FrameFit, letterbox) and described once
//    (a 16 x 16 grid for 512);
//  - exemplar candidates are the 128 x 128 windows of the training squares on the 32-px cell grid
//    (13 x 13 per 512 square) whose mask pixels are >= `purity` one class (letterbox padding and
//    ignored pixels count against it); each drawn window is cropped from the square and described
//    as a 128 x 128 patch (4 x 4 grid), as an operator's exemplar would be;
//  - centring (options.centre = frame, the search engine's default): the image grid's per-channel
//    cell mean is subtracted from it and from every drawn exemplar's grid (centreOnFrame);
//  - per class: slidingCosine of every drawn exemplar over the image's grid, fuseHeatmaps with equal
//    weights (rankWeight "equal") over the class's shots, upsampleToFrame to the original image
//    (fusing the window maps before the upsampling is exact: both are linear);
//  - argmax over the classes that have exemplars; pixels labelled kIgnoreLabel are not counted.
// Training windows: from --train-images/--train-masks when given, else leave-one-image-out on the
// evaluation set (image i's exemplars come from the other images only). The exemplars are drawn per
// image and repeat, seeded by (seed, repeat, shots, image). A class with fewer than N candidate
// windows in the pool gets no heatmap for that image (a note, once per class and shot count): its
// pixels there count as misclassified.
// Memory: every training square is kept (0.75 MiB each at 512) while the evaluation runs.

#include <cstdint>
#include <string>
#include <vector>

#include "core/eval/image_io.h"
#include "core/eval/metrics.h"
#include "core/util/options.h"
#include "core/search/heatmap.h"
#include "core/util/json.h"

namespace reef {

class DescriptorBackend;
class JobContext;

// Images and their masks, paired by file stem (IMAGES/x.jpg <-> MASKS/x.png, any image extension).
struct SegmentationImages {
  std::vector<std::string> images, masks;
};
// Throws reef::Error naming the folder when it is missing or holds no image, and naming the image
// when it has no mask.
SegmentationImages pairImagesAndMasks(const std::string& imagesDir, const std::string& masksDir);

struct SegmentOptions {
  std::vector<int> shots = {1, 5, 10};
  int repeats = 3;
  std::uint64_t seed = 0;
  int frameSize = 512;    // the square (multiple of 32, >= 128)
  double purity = 0.9;    // share of one class in an exemplar window, in (0.5, 1]
  Centre centre = Centre::Frame;  // heatmap centring, as the search engine's (core/search/heatmap.h)
  // Each field bound once (core/util/options.h): the CLI's options and the checks.
  static const OptionTable<SegmentOptions>& table();
  void check() const;     // the first bad field, as an OptionError whose message starts with its key
};

struct SegmentShotResult {
  int shots = 0;
  std::vector<SegmentationScores> repeats;
  MeanStd pixelAccuracy, meanAccuracy, meanIoU, frequencyWeightedIoU;
  std::vector<double> classIoU;  // per class, mean over the repeats where defined (NaN otherwise)
  std::vector<std::vector<std::int64_t>> confusion;  // summed over repeats
  std::vector<std::string> notes;                     // classes without enough windows
  double seconds = 0;
};

struct SegmentResult {
  std::string model, dataset, palette;
  std::string centre = "frame";
  std::vector<std::string> classes;
  std::int64_t images = 0, trainImages = 0;
  bool leaveOneOut = true;
  std::vector<std::int64_t> windowsPerClass;  // candidate exemplar windows over the training pool
  double describeSeconds = 0;                 // frames (exemplar windows are counted in the shots)
  std::vector<SegmentShotResult> results;
  Json toJson() const;
};

// Evaluates on `eval`; `train` empty = leave-one-image-out on `eval`.
SegmentResult evaluateSegmentation(const SegmentationImages& eval, const SegmentationImages& train, const Palette& palette,
                                   DescriptorBackend& backend, const SegmentOptions& options, JobContext& ctx);

// Adds the pixels of one image to a K x K confusion matrix (rows truth, columns prediction):
// truth and prediction CV_8UC1 of one size; truth kIgnoreLabel pixels are skipped; other labels
// must be < K (reef::Error otherwise).
void addToConfusion(const cv::Mat& truth, const cv::Mat& prediction, std::vector<std::vector<std::int64_t>>& confusion);

// The label mask (CV_8UC1, kIgnoreLabel outside the frame) of the fit's square: nearest-neighbour
// resampling of `mask` (the frame's size) through the fit.
cv::Mat maskToSquare(const cv::Mat& mask, int size);

}  // namespace reef
