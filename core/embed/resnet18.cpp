// ResNet18Backend without LibTorch: reads and checks the weights, names the model, and runs the
// network that the LibTorch plugin builds (core/embed/resnet18_net.h). Without the plugin (a build
// or installation without LibTorch) construction fails with the plugin loader's reason; the classic
// backend and the weight readers work either way.

#include "core/embed/resnet18.h"

#include <memory>

#include "core/embed/resnet18_net.h"
#include "core/util/error.h"
#include "core/util/options.h"
#include "core/util/plugin.h"

namespace reef {

namespace {

NewResNet18NetFn pluginFactory(std::string* why) {
  return reinterpret_cast<NewResNet18NetFn>(torchPluginSymbol(kNewResNet18NetSymbol, why));
}

}  // namespace

bool torchAvailable() { return pluginFactory(nullptr) != nullptr; }

struct ResNet18Backend::Impl {
  ResNet18Options options;
  bool random = false;
  std::string sha;       // of the trunk tensors
  std::string fileSha;   // of the weight file ("" for random)
  std::string format;    // of the weight file
  std::unique_ptr<ResNet18Net> net;
};

ResNet18Backend::ResNet18Backend(const ResNet18Options& options) : m_impl(std::make_unique<Impl>()) {
  std::string why;
  NewResNet18NetFn factory = pluginFactory(&why);
  if (!factory) throw OptionError::relation({"the resnet18 backend is not available: " + why + "; use ", "backend", " classic"});
  REEF_CHECK(options.batchSize >= 1, "resnet18: batch size must be >= 1");
  m_impl->options = options;
  StateDict weights;
  if (options.weights) {
    checkResNet18Weights(*options.weights, options.weightsLabel);
    m_impl->format = "memory";
    weights = *options.weights;
    m_impl->options.weights = nullptr;  // not kept: the caller's dict may go away
  } else if (options.weightsPath.empty()) {
    m_impl->random = true;
    weights = resnet18RandomInit(options.randomSeed);
  } else {
    WeightFile f = readWeightFile(options.weightsPath);
    checkResNet18Weights(f.tensors, options.weightsPath);
    m_impl->fileSha = f.sha256;
    m_impl->format = f.format;
    weights = std::move(f.tensors);
  }
  m_impl->sha = resnet18WeightsSha256(weights);
  m_impl->net.reset(factory(weights, m_impl->options));
}

ResNet18Backend::~ResNet18Backend() = default;

const ResNet18Options& ResNet18Backend::options() const { return m_impl->options; }
bool ResNet18Backend::randomWeights() const { return m_impl->random; }
const std::string& ResNet18Backend::weightsSha256() const { return m_impl->sha; }

std::string ResNet18Backend::modelName() const {
  // bf16 numbers differ from fp32 ones in the third decimal: their embeddings are another model.
  const std::string suffix = m_impl->options.precision == Precision::BF16 ? "-bf16" : "";
  if (m_impl->random) return "resnet18-random-seed" + std::to_string(m_impl->options.randomSeed) + suffix;
  if (m_impl->fileSha.rfind(kResNet18ImageNetSha256Prefix, 0) == 0) return "resnet18-imagenet" + suffix;
  return "resnet18-" + m_impl->sha.substr(0, 12) + suffix;
}

std::string ResNet18Backend::warning() const {
  if (!m_impl->random) return {};
  return "WARNING: resnet18 runs with RANDOMLY INITIALISED weights (no weight file; run 'reefsearch weights "
         "fetch' on a machine with internet, or give a weights file). Its descriptors are close to useless for "
         "similarity (the paper's 'Randomly Initialized' row).";
}

Json ResNet18Backend::params() const {
  const auto& o = m_impl->options;
  Json j = Json::object();
  j.set("backend", "resnet18").set("layer", "layer4").set("channels", 512).set("cell", kCellSize);
  if (m_impl->random) {
    j.set("weights", "random").set("random_seed", static_cast<std::int64_t>(o.randomSeed));
  } else {
    j.set("weights", m_impl->format == "memory" ? o.weightsLabel : o.weightsPath)
        .set("weights_file_sha256", m_impl->fileSha)
        .set("weights_format", m_impl->format);
  }
  j.set("weights_sha256", m_impl->sha);
  j.set("input", Json::object()
                     .set("colour", "RGB")
                     .set("scale", "1/255")
                     .set("mean", Json::array().push(0.485).push(0.456).push(0.406))
                     .set("std", Json::array().push(0.229).push(0.224).push(0.225)));
  j.set("mode", resNetModeName(o.mode));
  if (o.precision == Precision::BF16) j.set("precision", "bf16");  // fp32 params stay as they were
  return j;
}

DescriptorBatch ResNet18Backend::describe(const std::vector<cv::Mat>& images) {
  checkDescriptorInput(images);
  DescriptorBatch out;
  out.n = static_cast<int>(images.size());
  out.channels = 512;
  out.rows = images[0].rows / kCellSize;
  out.cols = images[0].cols / kCellSize;
  out.data.resize(static_cast<std::size_t>(out.n) * out.imageSize());
  m_impl->net->describe(images, out);
  return out;
}

}  // namespace reef
