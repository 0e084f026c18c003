// The trainable networks in LibTorch: the only translation unit of core/train that includes it. Built
// into the LibTorch plugin (core/util/plugin.h), never into reef_train: core/train/triplet_net.cpp
// finds reef_torch_new_triplet_net there.

#include "core/train/triplet_net.h"

#include <torch/cuda.h>
#include <torch/script.h>

#include <ATen/Parallel.h>
#include <ATen/autocast_mode.h>

#include <cmath>
#include <cstring>
#include <map>
#include <unordered_map>

#include "core/embed/classic.h"
#include "core/embed/classic_head.h"
#include "core/embed/descriptor.h"
#include "core/embed/resnet18.h"
#include "core/util/error.h"
#include "core/util/plugin.h"

namespace reef {

namespace {

const float kMean[3] = {0.485f, 0.456f, 0.406f};  // RGB, as the resnet18 backend
const float kStd[3] = {0.229f, 0.224f, 0.225f};
constexpr double kBeta1 = 0.9, kBeta2 = 0.999, kEps = 1e-8;

struct Block {
  std::string prefix;
  int stride;
  bool downsample;
  int layer;
};
std::vector<Block> blocks() {
  std::vector<Block> b;
  for (int l = 1; l <= 4; ++l)
    for (int k = 0; k < 2; ++k)
      b.push_back({"layer" + std::to_string(l) + "." + std::to_string(k), (l > 1 && k == 0) ? 2 : 1, l > 1 && k == 0, l});
  return b;
}

at::Tensor l2rows(const at::Tensor& y) {
  at::Tensor f = y.flatten(1);
  return f / f.norm(2, {1}, true).clamp_min(1e-12);
}

WeightTensor toWeight(const at::Tensor& t) {
  at::Tensor c = t.detach().to(at::kCPU).contiguous();
  WeightTensor w;
  w.shape.assign(c.sizes().begin(), c.sizes().end());
  w.data.resize(static_cast<std::size_t>(c.numel()));
  if (c.numel()) std::memcpy(w.data.data(), c.data_ptr<float>(), w.data.size() * sizeof(float));
  return w;
}

at::Tensor fromWeight(const WeightTensor& w, const std::string& what, const std::vector<std::int64_t>& shape) {
  REEF_CHECK(w.shape == shape, what, ": shape ", w.shapeString(), " where the network needs another");
  return at::from_blob(const_cast<float*>(w.data.data()), w.shape, at::kFloat).clone();
}

// The shared part: parameters, Adam, the semi-hard triplet step.
class NetBase : public TripletNet {
 public:
  explicit NetBase(const TripletNetOptions& o) : m_opt(o) {
    m_device = (o.allowCuda && torch::cuda::is_available()) ? at::Device(at::kCUDA) : at::Device(at::kCPU);
    setThreads();
  }

  std::string device() const override { return m_device.is_cuda() ? "cuda" : "cpu"; }
  std::int64_t trainableParameters() const override {
    std::int64_t n = 0;
    for (const auto& name : m_trainable) n += m_params.at(name).numel();
    return n;
  }

  std::vector<float> embed(const std::vector<cv::Mat>& images) override {
    checkDescriptorInput(images);
    setThreads();
    at::NoGradGuard guard;
    std::vector<float> out;
    const std::size_t bs = 64;
    try {
      for (std::size_t b = 0; b < images.size(); b += bs) {
        const std::size_t e = std::min(images.size(), b + bs);
        std::vector<cv::Mat> part(images.begin() + static_cast<std::ptrdiff_t>(b),
                                  images.begin() + static_cast<std::ptrdiff_t>(e));
        at::Tensor y = l2rows(forward(part, false)).to(at::kCPU).contiguous();
        const float* p = y.data_ptr<float>();
        out.insert(out.end(), p, p + y.numel());
      }
    } catch (const c10::Error& e) {
      REEF_FAIL("training: LibTorch failed: ", e.what_without_backtrace());
    }
    return out;
  }

