#include "core/search/overlay.h"

#include <vector>

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "core/util/error.h"

namespace reef {

const OptionTable<OverlayOptions>& OverlayOptions::table() {
  using O = OverlayOptions;
  const double inf = std::numeric_limits<double>::infinity();
  static const OptionTable<O> t =
      OptionTable<O>()
          .real("lo", &O::lo, "value drawn with the colour map's first colour", -inf, inf, false, false)
          .real("hi", &O::hi, "value drawn with its last colour (above lo)", -inf, inf, false, false)
          .also([](const O& o) {
            return o.hi > o.lo ? std::string() : "must be above lo, got [" + Json(o.lo).dump() + ", " + Json(o.hi).dump() + "]";
          })
          .integer("colormap", &O::colormap, "an OpenCV colour map (cv::ColormapTypes)", 0, 21)
          .real("alpha", &O::alpha, "weight of the colours over the frame", 0, 1, false, false)
          .flag("legend", &O::legend, "draw the colour scale's legend");
  return t;
}

void OverlayOptions::check() const { table().check(*this); }

namespace {

std::string formatValue(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", v);
  return buf;
}

}  // namespace

std::pair<double, double> robustRange(const cv::Mat& map, double lowPercentile, double highPercentile) {
  REEF_CHECK(!map.empty() && map.type() == CV_32F, "overlay: the heatmap must be a non-empty CV_32F map");
  REEF_CHECK(lowPercentile >= 0 && lowPercentile < highPercentile && highPercentile <= 100,
             "overlay: the fitted range needs percentiles 0 <= low < high <= 100");
  const std::size_t total = map.total();
  const std::size_t step = std::max<std::size_t>(1, total / 65536);
  std::vector<float> v;
  v.reserve(total / step + 1);
  const cv::Mat m = map.isContinuous() ? map : map.clone();
  const float* p = m.ptr<float>();
  for (std::size_t i = 0; i < total; i += step)
    if (std::isfinite(p[i])) v.push_back(p[i]);
  REEF_CHECK(!v.empty(), "overlay: the heatmap has no finite value");
  auto at = [&](double pct) {
    const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(pct / 100.0 * static_cast<double>(v.size() - 1) + 0.5));
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
    return static_cast<double>(v[k]);
  };
  double lo = at(lowPercentile), hi = at(highPercentile);
  if (!(hi - lo > 1e-6)) {
    const double c = 0.5 * (lo + hi);
    lo = c - 0.01;
    hi = c + 0.01;
  }
  return {lo, hi};
}

cv::Mat colorizeHeatmap(const cv::Mat& map, const OverlayOptions& options) {
  options.check();
  REEF_CHECK(!map.empty() && map.type() == CV_32F, "overlay: the heatmap must be a non-empty CV_32F map");
  cv::Mat u8;
  // 255 * (v - lo) / (hi - lo), saturated to [0, 255] (clamping to [lo, hi]); NaN would become 0.
  map.convertTo(u8, CV_8U, 255.0 / (options.hi - options.lo), -255.0 * options.lo / (options.hi - options.lo));
  cv::Mat colours;
  cv::applyColorMap(u8, colours, options.colormap);
  return colours;
}

void drawHeatmapLegend(cv::Mat& image, const OverlayOptions& options) {
  options.check();
  REEF_CHECK(!image.empty() && image.type() == CV_8UC3, "overlay: the legend needs a BGR image");
  const int barH = std::max(24, image.rows * 2 / 5), barW = std::max(6, image.cols / 60);
  const double scale = std::max(0.3, image.rows / 900.0);
  const int textW = static_cast<int>(48 * scale / 0.5) + 4;
  const int margin = 6;
  const int x0 = image.cols - margin - barW - textW, y0 = margin + 6;
  if (x0 < 0 || y0 + barH + 6 > image.rows) return;  // too small an image for a legend
  cv::Mat ramp(barH, 1, CV_32F);
  for (int y = 0; y < barH; ++y)
    ramp.at<float>(y) = static_cast<float>(options.hi - (options.hi - options.lo) * y / std::max(1, barH - 1));
  OverlayOptions plain = options;
  cv::Mat colours = colorizeHeatmap(ramp, plain);
  cv::Mat bar;
  cv::resize(colours, bar, cv::Size(barW, barH), 0, 0, cv::INTER_NEAREST);
  // Dark backing so the labels read on any frame.
  cv::Rect back(x0 - 3, y0 - 6, barW + textW + 6, barH + 12);
  back &= cv::Rect(0, 0, image.cols, image.rows);
  cv::Mat roi = image(back);
  roi *= 0.35;
  bar.copyTo(image(cv::Rect(x0, y0, barW, barH)));
  const double values[3] = {options.hi, (options.hi + options.lo) / 2, options.lo};
  const int ys[3] = {y0, y0 + barH / 2, y0 + barH - 1};
  for (int k = 0; k < 3; ++k) {
    cv::line(image, {x0 + barW, ys[k]}, {x0 + barW + 3, ys[k]}, cv::Scalar::all(255), 1);
    cv::putText(image, formatValue(values[k]), {x0 + barW + 5, ys[k] + static_cast<int>(8 * scale / 0.5) / 2},
                cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar::all(255), 1, cv::LINE_AA);
  }
}

cv::Mat heatmapOverlay(const cv::Mat& frame, const cv::Mat& map, const OverlayOptions& options) {
  REEF_CHECK(!frame.empty() && frame.type() == CV_8UC3, "overlay: the frame must be a non-empty BGR image");
  cv::Mat m = map;
  if (!map.empty() && map.size() != frame.size()) cv::resize(map, m, frame.size(), 0, 0, cv::INTER_LINEAR);
  cv::Mat colours = colorizeHeatmap(m, options);
  cv::Mat out;
  cv::addWeighted(colours, options.alpha, frame, 1.0 - options.alpha, 0.0, out);
  if (options.legend) drawHeatmapLegend(out, options);
  return out;
}

}  // namespace reef
