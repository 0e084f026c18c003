#pragma once
// The trainable head of a classic model: a small network applied to every 32x32 cell's 48 classic
// values on its own (a 1x1-convolution stack), so that a frame's descriptor grid is still computed
// once and exemplars slide over it (core/search).
//
// Two stored forms (safetensors tensors of a classic model's weights):
//  - linear (round 1, kept for existing projects): "projection" [Cout, 48], optional "bias" [Cout];
//    y = P x + b.
//  - standardised MLP (the default that `train` builds; measured in core/train/README.md):
//    "input_mean" [48], "input_inv_std" [48]: the channel statistics of the project's own training
//    patches, fixed; then "layer0.weight" [H0, 48], "layer0.bias" [H0], "layer1.weight" [H1, H0], ...
//    with a ReLU between layers (none after the last): z = (x - mean) * inv_std, y = L_k(...ReLU(L_0 z)).
//    Optional "centre_sigma" [1]: the centre weighting of windows (core/embed/descriptor.h,
//    centreWeights): a patch's or window's cells count by their distance from its centre.
// The output has Cout = rows of the last layer channels per cell. LibTorch-free: the trainer
// (core/train/triplet_net_torch.cpp) builds the same arithmetic in LibTorch and stores it in this form.

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "core/embed/weights.h"
#include "core/util/json.h"

namespace reef {

struct ClassicHeadLayer {
  int out = 0, in = 0;
  std::vector<float> weight;  // out x in, row-major
  std::vector<float> bias;    // out values, or empty (linear form without bias)
};

struct ClassicHead {
  std::vector<float> mean, invStd;  // 48 each, or both empty (no standardisation)
  std::vector<ClassicHeadLayer> layers;  // at least one; ReLU between them
  bool legacyLinear = false;        // stored as "projection" / "bias"
  double centreSigma = 0;           // "centre_sigma": 0 = every cell of a window counts the same

  int outChannels() const { return layers.empty() ? 0 : layers.back().out; }
  std::int64_t parameters() const;
  std::string describeShape() const;  // e.g. "standardise 48 -> 128 -> ReLU -> 64"
  // in: 48 x cells (channel-major, as a DescriptorBatch image); out: outChannels() x cells.
  void apply(const float* in, std::size_t cells, float* out) const;
  StateDict toStateDict() const;
  Json toJson() const;  // shape summary for model params
};

// Checks and unpacks a classic head's tensors (either form); `what` names the source in messages.
// Refuses unknown tensor names, wrong shapes, a missing layer, NaN or infinite values, a zero or
// negative inverse std, a centre sigma outside [0, kMaxCentreSigma].
ClassicHead parseClassicHead(const StateDict& tensors, const std::string& what);

// Whether the tensors look like a classic head (either form) rather than, say, a ResNet18 trunk.
bool isClassicHead(const StateDict& tensors);

}  // namespace reef