  TripletStepStats step(const std::vector<cv::Mat>& images, const std::vector<std::int64_t>& labels,
                        int pairs) override {
    REEF_CHECK(pairs >= 1 && static_cast<std::size_t>(2 * pairs) <= images.size() && labels.size() == images.size(),
               "training: malformed batch (", images.size(), " images, ", labels.size(), " labels, ", pairs, " pairs)");
    for (int t = 0; t < pairs; ++t)
      REEF_CHECK(labels[2 * t] == labels[2 * t + 1], "training: pair ", t, " has two labels");
    checkDescriptorInput(images);
    setThreads();
    TripletStepStats st;
    try {
      at::Tensor e = l2rows(forward(images, true));
      const int n = static_cast<int>(images.size());
      at::Tensor dist = (1.0 - at::matmul(e.detach(), e.detach().t())).to(at::kCPU).contiguous();
      const float* d = dist.data_ptr<float>();
      std::vector<std::int64_t> A, P, N;
      for (int t = 0; t < pairs; ++t) {
        const int a = 2 * t, p = 2 * t + 1;
        const float dap = d[static_cast<std::size_t>(a) * n + p];
        bool semi = false;
        const int neg = chooseNegative(d + static_cast<std::size_t>(a) * n, labels.data(), n, labels[a], dap,
                                       static_cast<float>(m_opt.margin), &semi);
        if (neg < 0) continue;
        A.push_back(a);
        P.push_back(p);
        N.push_back(neg);
        st.semiHard += semi ? 1 : 0;
      }
      st.triplets = pairs;
      REEF_CHECK(!A.empty(), "training: a batch without any negative (all images have one label)");
      auto idx = [&](const std::vector<std::int64_t>& v) {
        return at::from_blob(const_cast<std::int64_t*>(v.data()), {static_cast<std::int64_t>(v.size())}, at::kLong)
            .clone()
            .to(m_device);
      };
      at::Tensor ea = e.index_select(0, idx(A)), ep = e.index_select(0, idx(P)), en = e.index_select(0, idx(N));
      at::Tensor dap = 1.0 - (ea * ep).sum(1), dan = 1.0 - (ea * en).sum(1);
      at::Tensor l = at::relu(dap - dan + m_opt.margin);
      st.active = static_cast<int>((l > 0).sum().item<std::int64_t>());
      at::Tensor loss = l.mean();
      st.loss = loss.item<double>();
      for (const auto& name : m_trainable) {
        at::Tensor& t = m_params.at(name);
        if (t.grad().defined()) t.mutable_grad().zero_();
      }
      loss.backward();
      adam();
    } catch (const c10::Error& e) {
      REEF_FAIL("training: LibTorch failed: ", e.what_without_backtrace());
    }
    return st;
  }

  StateDict weights() const override {
    StateDict d;
    for (const auto& name : m_names) d.set(name, toWeight(m_params.at(name)));
    return d;
  }

  StateDict optimizerState() const override {
    StateDict d;
    for (const auto& name : m_trainable) {
      d.set("exp_avg." + name, toWeight(m_m.at(name)));
      d.set("exp_avg_sq." + name, toWeight(m_v.at(name)));
    }
    d.set("step", WeightTensor{{1}, {static_cast<float>(m_step)}, "F32"});
    return d;
  }

  void loadWeights(const StateDict& w) override {
    at::NoGradGuard guard;
    for (const auto& name : m_names) {
      const WeightTensor* t = w.find(name);
      REEF_CHECK(t, "checkpoint: missing tensor '", name, "'");
      at::Tensor& p = m_params.at(name);
      p.copy_(fromWeight(*t, "checkpoint tensor '" + name + "'", p.sizes().vec()).to(m_device));
    }
  }

