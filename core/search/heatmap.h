#pragma once
// Heatmaps: the paper's "Deployment and computing heatmaps", with its two defects fixed.
//
//  1. The frame is brought to a square of `size` x `size` pixels (512 by default, a multiple of
//     kCellSize) by a FrameFit: "letterbox" (keep the aspect ratio, scale the long side to `size`,
//     pad the short side symmetrically with black), "crop" (keep the aspect ratio, scale the short
//     side to `size`, cut the centre) or "squash" (stretch both sides: what the authors did).
//  2. Its descriptor grid (C x 16 x 16 for 512) and the exemplar's (C x 4 x 4 for a 128 patch) come
//     from the same DescriptorBackend.
//  3. slidingCosine: the exemplar grid slides over the frame grid at every valid offset
//     ((16 - 4 + 1)^2 = 13 x 13 windows); each window and the exemplar are L2-normalised over all
//     their C*h*w values and the map holds the cosine per window, in [-1, 1], float.
//  4. upsampleToFrame: window (i, j) covers cells [i, i + h) x [j, j + w), so its value belongs at
//     the window's TRUE CENTRE, pixel (32 (j + w/2), 32 (i + h/2)) of the square (the authors' map
//     sat half a cell off). Bilinear interpolation between window centres, clamped to the nearest
//     centre outside them, then mapped back through the FrameFit to the original frame (pixels of
//     letterbox padding / cropped away get the map's nearest value / are simply not shown).
//  5. fuseHeatmaps: weighted mean of the positive exemplars' maps minus the weighted mean of the
//     negative ones (see there). Floats all the way: no uint8 conversion (the authors' wrapped
//     negative values).
// Everything here is pure arithmetic on floats (no backend, no Qt, no LibTorch) so that the CLI,
// the GUI preview, the dive pack runtime and the evaluation compute the same numbers.

#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace reef {

// One descriptor grid: C x rows x cols floats, C order (one image of a DescriptorBatch).
struct GridView {
  const float* data = nullptr;
  int channels = 0, rows = 0, cols = 0;
  // An exemplar's cell weights a_i (rows * cols, row-major; core/embed/descriptor.h's
  // centreWeights of the model's centre sigma): the cosine of a window is weighted by them, on the
  // window's cells and the exemplar's alike. Null: every cell counts the same. Ignored on a frame.
  // slidingCosineBatch computes the weighted window norms once per weights array: exemplars of one
  // size should share one.
  const float* weights = nullptr;
};

enum class FitMode { Letterbox, Crop, Squash };
const char* fitModeName(FitMode mode);       // "letterbox", "crop", "squash"
FitMode parseFitMode(const std::string& s);  // reef::Error for anything else

// How a frame of width x height maps into the size x size square (and back).
struct FrameFit {
  FitMode mode = FitMode::Letterbox;
  int size = 512;
  int width = 0, height = 0;     // original frame
  double sx = 1, sy = 1;         // square pixel = frame pixel * s + offset
  double ox = 0, oy = 0;

  static FrameFit make(int width, int height, int size = 512, FitMode mode = FitMode::Letterbox);
  // The frame (any size, BGR CV_8UC3) as the size x size square (INTER_AREA when shrinking,
  // INTER_LINEAR when enlarging).
  cv::Mat apply(const cv::Mat& frame) const;
  // Square coordinates of a frame pixel centre and back.
  cv::Point2d toSquare(cv::Point2d framePixel) const;
  cv::Point2d toFrame(cv::Point2d squarePixel) const;
};

// Cosine per valid window: a (rows - h + 1) x (cols - w + 1) CV_32F map. The exemplar must be no
// larger than the frame grid and have the same channels (reef::Error otherwise). A window or
// exemplar whose norm is zero gets cosine 0.
cv::Mat slidingCosine(const GridView& frame, const GridView& exemplar);
// The same for several exemplars (any grid sizes, same channels) against one frame: one product
// of the frame's cells with all exemplar cells (Eigen, single-threaded, so it never competes with
// the backend's thread pool), then the window sums. Returns one window map per exemplar, in order;
// equal to slidingCosine() of each (to float rounding). What SearchEngine uses per frame.
std::vector<cv::Mat> slidingCosineBatch(const GridView& frame, const std::vector<GridView>& exemplars);
// The same computed by plain loops over windows, cells and channels, in double: the reference the
// tests compare against (slow; not for production use).
cv::Mat slidingCosineReference(const GridView& frame, const GridView& exemplar);

// Centring (EngineSettings::centre). Descriptors of non-negative features (ResNet18 after ReLU, the
// classic backend's histograms) share a large common part, so raw cosines sit high on every window
// (the classic backend's 5th..95th percentiles on Sea-thru stills: 0.48..0.96) and a fixed colour
// scale shows a frame in one colour. "frame" subtracts the frame grid's mean over its cells, per
// channel, from the frame grid and from every exemplar grid before the cosine: a window scores
// how it departs from the frame's average the way the exemplar does (percentiles -0.56..0.72, the
// map's spread 2.8x). An exemplar on its own frame still scores 1 at its place. The ranking of
// windows changes a little (tests/bench/search/bench_centring.py). "none" is the raw cosine:
// searches and dive packs stored before centring existed read as "none".
enum class Centre { None, Frame };
const char* centreName(Centre centre);       // "none", "frame"
Centre parseCentre(const std::string& s);    // reef::Error for anything else

// The frame grid and exemplar grids with the frame grid's per-channel cell mean subtracted.
struct CentredGrids {
  std::vector<float> frame;
  std::vector<std::vector<float>> exemplars;  // in input order
  GridView frameView(const GridView& like) const { return {frame.data(), like.channels, like.rows, like.cols}; }
  GridView exemplarView(std::size_t k, const GridView& like) const {
    return {exemplars[k].data(), like.channels, like.rows, like.cols, like.weights};
  }
};
// reef::Error when an exemplar's channels differ from the frame's.
CentredGrids centreOnFrame(const GridView& frame, const std::vector<GridView>& exemplars);

// Pixel coordinates (in the square) of window (i, j)'s true centre for an exemplar of h x w cells.
cv::Point2d windowCentre(int i, int j, int exemplarRows, int exemplarCols);

// The window map as a size x size map of the square: bilinear between true window centres,
// clamped (nearest centre's value) outside them.
cv::Mat upsampleToSquare(const cv::Mat& windows, int exemplarRows, int exemplarCols, int size);
// The window map as a map of the original frame (fit.height x fit.width), through the square.
cv::Mat upsampleToFrame(const cv::Mat& windows, int exemplarRows, int exemplarCols, const FrameFit& fit);

// Rank weights: the weight of rank r (1-based) for a rule "inverse" (1/r), "linear"
// ((n - r + 1) / n), "equal" (1). Throws reef::Error for another rule.
double rankWeight(const std::string& rule, int rank, int count);

// One exemplar's map with its fusion weight and sign.
struct WeightedMap {
  cv::Mat map;            // CV_32F, all of one size
  double weight = 1.0;    // > 0
  bool negative = false;  // "not this"
};
// fused = sum_pos(w m) / sum_pos(w) - negativeGain * sum_neg(w m) / sum_neg(w): a weighted mean
// of the positives minus (gain x) the weighted mean of the negatives (each term omitted when it has
// no maps). At least one positive map is required; maps must share size and type CV_32F.
cv::Mat fuseHeatmaps(const std::vector<WeightedMap>& maps, double negativeGain = 1.0);

}  // namespace reef
