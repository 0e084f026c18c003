#pragma once
// Colour overlays of heatmaps for PNG output, overlay videos and the GUI preview.
//
// The colour scale is FIXED, not stretched per frame, so colours mean the same on every frame and
// every search: by default values in [0, 1] (cosine similarity; 0 = unrelated or opposite, 1 = the
// exemplar itself) map linearly onto OpenCV's TURBO colour map (dark blue .. red); values below 0
// (negatives' influence, opposite descriptors) are drawn as 0 and values above 1 as 1. The legend
// (a vertical bar with the range's end and middle values) is drawn into the top-right corner.

#include <utility>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "core/util/options.h"

namespace reef {

struct OverlayOptions {
  double lo = 0.0;                       // value drawn with the colour map's first colour
  double hi = 1.0;                       // value drawn with its last colour (> lo)
  int colormap = cv::COLORMAP_TURBO;     // any cv::ColormapTypes value
  double alpha = 0.5;                    // weight of the colours over the frame, in [0, 1]
  bool legend = true;
  static const OptionTable<OverlayOptions>& table();  // each field bound once (hi above lo)
  void check() const;  // the first bad field, as an OptionError whose message starts with its key
};

// A colour scale fitted to a map: its `lowPercentile` and `highPercentile` values (robust to a few
// extreme windows; computed on at most ~65k evenly spaced pixels). `hi` > `lo` always: a flat map
// gets [v - 0.01, v + 0.01]. reef::Error for an empty or non-CV_32F map or percentiles outside
// 0 <= low < high <= 100.
std::pair<double, double> robustRange(const cv::Mat& map, double lowPercentile = 2.0, double highPercentile = 98.0);

// BGR CV_8UC3 colours of a CV_32F map (same size), clamped to [lo, hi]. reef::Error for a bad map.
cv::Mat colorizeHeatmap(const cv::Mat& map, const OverlayOptions& options = {});
// The frame (BGR CV_8UC3) blended with the colours of `map` (CV_32F, resized bilinearly to the
// frame when the sizes differ), with the legend when options.legend.
cv::Mat heatmapOverlay(const cv::Mat& frame, const cv::Mat& map, const OverlayOptions& options = {});
// Draws the legend (bar and values) into `image` at its top-right corner.
void drawHeatmapLegend(cv::Mat& image, const OverlayOptions& options = {});

}  // namespace reef
