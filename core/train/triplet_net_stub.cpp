// TripletNet for builds without LibTorch: training is refused with a clear message; everything
// else of core/train (data, split, few-shot evaluation) still builds and works.

#include "core/train/triplet_net.h"
#include "core/util/error.h"

namespace reef {

bool trainingAvailable() { return false; }

std::unique_ptr<TripletNet> createTripletNet(const TripletNetOptions&) {
  REEF_FAIL("training needs LibTorch: this build has none (install libtorch-dev and configure with "
            "-DREEF_WITH_TORCH=ON); the classic head is trained with LibTorch too");
}

}  // namespace reef
