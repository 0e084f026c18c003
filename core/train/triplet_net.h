#pragma once
// The trainable network behind core/train: a LibTorch-free interface (LibTorch lives in
// triplet_net_torch.cpp only; triplet_net_stub.cpp replaces it when the build has no LibTorch).
//
// Two networks:
//  - "resnet18": the trunk up to layer4 (conv5), input 128x128 BGR patches normalised like the
//    resnet18 backend; trainable "all" (every conv and BatchNorm affine parameter) or "last"
//    (layer3 + layer4). BatchNorm runs in eval mode: running statistics stay frozen (see README).
//  - "classic": the classic-v1 descriptors (OpenCV, no gradient) followed by a learned head applied
//    to each cell on its own (core/embed/classic_head.h): by default the 48 values standardised
//    with the training patches' channel statistics, then a 1x1-convolution MLP (48 -> 128 -> ReLU
//    -> 64) from PyTorch's default initialisation; or an earlier head (either form) to continue
//    from; trainable "head".
// The embedding of an image is its C x H x W descriptor flattened (CHW) and L2-normalised; the
// distance between two embeddings is the cosine distance 1 - <a, b>.
//
// Optimisation: Adam (PyTorch's formula, betas 0.9/0.999, eps 1e-8, no weight decay) on the triplet
// loss max(0, d(a,p) - d(a,n) + margin), mean over the batch's triplets, with FaceNet's semi-hard
// negatives mined inside the batch. Deterministic: the same weights, state and batch give the same
// result (fixed thread count; no dropout; no random op inside the network).

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/embed/classic.h"
#include "core/embed/descriptor.h"
#include "core/embed/weights.h"

namespace reef {

// Whether a classic head of these widths (ReLU between) can start as the identity on the 48
// standardised channels: one layer at least 48 wide; else the last at least 48 and every other at
// least 96 (each carries x and -x).
inline bool headCanStartAsIdentity(const std::vector<int>& widths) {
  if (widths.empty()) return false;
  if (widths.back() < kClassicChannels) return false;
  for (std::size_t i = 0; i + 1 < widths.size(); ++i)
    if (widths[i] < 2 * kClassicChannels) return false;
  return true;
}

struct TripletNetOptions {
  std::string backend = "resnet18";  // "resnet18" or "classic"
  std::string trainable = "last";    // resnet18: "all" | "last"; classic: "head"
  StateDict start;                   // resnet18: the trunk (100 tensors); classic: empty (a new head)
                                     // or the tensors of an earlier head (classic_head.h)
  // A new classic head: its input statistics (48 values each; required) and layer widths.
  std::vector<float> inputMean, inputInvStd;
  std::vector<int> headWidths = {128, 64};
  // The new head's output starts as its standardised input (headCanStartAsIdentity must hold):
  // the first layer passes x and -x, the last adds them back (ReLU(x) - ReLU(-x) = x), every other
  // weight and bias is the random initialisation scaled by 0.1.
  bool identityStart = false;
  std::uint64_t initSeed = 0;        // the new head's initialisation
  // The new head's centre weighting (core/embed/descriptor.h): its cells are scaled by
  // sqrt(centreWeights) before the descriptor is flattened, in training and in the stored model
  // ("centre_sigma"); 0 = none. A started head keeps its own.
  double centreSigma = 0;
  double lr = 6e-4;
  double margin = 0.5;
  int threads = 0;                   // 0 = all cores
  // resnet18: BF16 runs the forward under CPU autocast (bf16 convolutions) with fp32 master
  // weights, fp32 loss and fp32 Adam state; the classic head ignores it.
  Precision precision = Precision::FP32;
  bool allowCuda = true;             // use CUDA when LibTorch has it
};

struct TripletStepStats {
  double loss = 0;         // mean triplet loss of the batch (before the update)
  int triplets = 0;        // anchors in the batch
  int semiHard = 0;        // of them, with a semi-hard negative
  int active = 0;          // with a positive loss
};

class TripletNet {
 public:
  virtual ~TripletNet() = default;
  // L2-normalised flattened descriptors (no gradient), images.size() x dim() row-major.
  virtual std::vector<float> embed(const std::vector<cv::Mat>& images) = 0;
  virtual int dim(int imageSize) const = 0;
  // One Adam step. images: 2T anchor/positive pairs first (anchor t at 2t, its positive at 2t+1,
  // labels equal), then any negative-only images. labels: one per image; negatives of anchor t are
  // the images with another label. Throws reef::Error for a malformed batch.
  virtual TripletStepStats step(const std::vector<cv::Mat>& images, const std::vector<std::int64_t>& labels,
                                int pairs) = 0;
  // Every tensor of the model (resnet18: the 100 trunk tensors; classic: the head's tensors).
  virtual StateDict weights() const = 0;
  // Adam state: exp_avg.<name>, exp_avg_sq.<name> per trainable tensor, and "step" (1 value).
  virtual StateDict optimizerState() const = 0;
  // Restores weights and Adam state (from weights() / optimizerState() of the same configuration).
  virtual void load(const StateDict& weights, const StateDict& optimizer) = 0;
  // Restores weights only (the best epoch, for evaluation); the optimizer state is kept.
  virtual void loadWeights(const StateDict& weights) = 0;
  virtual std::string device() const = 0;  // "cpu" or "cuda"
  virtual std::int64_t trainableParameters() const = 0;
};

// True when this build has LibTorch (training is possible); else `why` (when given) says what is
// missing: no plugin file, one that does not load (and the loader's reason), one from another build.
bool trainingAvailable(std::string* why = nullptr);
// Builds the network. Throws reef::Error for a bad configuration or, without LibTorch, says that
// training needs LibTorch.
std::unique_ptr<TripletNet> createTripletNet(const TripletNetOptions& options);

// The semi-hard negative choice for one anchor, shared by the trainer and its test. Candidates are
// the j with another label; semi-hard ones have dap < d[j] < dap + margin, and the closest of them
// is taken. Without one: the mildest hard negative (the largest d[j] <= dap) when there is a hard
// one, else the closest easy one (loss 0). Returns -1 when there is no candidate; *semiHard tells
// whether a semi-hard one was found.
int chooseNegative(const float* distances, const std::int64_t* labels, int n, std::int64_t anchorLabel, float dap,
                   float margin, bool* semiHard);

}  // namespace reef
