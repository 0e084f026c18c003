#pragma once
// The classic backend: hand-made colour and texture statistics per 32x32 cell, from OpenCV only.
// The embedded default: needs no download and no LibTorch, and is fast (about 1 ms per 128 patch,
// 10-20 ms per 512x512 frame on one core). Much weaker than ImageNet features for fine semantics,
// but colour and texture are what separates sand, open water, rubble and most coral growth forms.
//
// kClassicChannels = 48 values per cell, in this order:
//   [0, 6)   colour moments in CIE Lab: mean L/100, mean a/64, mean b/64, std L/50, std a/32, std b/32
//   [6, 18)  hue histogram: 12 bins over the Lab hue angle atan2(b, a), each pixel weighted by its
//            chroma sqrt(a^2 + b^2), linear interpolation between bins; normalised by the chroma
//            sum plus 2 per pixel (so grey cells have a small histogram), square-rooted
//   [18, 28) LBP, 8 neighbours at radius 1 (grey, threshold 3/255), rotation-invariant uniform
//            codes (riu2: 9 uniform + 1 other), L1-normalised, square-rooted (Hellinger)
//   [28, 38) the same at radius 2 (coarser texture)
//   [38, 46) gradient orientation histogram: 8 unsigned orientation bins over [0, 180) degrees of
//            Sobel gradients of the grey image (Gaussian sigma 1 first), magnitude-weighted, linear
//            interpolation, normalised by the magnitude sum plus 0.02 per pixel, square-rooted
//   [46, 48) gradient energy: log1p(10 * mean magnitude) at full and at half resolution
// Every histogram block has unit-or-less L2 norm, so after the flatten + L2 normalisation of a
// sequence embedding, colour and texture weigh about equally. Deterministic; threads split images.

#include "core/embed/descriptor.h"

namespace reef {

constexpr int kClassicChannels = 48;
constexpr const char* kClassicVersion = "classic-v1";

struct ClassicOptions {
  int threads = 0;  // images described in parallel; 0 = hardware concurrency
};

class ClassicBackend : public DescriptorBackend {
 public:
  explicit ClassicBackend(const ClassicOptions& options = {});
  std::string backendName() const override { return "classic"; }
  std::string modelName() const override { return kClassicVersion; }
  Json params() const override;
  int channels() const override { return kClassicChannels; }
  DescriptorBatch describe(const std::vector<cv::Mat>& images) override;

 private:
  ClassicOptions m_options;
};

// Describes one image into C x H x W floats at `out` (exposed for tests and benchmarks).
void classicDescribe(const cv::Mat& bgr, float* out);

}  // namespace reef
