#include "core/search/engine.h"

#include <limits>

#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <cmath>
#include <map>
#include <utility>

#include "core/util/error.h"
#include "core/util/memory.h"
#include "core/util/fileio.h"

namespace reef {

namespace {

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

}  // namespace

std::vector<ExemplarGrid> describeExemplars(DescriptorBackend& backend, const std::vector<ExemplarInput>& inputs) {
  std::vector<ExemplarGrid> out(inputs.size());
  // One describe() per image size (a batch must share one size).
  std::map<std::pair<int, int>, std::vector<std::size_t>> bySize;
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    const cv::Mat& img = inputs[i].image;
    const std::string name = inputs[i].label.empty() ? "exemplar " + std::to_string(i + 1) : inputs[i].label;
    REEF_CHECK(!img.empty() && img.type() == CV_8UC3, name, ": empty or not a BGR image");
    REEF_CHECK(img.cols % kCellSize == 0 && img.rows % kCellSize == 0, name, ": ", img.cols, "x", img.rows,
               " is not a multiple of 32 pixels (use exemplarImage())");
    bySize[{img.cols, img.rows}].push_back(i);
  }
  for (const auto& [size, idx] : bySize) {
    std::vector<cv::Mat> batch;
    for (std::size_t i : idx) batch.push_back(inputs[i].image);
    DescriptorBatch d = backend.describe(batch);
    for (std::size_t k = 0; k < idx.size(); ++k) {
      ExemplarGrid& g = out[idx[k]];
      const ExemplarInput& in = inputs[idx[k]];
      g.channels = d.channels;
      g.rows = d.rows;
      g.cols = d.cols;
      g.data.assign(d.image(static_cast<int>(k)), d.image(static_cast<int>(k)) + d.imageSize());
      g.weight = in.weight;
      g.negative = in.negative;
      g.label = in.label;
    }
  }
  return out;
}

const OptionTable<EngineSettings>& EngineSettings::table() {
  using O = EngineSettings;
  static const OptionTable<O> t =
      OptionTable<O>()
          .named("fit", &O::fit, "frame to square: letterbox, crop or squash", fitModeName, parseFitMode,
                 {"letterbox", "crop", "squash"})
          .integer("size", &O::size, "the square's side", kCellSize, 4096, kCellSize)
          .real("negative_gain", &O::negativeGain, "how strongly negatives are subtracted", 0,
                std::numeric_limits<double>::infinity(), false, false)
          .named("centre", &O::centre, "heatmap centring: frame or none", centreName, parseCentre, {"frame", "none"});
  return t;
}

void EngineSettings::check() const { table().check(*this); }

Json EngineSettings::toJson() const { return table().toJson(*this); }

StageTimings& StageTimings::operator+=(const StageTimings& o) {
  decodeMs += o.decodeMs;
  fitMs += o.fitMs;
  descriptorMs += o.descriptorMs;
  slidingMs += o.slidingMs;
  upsampleMs += o.upsampleMs;
  fusionMs += o.fusionMs;
  return *this;
}

Json StageTimings::toJson() const {
  Json j = Json::object();
  j.set("decode_ms", decodeMs)
      .set("fit_ms", fitMs)
      .set("descriptor_ms", descriptorMs)
      .set("sliding_ms", slidingMs)
      .set("upsample_ms", upsampleMs)
      .set("fusion_ms", fusionMs)
      .set("total_ms", totalMs());
  return j;
}

SearchEngine::SearchEngine(std::shared_ptr<DescriptorBackend> backend, std::vector<ExemplarGrid> exemplars,
                           const EngineSettings& settings)
    : m_backend(std::move(backend)), m_settings(settings) {
  keepFreedMemory();  // a frame's buffers are reused, not faulted in again (core/util/memory.h)
  REEF_CHECK(m_backend != nullptr, "search engine: no descriptor backend");
  m_settings.check();
  setExemplars(std::move(exemplars));
}

void SearchEngine::check(const std::vector<ExemplarGrid>& exemplars) const {
  const int cells = m_settings.size / kCellSize;
  bool positive = false;
  for (std::size_t i = 0; i < exemplars.size(); ++i) {
    const ExemplarGrid& g = exemplars[i];
    const std::string name = g.label.empty() ? "exemplar " + std::to_string(i + 1) : g.label;
    REEF_CHECK(g.channels > 0 && g.rows > 0 && g.cols > 0 &&
                   g.data.size() == static_cast<std::size_t>(g.channels) * g.rows * g.cols,
               "search engine: ", name, " has an empty or inconsistent descriptor grid");
    REEF_CHECK(g.channels == m_backend->channels(), "search engine: ", name, " has ", g.channels,
               " channels but the backend ", m_backend->modelName(), " gives ", m_backend->channels(),
               " (descriptors of another model?)");
    REEF_CHECK(g.rows <= cells && g.cols <= cells, "search engine: ", name, " (", g.cols, "x", g.rows,
               " cells) is larger than the frame grid (", cells, "x", cells, ")");
    REEF_CHECK(std::isfinite(g.weight) && g.weight > 0, "search engine: ", name, " has weight ", g.weight,
               " (must be > 0)");
    for (float v : g.data) REEF_CHECK(std::isfinite(v), "search engine: ", name, " has a NaN or infinite descriptor value");
    positive = positive || !g.negative;
  }
  REEF_CHECK(positive, "search engine: at least one positive exemplar is needed (",
             exemplars.empty() ? "there are none" : "all are negative", ")");
}

