// ResNet18Backend for builds without LibTorch (REEF_WITH_TORCH=OFF or LibTorch not found): every
// construction fails with a clear message; the classic backend and the weight readers still work.

#include "core/embed/resnet18.h"
#include "core/util/error.h"

namespace reef {

bool torchAvailable() { return false; }

struct ResNet18Backend::Impl {
  ResNet18Options options;
  std::string sha;
};

ResNet18Backend::ResNet18Backend(const ResNet18Options&) {
  REEF_FAIL("the resnet18 backend is not available: this build has no LibTorch (install libtorch-dev and "
            "configure with -DREEF_WITH_TORCH=ON); use --backend classic");
}
ResNet18Backend::~ResNet18Backend() = default;
const ResNet18Options& ResNet18Backend::options() const { return m_impl->options; }
bool ResNet18Backend::randomWeights() const { return true; }
const std::string& ResNet18Backend::weightsSha256() const { return m_impl->sha; }
std::string ResNet18Backend::modelName() const { return {}; }
std::string ResNet18Backend::warning() const { return {}; }
Json ResNet18Backend::params() const { return Json::object(); }
DescriptorBatch ResNet18Backend::describe(const std::vector<cv::Mat>&) { REEF_FAIL("resnet18: no LibTorch"); }

}  // namespace reef
