#pragma once
// The ResNet18 backend: torchvision's resnet18 cut after layer4 (the paper's conv5), eval mode,
// run with LibTorch under inference mode. LibTorch stays in resnet18.cpp behind a pimpl; this header
// and everything else of the module build without it.
//
// Input: BGR CV_8UC3 images, converted to RGB (the authors' code fed BGR by mistake; we do not),
// scaled to [0, 1] and normalised with ImageNet's mean (0.485, 0.456, 0.406) and std
// (0.229, 0.224, 0.225). Output: N x 512 x H/32 x W/32 (4x4 for a 128 patch, 16x16 for 512x512).
//
// Weights: a torchvision state dict (resnet18-*.pth) or a .safetensors file with the same names
// (timm's resnet18.tv_in1k), see core/embed/weights.h. Every name and shape of the trunk is checked,
// values must be finite; fc.* (the classifier) and bn*.num_batches_tracked are ignored; any other
// name is refused (a resnet34 file names layer1.2.*, a resnet50 one conv3/bn3). Without weights the
// backend runs from torchvision's random initialisation and warning() says so.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/embed/descriptor.h"
#include "core/embed/weights.h"

namespace reef {

enum class ResNetMode {
  Eager,         // ATen ops on NCHW tensors: the plain reference
  ChannelsLast,  // the same on NHWC (channels_last) tensors
  Script,        // a TorchScript module built in C++, frozen and optimised for inference
};
// "eager", "channels_last", "script"; parseResNetMode throws reef::Error for anything else.
const char* resNetModeName(ResNetMode mode);
ResNetMode parseResNetMode(const std::string& name);

struct ResNet18Options {
  std::string weightsPath;     // "" = random initialisation (unless `weights` is set)
  // In-memory trunk weights (e.g. a trained model from a project, see core/embed/model_blob.h);
  // when set they are used instead of weightsPath, checked like a file, and copied (the pointer
  // need not outlive the constructor). `weightsLabel` names them in messages and params.
  const StateDict* weights = nullptr;
  std::string weightsLabel = "in-memory weights";
  std::uint64_t randomSeed = 0;
  int threads = 0;             // 0 = hardware concurrency; applied to LibTorch on every describe()
  int batchSize = 16;
  ResNetMode mode = ResNetMode::Script;
  // BF16: eager NHWC in bfloat16 whatever `mode` says (the descriptor.h Precision note).
  Precision precision = Precision::FP32;
};

// One tensor of the trunk (what a weight file must provide).
struct ParamSpec {
  std::string name;                 // torchvision's name, e.g. "layer2.0.downsample.1.running_var"
  std::vector<std::int64_t> shape;
};

// The 100 tensors of resnet18 up to layer4 (conv weights, BN weight/bias/running_mean/running_var)
// in torchvision's state-dict order, without fc.* and num_batches_tracked.
const std::vector<ParamSpec>& resnet18Spec();
// Throws reef::Error naming `what` and the first problem: a missing or unexpected name (with a
// hint for deeper ResNets), a wrong shape, a NaN or infinite value, a negative running_var.
void checkResNet18Weights(const StateDict& weights, const std::string& what);
// torchvision's initialisation (kaiming_normal_, fan_out, relu for convs; BN weight 1, bias 0,
// running mean 0, var 1), from a portable generator seeded by `seed`: the same on every machine.
StateDict resnet18RandomInit(std::uint64_t seed);
// SHA-256 of the trunk's tensors (tensorsSha256 over resnet18Spec()): the weights' identity,
// the same whether they came as .pth or .safetensors.
std::string resnet18WeightsSha256(const StateDict& weights);
// sha256 prefix of the official torchvision file, as in its name resnet18-f37072fd.pth.
constexpr const char* kResNet18ImageNetSha256Prefix = "f37072fd";
constexpr const char* kResNet18ImageNetUrl = "https://download.pytorch.org/models/resnet18-f37072fd.pth";

// True when this build has LibTorch (REEF_WITH_TORCH and LibTorch found).
bool torchAvailable();

class ResNet18Backend : public DescriptorBackend {
 public:
  // Loads (and checks) the weights or initialises randomly, builds the network for `mode`.
  // Throws reef::Error for bad weights or when the build has no LibTorch.
  explicit ResNet18Backend(const ResNet18Options& options);
  ~ResNet18Backend() override;
  ResNet18Backend(const ResNet18Backend&) = delete;
  ResNet18Backend& operator=(const ResNet18Backend&) = delete;

  std::string backendName() const override { return "resnet18"; }
  std::string modelName() const override;
  Json params() const override;
  int channels() const override { return 512; }
  std::string warning() const override;
  DescriptorBatch describe(const std::vector<cv::Mat>& images) override;

  const ResNet18Options& options() const;
  bool randomWeights() const;
  const std::string& weightsSha256() const;  // resnet18WeightsSha256 of what runs

 private:
  struct Impl;
  std::unique_ptr<Impl> m_impl;
};

}  // namespace reef