  void load(const StateDict& w, const StateDict& opt) override {
    loadWeights(w);
    at::NoGradGuard guard;
    for (const auto& name : m_trainable) {
      const WeightTensor* a = opt.find("exp_avg." + name);
      const WeightTensor* b = opt.find("exp_avg_sq." + name);
      REEF_CHECK(a && b, "checkpoint: the optimizer state lacks '", name,
                 "' (saved with another 'trainable' setting?)");
      m_m.at(name).copy_(fromWeight(*a, "checkpoint exp_avg." + name, m_m.at(name).sizes().vec()).to(m_device));
      m_v.at(name).copy_(fromWeight(*b, "checkpoint exp_avg_sq." + name, m_v.at(name).sizes().vec()).to(m_device));
    }
    const WeightTensor* s = opt.find("step");
    REEF_CHECK(s && s->data.size() == 1 && s->data[0] >= 0, "checkpoint: the optimizer state lacks its step count");
    m_step = static_cast<std::int64_t>(s->data[0]);
  }

 protected:
  virtual at::Tensor forward(const std::vector<cv::Mat>& images, bool train) = 0;

  void setThreads() const {
    const int n = resolveThreads(m_opt.threads);
    if (at::get_num_threads() != n) at::set_num_threads(n);
  }

  void addParam(const std::string& name, at::Tensor value, bool trainable) {
    value = value.to(m_device);
    if (trainable) {
      value.requires_grad_(true);
      m_trainable.push_back(name);
      m_m.emplace(name, at::zeros_like(value).detach());
      m_v.emplace(name, at::zeros_like(value).detach());
    }
    m_names.push_back(name);
    m_params.emplace(name, value);
  }

  // One Adam step, PyTorch's torch.optim.Adam (non-amsgrad, no weight decay) arithmetic.
  void adam() {
    at::NoGradGuard guard;
    ++m_step;
    const double bc1 = 1.0 - std::pow(kBeta1, static_cast<double>(m_step));
    const double bc2 = 1.0 - std::pow(kBeta2, static_cast<double>(m_step));
    const double stepSize = m_opt.lr / bc1;
    const double bc2Sqrt = std::sqrt(bc2);
    for (const auto& name : m_trainable) {
      at::Tensor& p = m_params.at(name);
      if (!p.grad().defined()) continue;
      const at::Tensor& g = p.grad();
      at::Tensor& m = m_m.at(name);
      at::Tensor& v = m_v.at(name);
      m.mul_(kBeta1).add_(g, 1.0 - kBeta1);
      v.mul_(kBeta2).addcmul_(g, g, 1.0 - kBeta2);
      at::Tensor denom = (v.sqrt() / bc2Sqrt).add_(kEps);
      p.addcdiv_(m, denom, -stepSize);
    }
  }

  TripletNetOptions m_opt;
  at::Device m_device{at::kCPU};
  std::vector<std::string> m_names, m_trainable;
  std::unordered_map<std::string, at::Tensor> m_params, m_m, m_v;
  std::int64_t m_step = 0;
};

// CPU autocast to bf16 for one forward (PyTorch's torch.autocast('cpu', torch.bfloat16)): the
// convolutions run in bf16 on bf16 copies of the fp32 weights (cached for the region), gradients
// flow back to the fp32 weights. Off: nothing happens.
class CpuAutocast {
 public:
  explicit CpuAutocast(bool on) : m_on(on) {
    if (!m_on) return;
    m_was = at::autocast::is_cpu_enabled();
    m_dtype = at::autocast::get_autocast_cpu_dtype();
    at::autocast::set_cpu_enabled(true);
    at::autocast::set_autocast_cpu_dtype(at::kBFloat16);
    at::autocast::increment_nesting();
  }
  ~CpuAutocast() {
    if (!m_on) return;
    if (at::autocast::decrement_nesting() == 0) at::autocast::clear_cache();
    at::autocast::set_cpu_enabled(m_was);
    at::autocast::set_autocast_cpu_dtype(m_dtype);
  }
  CpuAutocast(const CpuAutocast&) = delete;
  CpuAutocast& operator=(const CpuAutocast&) = delete;