void SearchEngine::setExemplars(std::vector<ExemplarGrid> exemplars) {
  check(exemplars);
  m_exemplars = std::move(exemplars);
  // One weights array per grid size, shared by its exemplars (slidingCosineBatch reuses its norms).
  m_cellWeights.clear();
  for (const auto& g : m_exemplars)
    if (!m_cellWeights.count({g.rows, g.cols}))
      m_cellWeights[{g.rows, g.cols}] = centreWeights(m_backend->centreSigma(), g.rows, g.cols);
  m_uniformGrid = true;
  for (const auto& g : m_exemplars)
    m_uniformGrid = m_uniformGrid && g.rows == m_exemplars.front().rows && g.cols == m_exemplars.front().cols;
}

FittedFrame SearchEngine::fitFrame(const cv::Mat& frame, double decodeMs) const {
  REEF_CHECK(!frame.empty() && frame.type() == CV_8UC3, "search engine: the frame must be a non-empty BGR image");
  FittedFrame f;
  const auto t0 = Clock::now();
  f.fit = FrameFit::make(frame.cols, frame.rows, m_settings.size, m_settings.fit);
  f.square = f.fit.apply(frame);
  f.fitMs = msSince(t0);
  f.decodeMs = decodeMs;
  return f;
}

FrameDescriptor SearchEngine::describeFitted(const FittedFrame& fitted) {
  REEF_CHECK(fitted.square.type() == CV_8UC3 && fitted.square.rows == m_settings.size &&
                 fitted.square.cols == m_settings.size,
             "search engine: the fitted frame is not this engine's ", m_settings.size, "x", m_settings.size, " square");
  FrameDescriptor fd;
  fd.fit = fitted.fit;
  fd.timings.fitMs = fitted.fitMs;
  const auto t0 = Clock::now();
  fd.grid = m_backend->describe({fitted.square});
  fd.timings.descriptorMs = msSince(t0);
  return fd;
}

FrameDescriptor SearchEngine::describeFrame(const cv::Mat& frame) { return describeFitted(fitFrame(frame)); }

HeatmapResult SearchEngine::heatmap(const FittedFrame& fitted) {
  HeatmapResult r = heatmap(describeFitted(fitted));
  r.timings.decodeMs = fitted.decodeMs;
  return r;
}

HeatmapResult SearchEngine::heatmap(const FrameDescriptor& frame) const {
  REEF_CHECK(frame.grid.n == 1 && frame.grid.channels == m_backend->channels(),
             "search engine: the frame descriptor does not come from this engine's backend");
  HeatmapResult r;
  r.timings = frame.timings;
  const GridView fv{frame.grid.image(0), frame.grid.channels, frame.grid.rows, frame.grid.cols};
  auto t0 = Clock::now();
  std::vector<GridView> views;
  views.reserve(m_exemplars.size());
  for (std::size_t k = 0; k < m_exemplars.size(); ++k) {
    views.push_back(m_exemplars[k].view());
    const std::vector<float>& a = m_cellWeights.at({m_exemplars[k].rows, m_exemplars[k].cols});
    if (!a.empty()) views.back().weights = a.data();
  }
  if (m_settings.centre == Centre::Frame) {
    const CentredGrids centred = centreOnFrame(fv, views);
    std::vector<GridView> cviews;
    cviews.reserve(views.size());
    for (std::size_t k = 0; k < views.size(); ++k) cviews.push_back(centred.exemplarView(k, views[k]));
    r.exemplarWindows = slidingCosineBatch(centred.frameView(fv), cviews);
  } else {
    r.exemplarWindows = slidingCosineBatch(fv, views);
  }
  r.timings.slidingMs = msSince(t0);
  if (m_uniformGrid) {
    // Fuse the window maps, then upsample once (linear: equal to upsampling each first).
    t0 = Clock::now();
    std::vector<WeightedMap> maps;
    maps.reserve(m_exemplars.size());
    for (std::size_t k = 0; k < m_exemplars.size(); ++k)
      maps.push_back({r.exemplarWindows[k], m_exemplars[k].weight, m_exemplars[k].negative});
    r.windows = fuseHeatmaps(maps, m_settings.negativeGain);
    r.timings.fusionMs = msSince(t0);
    t0 = Clock::now();
    r.map = upsampleToFrame(r.windows, m_exemplars.front().rows, m_exemplars.front().cols, frame.fit);
    r.timings.upsampleMs = msSince(t0);
  } else {
    t0 = Clock::now();
    std::vector<WeightedMap> maps;
    maps.reserve(m_exemplars.size());
    for (std::size_t k = 0; k < m_exemplars.size(); ++k)
      maps.push_back({upsampleToFrame(r.exemplarWindows[k], m_exemplars[k].rows, m_exemplars[k].cols, frame.fit),
                      m_exemplars[k].weight, m_exemplars[k].negative});
    r.timings.upsampleMs = msSince(t0);
    t0 = Clock::now();
    r.map = fuseHeatmaps(maps, m_settings.negativeGain);
    r.timings.fusionMs = msSince(t0);
  }
  return r;
}

HeatmapResult SearchEngine::heatmap(const cv::Mat& frame, double decodeMs) {
  HeatmapResult r = heatmap(describeFrame(frame));
  r.timings.decodeMs = decodeMs;
  return r;
}

HeatmapResult SearchEngine::heatmapFile(const std::string& path) {
  auto t0 = Clock::now();
  cv::Mat img = readImageFile(path);
  return heatmap(img, msSince(t0));
}

}  // namespace reef
