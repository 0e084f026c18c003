// The ResNet18 network in LibTorch, built into the LibTorch plugin (core/util/plugin.h), never into
// reef_embed: the only translation unit of the module that includes LibTorch (it compiles slowly;
// keep LibTorch out of every other file). core/embed/resnet18.cpp checks the weights and calls it.

#include "core/embed/resnet18_net.h"

#include <torch/script.h>

#include <ATen/Parallel.h>

#include <cstring>
#include <sstream>

#include "core/util/error.h"

namespace reef {

namespace {

const float kMean[3] = {0.485f, 0.456f, 0.406f};  // RGB
const float kStd[3] = {0.229f, 0.224f, 0.225f};

std::string scriptName(const std::string& name) {
  std::string s = name;
  for (auto& c : s)
    if (c == '.') c = '_';
  return "p_" + s;
}

// The block structure of resnet18 up to layer4, shared by the eager forward and the TorchScript
// source generator: calls conv(prefix, stride, pad), bn(prefix), relu(), add the residual.
struct Block {
  std::string prefix;
  int stride;
  bool downsample;
};
std::vector<Block> blocks() {
  std::vector<Block> b;
  for (int l = 1; l <= 4; ++l)
    for (int k = 0; k < 2; ++k)
      b.push_back({"layer" + std::to_string(l) + "." + std::to_string(k), (l > 1 && k == 0) ? 2 : 1, l > 1 && k == 0});
  return b;
}

// TorchScript source of the forward (parameters are attributes named by scriptName()).
std::string scriptSource() {
  std::ostringstream s;
  auto conv = [&](const std::string& in, const std::string& out, const std::string& p, int stride, int pad) {
    s << "        " << out << " = torch.conv2d(" << in << ", self." << scriptName(p + ".weight") << ", None, ["
      << stride << ", " << stride << "], [" << pad << ", " << pad << "], [1, 1], 1)\n";
  };
  auto bn = [&](const std::string& x, const std::string& p) {
    s << "        " << x << " = torch.batch_norm(" << x << ", self." << scriptName(p + ".weight") << ", self."
      << scriptName(p + ".bias") << ", self." << scriptName(p + ".running_mean") << ", self."
      << scriptName(p + ".running_var") << ", False, 0.1, 1e-05, False)\n";
  };
  s << "    def forward(self, x: Tensor) -> Tensor:\n";
  conv("x", "x", "conv1", 2, 3);
  bn("x", "bn1");
  s << "        x = torch.relu(x)\n";
  s << "        x = torch.max_pool2d(x, [3, 3], [2, 2], [1, 1], [1, 1], False)\n";
  for (const auto& b : blocks()) {
    conv("x", "y", b.prefix + ".conv1", b.stride, 1);
    bn("y", b.prefix + ".bn1");
    s << "        y = torch.relu(y)\n";
    conv("y", "y", b.prefix + ".conv2", 1, 1);
    bn("y", b.prefix + ".bn2");
    if (b.downsample) {
      conv("x", "x", b.prefix + ".downsample.0", b.stride, 0);
      bn("x", b.prefix + ".downsample.1");
    }
    s << "        x = torch.relu(y + x)\n";
  }
  s << "        return x\n";
  return s.str();
}

}  // namespace

class TorchResNet18 final : public ResNet18Net {
 public:
  TorchResNet18(const StateDict& weights, const ResNet18Options& o) : options(o) {
    options.weights = nullptr;
    try {
      setThreads();
      build(weights);
    } catch (const c10::Error& e) {
      REEF_FAIL("resnet18: LibTorch failed to build the network: ", e.what_without_backtrace());
    }
  }
  void describe(const std::vector<cv::Mat>& images, DescriptorBatch& out) override;

  ResNet18Options options;
  std::unordered_map<std::string, at::Tensor> params;  // eager modes
  torch::jit::Module module;                            // script mode

  void setThreads() const {
    const int n = resolveThreads(options.threads);
    if (at::get_num_threads() != n) at::set_num_threads(n);
  }