 private:
  bool m_on = false, m_was = false;
  at::ScalarType m_dtype = at::kBFloat16;
};

class ResNetNet : public NetBase {
 public:
  explicit ResNetNet(const TripletNetOptions& o) : NetBase(o) {
    REEF_CHECK(o.trainable == "all" || o.trainable == "last", "training: resnet18 trains 'all' or 'last', not '",
               o.trainable, "'");
    checkResNet18Weights(o.start, "the starting model");
    m_last = o.trainable == "last";
    m_bf16 = o.precision == Precision::BF16;
    for (const auto& spec : resnet18Spec()) {
      const bool stat = spec.name.find("running_") != std::string::npos;
      const bool late = spec.name.rfind("layer3.", 0) == 0 || spec.name.rfind("layer4.", 0) == 0;
      at::Tensor v = fromWeight(*o.start.find(spec.name), spec.name, spec.shape);
      // NHWC (channels_last) runs oneDNN's convolutions forward and backward: ~3x the NCHW path.
      if (v.dim() == 4) v = v.contiguous(at::MemoryFormat::ChannelsLast);
      addParam(spec.name, v, !stat && (!m_last || late));
    }
  }
  int dim(int imageSize) const override { return 512 * (imageSize / kCellSize) * (imageSize / kCellSize); }

 protected:
  const at::Tensor& p(const std::string& name) const { return m_params.at(name); }
  at::Tensor conv(const at::Tensor& x, const std::string& prefix, int stride, int pad) const {
    return at::conv2d(x, p(prefix + ".weight"), {}, {stride, stride}, {pad, pad});
  }
  // Eval-mode BatchNorm: running statistics frozen, affine parameters trainable.
  at::Tensor bn(const at::Tensor& x, const std::string& prefix) const {
    return at::batch_norm(x, p(prefix + ".weight"), p(prefix + ".bias"), p(prefix + ".running_mean"),
                          p(prefix + ".running_var"), false, 0.1, 1e-5, true);
  }
  at::Tensor block(at::Tensor x, const Block& b) const {
    at::Tensor y = at::relu(bn(conv(x, b.prefix + ".conv1", b.stride, 1), b.prefix + ".bn1"));
    y = bn(conv(y, b.prefix + ".conv2", 1, 1), b.prefix + ".bn2");
    if (b.downsample) x = bn(conv(x, b.prefix + ".downsample.0", b.stride, 0), b.prefix + ".downsample.1");
    return at::relu(y + x);
  }
  at::Tensor forward(const std::vector<cv::Mat>& images, bool train) override {
    CpuAutocast autocast(m_bf16 && m_device.is_cpu());
    return trunk(images, train).to(at::kFloat);  // the loss and the distances in fp32
  }
  at::Tensor trunk(const std::vector<cv::Mat>& images, bool train) {
    at::Tensor x = input(images).to(m_device);
    const auto bl = blocks();
    std::size_t i = 0;
    {
      // The frozen front of "last" needs no graph.
      at::AutoGradMode mode(train && !m_last && at::GradMode::is_enabled());
      x = at::relu(bn(conv(x, "conv1", 2, 3), "bn1"));
      x = at::max_pool2d(x, {3, 3}, {2, 2}, {1, 1});
      for (; i < bl.size() && (bl[i].layer <= 2 || !m_last); ++i) x = block(x, bl[i]);
      if (m_last) x = x.detach();
    }
    for (; i < bl.size(); ++i) x = block(x, bl[i]);
    return x;
  }
  static at::Tensor input(const std::vector<cv::Mat>& images) {
    const int h = images[0].rows, w = images[0].cols;
    const auto n = static_cast<std::int64_t>(images.size());
    at::Tensor t = at::empty({n, 3, h, w}, at::TensorOptions(at::kFloat).memory_format(at::MemoryFormat::ChannelsLast));
    float* out = t.data_ptr<float>();  // NHWC in memory
    float lut[3][256];
    for (int c = 0; c < 3; ++c)
      for (int v = 0; v < 256; ++v) lut[c][v] = (static_cast<float>(v) / 255.0f - kMean[c]) / kStd[c];
    const std::size_t plane = static_cast<std::size_t>(h) * w;
    for (std::size_t i = 0; i < images.size(); ++i) {
      float* img = out + i * plane * 3;
      for (int y = 0; y < h; ++y) {
        const unsigned char* row = images[i].ptr<unsigned char>(y);
        float* o = img + static_cast<std::size_t>(y) * w * 3;
        for (int x = 0; x < w; ++x)
          for (int c = 0; c < 3; ++c) o[3 * x + c] = lut[c][row[3 * x + (2 - c)]];  // BGR -> RGB
      }
    }
    return t;
  }

