// ResNet18's parameter list, weight checks and random initialisation: everything about the
// architecture that needs no LibTorch (the network itself is in resnet18.cpp).

#include <cmath>
#include <set>

#include "core/embed/resnet18.h"
#include "core/util/error.h"

namespace reef {

const char* resNetModeName(ResNetMode mode) {
  switch (mode) {
    case ResNetMode::Eager: return "eager";
    case ResNetMode::ChannelsLast: return "channels_last";
    case ResNetMode::Script: return "script";
  }
  return "?";
}

ResNetMode parseResNetMode(const std::string& name) {
  if (name == "eager") return ResNetMode::Eager;
  if (name == "channels_last") return ResNetMode::ChannelsLast;
  if (name == "script") return ResNetMode::Script;
  REEF_FAIL("unknown resnet18 mode '", name, "' (use script, channels_last or eager)");
}

namespace {
void addBn(std::vector<ParamSpec>& s, const std::string& p, std::int64_t c) {
  for (const char* n : {"weight", "bias", "running_mean", "running_var"}) s.push_back({p + "." + n, {c}});
}
}  // namespace

const std::vector<ParamSpec>& resnet18Spec() {
  static const std::vector<ParamSpec> spec = [] {
    std::vector<ParamSpec> s;
    s.push_back({"conv1.weight", {64, 3, 7, 7}});
    addBn(s, "bn1", 64);
    std::int64_t in = 64;
    const std::int64_t widths[4] = {64, 128, 256, 512};
    for (int l = 0; l < 4; ++l) {
      const std::int64_t out = widths[l];
      for (int b = 0; b < 2; ++b) {
        const std::string p = "layer" + std::to_string(l + 1) + "." + std::to_string(b);
        const std::int64_t cin = b == 0 ? in : out;
        s.push_back({p + ".conv1.weight", {out, cin, 3, 3}});
        addBn(s, p + ".bn1", out);
        s.push_back({p + ".conv2.weight", {out, out, 3, 3}});
        addBn(s, p + ".bn2", out);
        if (b == 0 && l > 0) {
          s.push_back({p + ".downsample.0.weight", {out, cin, 1, 1}});
          addBn(s, p + ".downsample.1", out);
        }
      }
      in = out;
    }
    return s;
  }();
  return spec;
}

void checkResNet18Weights(const StateDict& weights, const std::string& what) {
  std::set<std::string> expected;
  for (const auto& p : resnet18Spec()) expected.insert(p.name);
  auto endsWith = [](const std::string& s, const std::string& t) {
    return s.size() >= t.size() && s.compare(s.size() - t.size(), t.size(), t) == 0;
  };
  // Unexpected names first: they tell the wrong architecture apart from a damaged file.
  for (const auto& name : weights.names()) {
    if (expected.count(name) || name.rfind("fc.", 0) == 0 || endsWith(name, ".num_batches_tracked")) continue;
    std::string hint;
    if (name.find(".conv3.") != std::string::npos || name.find(".bn3.") != std::string::npos)
      hint = " (bottleneck blocks: a resnet50 or deeper file, not resnet18)";
    else if (name.rfind("layer", 0) == 0 && name.size() > 8 && name[6] == '.' && name[7] >= '2')
      hint = " (a third block in a layer: a resnet34 or deeper file, not resnet18)";
    else if (name.find("features.") == 0 || name.find("classifier.") == 0)
      hint = " (not a ResNet: another torchvision architecture)";
    REEF_FAIL(what, ": unexpected tensor '", name, "'", hint, "; expected torchvision resnet18 names");
  }
  for (const auto& p : resnet18Spec()) {
    const WeightTensor* t = weights.find(p.name);
    REEF_CHECK(t, what, ": missing tensor '", p.name, "' (not a complete resnet18 state dict)");
    WeightTensor want;
    want.shape = p.shape;
    REEF_CHECK(t->shape == p.shape, what, ": tensor '", p.name, "' has shape ", t->shapeString(), ", resnet18 needs ",
               want.shapeString());
    REEF_CHECK(static_cast<std::int64_t>(t->data.size()) == t->numel(), what, ": tensor '", p.name, "' is incomplete");
    for (std::size_t i = 0; i < t->data.size(); ++i)
      REEF_CHECK(std::isfinite(t->data[i]), what, ": tensor '", p.name, "' holds ",
                 std::isnan(t->data[i]) ? "NaN" : "an infinite value", " (element ", i, ")");
    if (endsWith(p.name, ".running_var"))
      for (float v : t->data) REEF_CHECK(v >= 0, what, ": tensor '", p.name, "' holds a negative variance");
  }
}

namespace {
// splitmix64 and a Box-Muller normal: portable, unlike std::normal_distribution.
struct Rng {
  std::uint64_t s;
  std::uint64_t next() {
    std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return (static_cast<double>(next() >> 11) + 0.5) * (1.0 / 9007199254740992.0); }
  double normal() {
    double u1 = uniform(), u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }
};
}  // namespace

StateDict resnet18RandomInit(std::uint64_t seed) {
  Rng rng{seed * 0x2545F4914F6CDD1Dull + 0x1234567};
  StateDict sd;
  for (const auto& p : resnet18Spec()) {
    WeightTensor t;
    t.shape = p.shape;
    t.data.assign(static_cast<std::size_t>(t.numel()), 0.0f);
    auto endsWith = [&](const char* s) {
      std::string x(s);
      return p.name.size() >= x.size() && p.name.compare(p.name.size() - x.size(), x.size(), x) == 0;
    };
    if (p.shape.size() == 4) {
      // kaiming_normal_(mode="fan_out", nonlinearity="relu"): std = sqrt(2 / (out * kh * kw)).
      const double std = std::sqrt(2.0 / static_cast<double>(p.shape[0] * p.shape[2] * p.shape[3]));
      for (auto& v : t.data) v = static_cast<float>(rng.normal() * std);
    } else if (endsWith(".weight") || endsWith(".running_var")) {
      for (auto& v : t.data) v = 1.0f;
    }
    sd.set(p.name, std::move(t));
  }
  return sd;
}

std::string resnet18WeightsSha256(const StateDict& weights) {
  std::vector<std::string> names;
  for (const auto& p : resnet18Spec()) names.push_back(p.name);
  return tensorsSha256(weights, names);
}

}  // namespace reef
