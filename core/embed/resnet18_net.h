#pragma once
// The part of the resnet18 backend that needs LibTorch: the network itself. It lives in the LibTorch
// plugin (core/util/plugin.h, core/embed/resnet18_net.cpp); ResNet18Backend (resnet18.cpp, no
// LibTorch) reads and checks the weights, then asks the plugin for the network. Internal to
// core/embed and the plugin.

#include <vector>

#include <opencv2/core.hpp>

#include "core/embed/descriptor.h"
#include "core/embed/resnet18.h"

namespace reef {

class ResNet18Net {
 public:
  virtual ~ResNet18Net() = default;
  // Layer4 grids of checked images (checkDescriptorInput) into `out`, already sized by the caller.
  virtual void describe(const std::vector<cv::Mat>& images, DescriptorBatch& out) = 0;
};

// The plugin's factory, extern "C" reef_torch_new_resnet18: builds the network for options.mode
// from checked trunk weights; throws reef::Error. The caller owns the result.
using NewResNet18NetFn = ResNet18Net* (*)(const StateDict& weights, const ResNet18Options& options);
constexpr const char* kNewResNet18NetSymbol = "reef_torch_new_resnet18";

}  // namespace reef
