#pragma once
// The search engine: one backend, a few exemplar descriptor grids (computed once), and the
// heatmap of any frame, with the time each stage took.
//
// heatmap(frame) =
//   fit:        FrameFit::make(frame, settings.size, settings.fit).apply(frame)   (core/search/heatmap.h)
//   descriptor: backend.describe({square})  -> C x S/32 x S/32 (16x16 for 512)
//   centring:   with settings.centre = frame, the frame grid's per-channel mean is subtracted from
//               the frame grid and the exemplar grids (centreOnFrame, core/search/heatmap.h)
//   sliding:    slidingCosine(frame grid, exemplar grid k) for every exemplar -> window maps in [-1, 1]
//   fusion:     fuseHeatmaps over the window maps with each exemplar's fusion weight and sign
//   upsample:   upsampleToFrame(fused windows) -> CV_32F map of the frame's size (true centres)
// Upsampling is linear, so fusing the window maps first and upsampling once gives the same map as
// upsampling every exemplar's map and fusing at frame resolution (to float rounding, ~1e-6), at one
// upsample per frame instead of one per exemplar. Exemplars of different grid sizes have window maps
// of different sizes: then every exemplar's map is upsampled and the fusion runs at frame
// resolution (the slow but equal path). The value range: cosine in [-1, 1] per exemplar; fused
// maps lie in [-1 - gain, 1 + gain] in general, and, without centring, in [-gain, 1] for non-negative
// descriptors (ResNet18 after ReLU, the classic backend's histograms).
//
// Not thread-safe (the backend is not): one engine per thread. The GUI's preview owns one on its
// worker thread; describeFrame()/heatmap(FrameDescriptor) let it keep a frame's descriptor and
// recompute only the cheap part when the exemplars or their weights change (setExemplars()).

#include <opencv2/core.hpp>

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/embed/descriptor.h"
#include "core/embed/image_input.h"  // readImageFile
#include "core/search/heatmap.h"
#include "core/util/json.h"

namespace reef {

// One exemplar as the engine uses it: its descriptor grid and its final fusion weight.
struct ExemplarGrid {
  int channels = 0, rows = 0, cols = 0;
  std::vector<float> data;  // channels x rows x cols, C order
  double weight = 1.0;      // fusion weight (rank weight x user weight), > 0
  bool negative = false;
  std::string label;        // for reports ("patch 17", "file reef.png [10,20 128x128]")

  GridView view() const { return {data.data(), channels, rows, cols}; }
};

// An exemplar image to describe (sides multiples of 32, see exemplarImage() in exemplars.h).
struct ExemplarInput {
  cv::Mat image;  // BGR CV_8UC3
  double weight = 1.0;
  bool negative = false;
  std::string label;
};

// Describes exemplar images with `backend` (one batch per image size), in input order.
// reef::Error naming the exemplar for an empty image or sides that are not multiples of 32.
std::vector<ExemplarGrid> describeExemplars(DescriptorBackend& backend, const std::vector<ExemplarInput>& inputs);

struct EngineSettings {
  FitMode fit = FitMode::Letterbox;
  int size = 512;             // square side, multiple of 32
  double negativeGain = 1.0;  // >= 0
  Centre centre = Centre::Frame;  // see core/search/heatmap.h

  // Each field bound once (core/util/options.h): its key, range and check.
  static const OptionTable<EngineSettings>& table();
  void check() const;  // the first bad field, as an OptionError whose message starts with its key
  Json toJson() const;
};

// Milliseconds per stage of one heatmap (steady clock). decode is filled by callers that decode
// (heatmapFile, the CLI, the replay); the others by the engine.
struct StageTimings {
  double decodeMs = 0, fitMs = 0, descriptorMs = 0, slidingMs = 0, upsampleMs = 0, fusionMs = 0;
  double totalMs() const { return decodeMs + fitMs + descriptorMs + slidingMs + upsampleMs + fusionMs; }
  StageTimings& operator+=(const StageTimings& o);
  // {"decode_ms":..,"fit_ms":..,"descriptor_ms":..,"sliding_ms":..,"upsample_ms":..,"fusion_ms":..,"total_ms":..}
  Json toJson() const;
};

// A frame's descriptor grid in the square, with how the frame was fitted.
// A frame fitted into the engine's square, before the descriptor: what a pipeline's reader thread
// prepares (SearchEngine::fitFrame is const and needs no backend) while the backend describes
// the previous frame.
struct FittedFrame {
  FrameFit fit;
  cv::Mat square;      // BGR CV_8UC3, size x size
  double decodeMs = 0, fitMs = 0;
};

struct FrameDescriptor {
  FrameFit fit;
  DescriptorBatch grid;  // n = 1
  StageTimings timings;  // fit and descriptor
};

struct HeatmapResult {
  cv::Mat map;                           // CV_32F, frame height x width: the fused heatmap
  cv::Mat windows;                       // CV_32F fused window map (13x13 for 4x4 exemplars at 512);
                                         // empty when exemplars have different grid sizes
  std::vector<cv::Mat> exemplarWindows;  // per exemplar: its cosine window map, in exemplar order
  StageTimings timings;
};

class SearchEngine {
 public:
  // reef::Error when there is no positive exemplar, grids are empty or larger than the frame grid
  // (settings.size / 32), channels differ from each other or from the backend's, a weight is <= 0.
  SearchEngine(std::shared_ptr<DescriptorBackend> backend, std::vector<ExemplarGrid> exemplars,
               const EngineSettings& settings = {});

  // Replaces the exemplars (same checks); the backend and settings stay.
  void setExemplars(std::vector<ExemplarGrid> exemplars);
  const std::vector<ExemplarGrid>& exemplars() const { return m_exemplars; }
  const EngineSettings& settings() const { return m_settings; }
  DescriptorBackend& backend() { return *m_backend; }
  std::shared_ptr<DescriptorBackend> sharedBackend() const { return m_backend; }

  // Fit + descriptor of a BGR CV_8UC3 frame of any size (reef::Error for an empty or non-BGR frame).
  FrameDescriptor describeFrame(const cv::Mat& frame);
  // The two halves: the fit alone (const, thread-safe: call it from another thread while the
  // backend runs) and the descriptor of a fitted frame.
  FittedFrame fitFrame(const cv::Mat& frame, double decodeMs = 0) const;
  FrameDescriptor describeFitted(const FittedFrame& fitted);
  // Everything for a fitted frame (its decode and fit times carried into the timings).
  HeatmapResult heatmap(const FittedFrame& fitted);
  // Sliding, fusion and upsampling for a described frame (cheap; no backend call).
  HeatmapResult heatmap(const FrameDescriptor& frame) const;
  // Everything for one frame; timings.decodeMs = decodeMs (what the caller spent decoding it).
  HeatmapResult heatmap(const cv::Mat& frame, double decodeMs = 0);
  // Decodes an image file (timed) and computes its heatmap; reef::Error naming the file when it
  // cannot be read or decoded.
  HeatmapResult heatmapFile(const std::string& path);

 private:
  void check(const std::vector<ExemplarGrid>& exemplars) const;
  std::shared_ptr<DescriptorBackend> m_backend;
  std::vector<ExemplarGrid> m_exemplars;
  // Per exemplar grid size: the backend's centreWeights (empty without a centre weighting).
  std::map<std::pair<int, int>, std::vector<float>> m_cellWeights;
  EngineSettings m_settings;
  bool m_uniformGrid = true;  // all exemplars have one grid size
};

}  // namespace reef