 private:
  bool m_last = true;
  bool m_bf16 = false;
};

// A new head: PyTorch's default initialisation of Conv2d / Linear (weight and bias uniform in
// +-1/sqrt(fan_in)), drawn from a portable generator so a seed gives the same head everywhere.
ClassicHead newClassicHead(const TripletNetOptions& o) {
  REEF_CHECK(o.inputMean.size() == static_cast<std::size_t>(kClassicChannels) &&
                 o.inputInvStd.size() == static_cast<std::size_t>(kClassicChannels),
             "training: a new classic head needs the ", kClassicChannels, " input statistics");
  REEF_CHECK(!o.headWidths.empty() && o.headWidths.size() <= 4, "training: a classic head has 1 to 4 layers");
  ClassicHead h;
  h.mean = o.inputMean;
  h.invStd = o.inputInvStd;
  std::uint64_t state = o.initSeed ^ 0x6a09e667f3bcc909ULL;
  auto next = [&] {
    std::uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  };
  int in = kClassicChannels;
  for (int width : o.headWidths) {
    REEF_CHECK(width >= 1 && width <= 4096, "training: head widths must be in [1, 4096], got ", width);
    ClassicHeadLayer l;
    l.out = width;
    l.in = in;
    const double bound = 1.0 / std::sqrt(static_cast<double>(in));
    auto draw = [&] { return static_cast<float>((static_cast<double>(next() >> 11) * 0x1.0p-53 * 2.0 - 1.0) * bound); };
    l.weight.resize(static_cast<std::size_t>(width) * static_cast<std::size_t>(in));
    for (auto& v : l.weight) v = draw();
    l.bias.resize(static_cast<std::size_t>(width));
    for (auto& v : l.bias) v = draw();
    h.layers.push_back(std::move(l));
    in = width;
  }
  if (o.identityStart) {
    REEF_CHECK(headCanStartAsIdentity(o.headWidths), "training: these head widths cannot start as the identity");
    const int C = kClassicChannels;
    const std::size_t n = h.layers.size();
    for (std::size_t li = 0; li < n; ++li) {
      ClassicHeadLayer& l = h.layers[li];
      for (auto& v : l.weight) v *= 0.1f;
      for (auto& v : l.bias) v *= 0.1f;
      auto set = [&l](int r, int c, float v) {
        l.weight[static_cast<std::size_t>(r) * static_cast<std::size_t>(l.in) + static_cast<std::size_t>(c)] = v;
        l.bias[static_cast<std::size_t>(r)] = 0.0f;
      };
      for (int k = 0; k < C; ++k) {
        if (n == 1) {
          set(k, k, 1.0f);  // one linear layer: x
        } else if (li == 0) {
          set(k, k, 1.0f);  // x and -x; the ReLUs keep their positive parts
          set(C + k, k, -1.0f);
        } else if (li + 1 < n) {
          set(k, k, 1.0f);  // both parts passed on
          set(C + k, C + k, 1.0f);
        } else {
          set(k, k, 1.0f);  // ReLU(x) - ReLU(-x) = x
          set(k, C + k, -1.0f);
        }
      }
    }
  }
  return h;
}

at::Tensor vecTensor(const std::vector<float>& v, std::vector<std::int64_t> shape) {
  return at::from_blob(const_cast<float*>(v.data()), shape, at::kFloat).clone();
}

class HeadNet : public NetBase {
 public:
  explicit HeadNet(const TripletNetOptions& o) : NetBase(o) {
    REEF_CHECK(o.trainable == "head", "training: the classic backend trains its 'head' only, not '", o.trainable, "'");
    ClassicHead h = o.start.empty() ? newClassicHead(o) : parseClassicHead(o.start, "the starting classic head");
    m_legacy = h.legacyLinear;
    m_standardise = !h.mean.empty();
    if (m_standardise) {
      addParam("input_mean", vecTensor(h.mean, {kClassicChannels}), false);
      addParam("input_inv_std", vecTensor(h.invStd, {kClassicChannels}), false);
    }
    for (std::size_t i = 0; i < h.layers.size(); ++i) {
      auto& l = h.layers[i];
      if (l.bias.empty()) l.bias.assign(static_cast<std::size_t>(l.out), 0.0f);
      const std::string w = m_legacy ? "projection" : "layer" + std::to_string(i) + ".weight";
      const std::string b = m_legacy ? "bias" : "layer" + std::to_string(i) + ".bias";
      addParam(w, vecTensor(l.weight, {l.out, l.in}), true);
      addParam(b, vecTensor(l.bias, {l.out}), true);
      m_layers.emplace_back(w, b);
    }
    m_out = h.outChannels();
    // The centre weighting: a new head's from the options, a started one keeps its own.
    m_centreSigma = m_legacy ? 0.0 : o.start.empty() ? o.centreSigma : h.centreSigma;
    if (m_centreSigma > 0) addParam("centre_sigma", at::full({1}, static_cast<float>(m_centreSigma)), false);
  }
  int dim(int imageSize) const override { return m_out * (imageSize / kCellSize) * (imageSize / kCellSize); }