  const at::Tensor& p(const std::string& name) const {
    auto it = params.find(name);
    REEF_CHECK(it != params.end(), "internal: resnet18 parameter ", name);
    return it->second;
  }
  at::Tensor conv(const at::Tensor& x, const std::string& prefix, int stride, int pad) const {
    return at::conv2d(x, p(prefix + ".weight"), {}, {stride, stride}, {pad, pad});
  }
  at::Tensor bn(const at::Tensor& x, const std::string& prefix) const {
    return at::batch_norm(x, p(prefix + ".weight"), p(prefix + ".bias"), p(prefix + ".running_mean"),
                          p(prefix + ".running_var"), false, 0.1, 1e-5, false);
  }
  // bf16: every convolution with its batch norm folded in (in fp32, before the cast: w * g / sqrt(v +
  // eps), b - m * g / sqrt(v + eps)), so a block is two convolutions with bias and no norm pass.
  at::Tensor convBn(const at::Tensor& x, const std::string& conv, int stride, int pad) const {
    return at::conv2d(x, p(conv + ".weight"), p(conv + ".bias"), {stride, stride}, {pad, pad});
  }
  at::Tensor folded(at::Tensor x) const {
    x = convBn(x, "conv1", 2, 3).relu_();
    x = at::max_pool2d(x, {3, 3}, {2, 2}, {1, 1});
    for (const auto& b : blocks()) {
      at::Tensor y = convBn(x, b.prefix + ".conv1", b.stride, 1).relu_();
      y = convBn(y, b.prefix + ".conv2", 1, 1);
      if (b.downsample) x = convBn(x, b.prefix + ".downsample.0", b.stride, 0);
      x = y.add_(x).relu_();
    }
    return x;
  }
  // The batch norm that follows a convolution (torchvision's names).
  static std::string normOf(const std::string& conv) {
    if (conv == "conv1") return "bn1";
    const auto dot = conv.rfind('.');
    const std::string last = conv.substr(dot + 1), head = conv.substr(0, dot);
    if (last == "conv1") return head + ".bn1";
    if (last == "conv2") return head + ".bn2";
    return head + ".1";  // downsample.0 -> downsample.1
  }
  void buildFolded(const StateDict& weights) {
    auto tensor = [&](const std::string& name) {
      const WeightTensor& t = *weights.find(name);
      return at::from_blob(const_cast<float*>(t.data.data()), t.shape, at::kFloat).clone();
    };
    for (const auto& spec : resnet18Spec()) {
      if (spec.shape.size() != 4) continue;  // convolutions only; their norms are folded in
      const std::string conv = spec.name.substr(0, spec.name.size() - std::string(".weight").size());
      const std::string bn = normOf(conv);
      const at::Tensor scale = tensor(bn + ".weight") / (tensor(bn + ".running_var") + 1e-5).sqrt();
      const at::Tensor w = tensor(spec.name) * scale.reshape({-1, 1, 1, 1});
      const at::Tensor b = tensor(bn + ".bias") - tensor(bn + ".running_mean") * scale;
      params.emplace(conv + ".weight", w.to(at::kBFloat16).contiguous(at::MemoryFormat::ChannelsLast));
      params.emplace(conv + ".bias", b.to(at::kBFloat16));
    }
  }
  at::Tensor eager(at::Tensor x) const {
    x = bn(conv(x, "conv1", 2, 3), "bn1").relu_();
    x = at::max_pool2d(x, {3, 3}, {2, 2}, {1, 1});
    for (const auto& b : blocks()) {
      at::Tensor y = bn(conv(x, b.prefix + ".conv1", b.stride, 1), b.prefix + ".bn1").relu_();
      y = bn(conv(y, b.prefix + ".conv2", 1, 1), b.prefix + ".bn2");
      if (b.downsample) x = bn(conv(x, b.prefix + ".downsample.0", b.stride, 0), b.prefix + ".downsample.1");
      x = y.add_(x).relu_();
    }
    return x;
  }

  bool bf16() const { return options.precision == Precision::BF16; }

  void build(const StateDict& weights) {
    c10::InferenceMode guard(false);  // parameters must be normal tensors for TorchScript
    // bf16: eager NHWC in bfloat16, batch norms folded into the convolutions (buildFolded; oneDNN's
    // bf16 convolutions with fp32 accumulation, the residual adds in bf16).
    const bool channelsLast = options.mode == ResNetMode::ChannelsLast;
    if (bf16()) {
      buildFolded(weights);
    } else if (options.mode == ResNetMode::Script) {
      torch::jit::Module m("ReefResNet18Trunk");
      for (const auto& spec : resnet18Spec()) {
        const WeightTensor& t = *weights.find(spec.name);
        at::Tensor v = at::from_blob(const_cast<float*>(t.data.data()), t.shape, at::kFloat).clone();
        m.register_parameter(scriptName(spec.name), v, false);
      }
      m.define(scriptSource());
      m.eval();
      torch::jit::Module frozen = torch::jit::freeze(m);
      module = torch::jit::optimize_for_inference(frozen);
    } else {
      for (const auto& spec : resnet18Spec()) {
        const WeightTensor& t = *weights.find(spec.name);
        at::Tensor v = at::from_blob(const_cast<float*>(t.data.data()), t.shape, at::kFloat).clone();
        if (channelsLast && v.dim() == 4) v = v.contiguous(at::MemoryFormat::ChannelsLast);
        params.emplace(spec.name, v);
      }
    }
  }

