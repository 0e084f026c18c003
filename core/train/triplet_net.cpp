// createTripletNet without LibTorch: the networks are built by the LibTorch plugin
// (core/util/plugin.h, core/train/triplet_net_torch.cpp). Without the plugin (a build or
// installation without LibTorch) training is refused with the loader's reason; everything else of
// core/train (data, split, few-shot evaluation) works either way.

#include "core/train/triplet_net.h"

#include "core/util/error.h"
#include "core/util/plugin.h"

namespace reef {

namespace {

using NewTripletNetFn = TripletNet* (*)(const TripletNetOptions& options);

NewTripletNetFn pluginFactory(std::string* why) {
  return reinterpret_cast<NewTripletNetFn>(torchPluginSymbol("reef_torch_new_triplet_net", why));
}

}  // namespace

bool trainingAvailable(std::string* why) { return pluginFactory(why) != nullptr; }

std::unique_ptr<TripletNet> createTripletNet(const TripletNetOptions& options) {
  std::string why;
  NewTripletNetFn factory = pluginFactory(&why);
  if (!factory) REEF_FAIL("training needs LibTorch: ", why, "; the classic head is trained with LibTorch too");
  return std::unique_ptr<TripletNet>(factory(options));
}

}  // namespace reef