 protected:
  at::Tensor forward(const std::vector<cv::Mat>& images, bool) override {
    ClassicOptions co;
    co.threads = m_opt.threads;
    ClassicBackend classic(co);
    DescriptorBatch d = classic.describe(images);
    const std::int64_t cells = static_cast<std::int64_t>(d.rows) * d.cols;
    at::Tensor x = at::from_blob(d.data.data(), {d.n, kClassicChannels, cells}, at::kFloat).clone().to(m_device);
    if (m_standardise)
      x = (x - m_params.at("input_mean").view({1, kClassicChannels, 1})) *
          m_params.at("input_inv_std").view({1, kClassicChannels, 1});
    for (std::size_t i = 0; i < m_layers.size(); ++i) {
      const at::Tensor& w = m_params.at(m_layers[i].first);
      x = at::matmul(w, x) + m_params.at(m_layers[i].second).view({1, w.size(0), 1});
      if (i + 1 < m_layers.size()) x = at::relu(x);
    }
    if (m_centreSigma > 0) {  // sqrt(a) per cell, as the stored model's patch descriptors (descriptor.h)
      std::vector<float> a = centreWeights(m_centreSigma, d.rows, d.cols);
      for (float& v : a) v = std::sqrt(v);
      x = x * at::from_blob(a.data(), {1, 1, cells}, at::kFloat).clone().to(m_device);
    }
    return x;  // N x Cout x cells (CHW order when flattened)
  }

 private:
  bool m_legacy = false, m_standardise = false;
  double m_centreSigma = 0;
  std::vector<std::pair<std::string, std::string>> m_layers;  // weight, bias names
  int m_out = kClassicChannels;
};

TripletNet* newTripletNet(const TripletNetOptions& options) {
  REEF_CHECK(options.lr > 0 && options.lr < 1, "training: learning rate must be in (0, 1), got ", options.lr);
  REEF_CHECK(options.margin > 0 && options.margin <= 2, "training: margin must be in (0, 2], got ", options.margin);
  try {
    if (options.backend == "resnet18") return new ResNetNet(options);
    if (options.backend == "classic") return new HeadNet(options);
  } catch (const c10::Error& e) {
    REEF_FAIL("training: LibTorch failed to build the network: ", e.what_without_backtrace());
  }
  REEF_FAIL("training: unknown backend '", options.backend, "' (resnet18 or classic)");
}

}  // namespace
}  // namespace reef

// The plugin's entries (core/util/plugin.h, core/train/triplet_net.h): reef::Error passes through.
extern "C" __attribute__((visibility("default"))) reef::TripletNet* reef_torch_new_triplet_net(
    const reef::TripletNetOptions& options) {
  return reef::newTripletNet(options);
}

extern "C" __attribute__((visibility("default"))) const char* reef_torch_plugin_abi() { return reef::torchPluginAbi(); }