  // BGR uint8 -> normalised RGB float, NCHW or NHWC.
  at::Tensor input(const std::vector<cv::Mat>& images, std::size_t begin, std::size_t end, bool nhwc) const {
    const int h = images[begin].rows, w = images[begin].cols;
    const auto n = static_cast<std::int64_t>(end - begin);
    at::Tensor t = nhwc ? at::empty({n, 3, h, w}, at::TensorOptions(at::kFloat).memory_format(at::MemoryFormat::ChannelsLast))
                        : at::empty({n, 3, h, w}, at::kFloat);
    float* out = t.data_ptr<float>();
    // (v / 255 - mean) / std in float32, exactly as torchvision's ToTensor + Normalize compute it,
    // through a lookup table per channel.
    float lut[3][256];
    for (int c = 0; c < 3; ++c)
      for (int v = 0; v < 256; ++v) lut[c][v] = (static_cast<float>(v) / 255.0f - kMean[c]) / kStd[c];
    const std::size_t plane = static_cast<std::size_t>(h) * w;
    for (std::size_t i = begin; i < end; ++i) {
      float* img = out + (i - begin) * plane * 3;
      for (int y = 0; y < h; ++y) {
        const unsigned char* row = images[i].ptr<unsigned char>(y);
        if (nhwc) {
          float* o = img + static_cast<std::size_t>(y) * w * 3;
          for (int x = 0; x < w; ++x)
            for (int c = 0; c < 3; ++c) o[3 * x + c] = lut[c][row[3 * x + (2 - c)]];  // BGR -> RGB
        } else {
          for (int c = 0; c < 3; ++c) {
            float* o = img + c * plane + static_cast<std::size_t>(y) * w;
            const float* l = lut[c];
            const int src = 2 - c;  // BGR -> RGB
            for (int x = 0; x < w; ++x) o[x] = l[row[3 * x + src]];
          }
        }
      }
    }
    return t;
  }
};

void TorchResNet18::describe(const std::vector<cv::Mat>& images, DescriptorBatch& out) {
  TorchResNet18& m = *this;
  c10::InferenceMode guard;
  const std::size_t bs = static_cast<std::size_t>(m.options.batchSize);
  try {
    m.setThreads();
    for (std::size_t b = 0; b < images.size(); b += bs) {
      const std::size_t e = std::min(images.size(), b + bs);
      at::Tensor y;
      if (m.bf16()) {
        y = m.folded(m.input(images, b, e, true).to(at::kBFloat16)).to(at::kFloat);
      } else if (m.options.mode == ResNetMode::Script) {
        y = m.module.forward({m.input(images, b, e, false)}).toTensor();
      } else {
        y = m.eager(m.input(images, b, e, m.options.mode == ResNetMode::ChannelsLast));
      }
      y = y.contiguous();
      REEF_CHECK(y.dim() == 4 && y.size(0) == static_cast<std::int64_t>(e - b) && y.size(1) == 512 &&
                     y.size(2) == out.rows && y.size(3) == out.cols,
                 "internal: resnet18 output shape");
      std::memcpy(out.image(static_cast<int>(b)), y.data_ptr<float>(), (e - b) * out.imageSize() * sizeof(float));
    }
  } catch (const c10::Error& e) {
    REEF_FAIL("resnet18: LibTorch failed: ", e.what_without_backtrace());
  }
}

}  // namespace reef

// The plugin's entry (core/util/plugin.h): exceptions (reef::Error) pass through to the caller.
extern "C" __attribute__((visibility("default"))) reef::ResNet18Net* reef_torch_new_resnet18(
    const reef::StateDict& weights, const reef::ResNet18Options& options) {
  return new reef::TorchResNet18(weights, options);
}
