#include "core/embed/classic_head.h"

#include <cmath>
#include <cstdio>
#include <set>

#include "core/embed/classic.h"
#include "core/util/error.h"

namespace reef {

namespace {

constexpr int kMaxWidth = 4096;
constexpr int kMaxLayers = 8;

void checkFinite(const WeightTensor& t, const std::string& what, const std::string& name) {
  for (float v : t.data) REEF_CHECK(std::isfinite(v), what, ": '", name, "' holds a NaN or infinite value");
}

}  // namespace

std::int64_t ClassicHead::parameters() const {
  std::int64_t n = 0;
  for (const auto& l : layers) n += static_cast<std::int64_t>(l.weight.size() + l.bias.size());
  return n;
}

std::string ClassicHead::describeShape() const {
  std::string s = mean.empty() ? "" : "standardise, ";
  s += std::to_string(kClassicChannels);
  for (std::size_t i = 0; i < layers.size(); ++i) {
    if (i > 0) s += " -> ReLU";
    s += " -> " + std::to_string(layers[i].out);
  }
  s += " per cell";
  if (centreSigma > 0) {
    char buf[64];
    std::snprintf(buf, sizeof buf, ", centre-weighted (sigma %.3g of the window)", centreSigma);
    s += buf;
  }
  return s;
}

void ClassicHead::apply(const float* in, std::size_t cells, float* out) const {
  std::vector<double> cur, next;
  for (std::size_t c = 0; c < cells; ++c) {
    cur.assign(static_cast<std::size_t>(kClassicChannels), 0.0);  // the last cell left the output width
    for (int k = 0; k < kClassicChannels; ++k) {
      double v = in[static_cast<std::size_t>(k) * cells + c];
      if (!mean.empty()) v = (v - mean[static_cast<std::size_t>(k)]) * invStd[static_cast<std::size_t>(k)];
      cur[static_cast<std::size_t>(k)] = v;
    }
    for (std::size_t li = 0; li < layers.size(); ++li) {
      const ClassicHeadLayer& l = layers[li];
      next.assign(static_cast<std::size_t>(l.out), 0.0);
      for (int o = 0; o < l.out; ++o) {
        // Double accumulation: the trainer's float arithmetic agrees to ~1e-5 (tested).
        double acc = l.bias.empty() ? 0.0 : l.bias[static_cast<std::size_t>(o)];
        const float* w = l.weight.data() + static_cast<std::size_t>(o) * static_cast<std::size_t>(l.in);
        for (int k = 0; k < l.in; ++k) acc += double(w[k]) * cur[static_cast<std::size_t>(k)];
        if (li + 1 < layers.size() && acc < 0) acc = 0;  // ReLU between layers
        next[static_cast<std::size_t>(o)] = acc;
      }
      cur.swap(next);
    }
    for (int o = 0; o < outChannels(); ++o)
      out[static_cast<std::size_t>(o) * cells + c] = static_cast<float>(cur[static_cast<std::size_t>(o)]);
  }
}

StateDict ClassicHead::toStateDict() const {
  StateDict d;
  if (legacyLinear) {
    const auto& l = layers.at(0);
    d.set("projection", WeightTensor{{l.out, l.in}, l.weight, "F32"});
    if (!l.bias.empty()) d.set("bias", WeightTensor{{l.out}, l.bias, "F32"});
    return d;
  }
  if (!mean.empty()) {
    d.set("input_mean", WeightTensor{{kClassicChannels}, mean, "F32"});
    d.set("input_inv_std", WeightTensor{{kClassicChannels}, invStd, "F32"});
  }
  if (centreSigma > 0) d.set("centre_sigma", WeightTensor{{1}, {static_cast<float>(centreSigma)}, "F32"});
  for (std::size_t i = 0; i < layers.size(); ++i) {
    const auto& l = layers[i];
    const std::string p = "layer" + std::to_string(i);
    d.set(p + ".weight", WeightTensor{{l.out, l.in}, l.weight, "F32"});
    d.set(p + ".bias", WeightTensor{{l.out}, l.bias, "F32"});
  }
  return d;
}

Json ClassicHead::toJson() const {
  Json widths = Json::array();
  for (const auto& l : layers) widths.push(l.out);
  return Json::object()
      .set("form", legacyLinear ? "linear" : "mlp")
      .set("standardised", !mean.empty())
      .set("in", kClassicChannels)
      .set("widths", widths)
      .set("parameters", parameters())
      .set("centre_sigma", centreSigma)
      .set("shape", describeShape());
}

bool isClassicHead(const StateDict& tensors) {
  return tensors.find("projection") || tensors.find("layer0.weight");
}

ClassicHead parseClassicHead(const StateDict& tensors, const std::string& what) {
  ClassicHead h;
  if (tensors.find("projection")) {
    const WeightTensor* p = tensors.find("projection");
    REEF_CHECK(p->shape.size() == 2 && p->shape[1] == kClassicChannels && p->shape[0] >= 1 && p->shape[0] <= kMaxWidth,
               what, ": 'projection' must be [Cout, ", kClassicChannels, "] with 1 <= Cout <= ", kMaxWidth, ", got ",
               p->shapeString());
    for (const auto& name : tensors.names())
      REEF_CHECK(name == "projection" || name == "bias", what, ": unexpected tensor '", name,
                 "' in a linear classic head (only 'projection' and 'bias')");
    checkFinite(*p, what, "projection");
    ClassicHeadLayer l;
    l.out = static_cast<int>(p->shape[0]);
    l.in = kClassicChannels;
    l.weight = p->data;
    if (const WeightTensor* b = tensors.find("bias")) {
      REEF_CHECK(b->shape.size() == 1 && b->shape[0] == l.out, what, ": 'bias' must be [", l.out, "], got ",
                 b->shapeString());
      checkFinite(*b, what, "bias");
      l.bias = b->data;
    }
    h.layers.push_back(std::move(l));
    h.legacyLinear = true;
    return h;
  }
  REEF_CHECK(tensors.find("layer0.weight"), what, ": a classic head needs 'projection' [Cout, ", kClassicChannels,
             "] or 'layer0.weight' [H, ", kClassicChannels, "]");
  std::set<std::string> known;
  const WeightTensor* m = tensors.find("input_mean");
  const WeightTensor* s = tensors.find("input_inv_std");
  REEF_CHECK(!m == !s, what, ": 'input_mean' and 'input_inv_std' come together");
  if (m) {
    for (const auto* t : {m, s})
      REEF_CHECK(t->shape.size() == 1 && t->shape[0] == kClassicChannels, what, ": the input statistics must be [",
                 kClassicChannels, "], got ", t->shapeString());
    checkFinite(*m, what, "input_mean");
    checkFinite(*s, what, "input_inv_std");
    for (float v : s->data) REEF_CHECK(v > 0, what, ": 'input_inv_std' must be positive");
    h.mean = m->data;
    h.invStd = s->data;
    known.insert("input_mean");
    known.insert("input_inv_std");
  }
  if (const WeightTensor* c = tensors.find("centre_sigma")) {
    REEF_CHECK(c->shape.size() == 1 && c->shape[0] == 1, what, ": 'centre_sigma' must be [1], got ", c->shapeString());
    checkFinite(*c, what, "centre_sigma");
    REEF_CHECK(c->data[0] >= 0 && c->data[0] <= kMaxCentreSigma, what, ": 'centre_sigma' must be in [0, ",
               kMaxCentreSigma, "], got ", c->data[0]);
    h.centreSigma = c->data[0];
    known.insert("centre_sigma");
  }
  int in = kClassicChannels;
  for (int i = 0; i < kMaxLayers; ++i) {
    const std::string p = "layer" + std::to_string(i);
    const WeightTensor* w = tensors.find(p + ".weight");
    if (!w) break;
    REEF_CHECK(w->shape.size() == 2 && w->shape[1] == in && w->shape[0] >= 1 && w->shape[0] <= kMaxWidth, what, ": '",
               p, ".weight' must be [H, ", in, "] with 1 <= H <= ", kMaxWidth, ", got ", w->shapeString());
    const WeightTensor* b = tensors.find(p + ".bias");
    REEF_CHECK(b && b->shape.size() == 1 && b->shape[0] == w->shape[0], what, ": '", p, ".bias' must be [",
               w->shape[0], "]");
    checkFinite(*w, what, p + ".weight");
    checkFinite(*b, what, p + ".bias");
    ClassicHeadLayer l;
    l.out = static_cast<int>(w->shape[0]);
    l.in = in;
    l.weight = w->data;
    l.bias = b->data;
    in = l.out;
    h.layers.push_back(std::move(l));
    known.insert(p + ".weight");
    known.insert(p + ".bias");
  }
  for (const auto& name : tensors.names())
    REEF_CHECK(known.count(name), what, ": unexpected tensor '", name, "' in a classic head");
  return h;
}

}  // namespace reef
