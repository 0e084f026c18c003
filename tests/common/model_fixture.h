#pragma once
// A trained-like classic model for tests that need one without training: a standardised MLP head
// from a seed, stored in a project's models table the way `train` stores its models (safetensors
// weights, the head's shape in the params).

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "core/embed/classic.h"
#include "core/embed/classic_head.h"
#include "core/embed/weights.h"
#include "core/store/database.h"
#include "core/util/json.h"

namespace reef::test {

inline ClassicHead randomClassicHead(std::uint32_t seed, const std::vector<int>& widths = {16, 8}) {
  ClassicHead head;
  std::mt19937 rng(seed);
  std::normal_distribution<float> g(0.f, 0.3f);
  for (int c = 0; c < kClassicChannels; ++c) {
    head.mean.push_back(0.1f + 0.01f * c);
    head.invStd.push_back(2.f + 0.1f * c);
  }
  int in = kClassicChannels;
  for (int w : widths) {
    ClassicHeadLayer l;
    l.out = w;
    l.in = in;
    for (int i = 0; i < w * in; ++i) l.weight.push_back(g(rng));
    for (int i = 0; i < w; ++i) l.bias.push_back(g(rng));
    head.layers.push_back(l);
    in = w;
  }
  return head;
}

// The new row's id.
inline std::int64_t insertClassicHeadModel(Database& db, const std::string& name, const ClassicHead& head) {
  const std::string w = serializeSafetensors(head.toStateDict());
  auto& ins = db.prepare("INSERT INTO models(name, backend, weights, params) VALUES (?, 'classic', ?, ?)");
  ins.bind(1, name);
  ins.bindBlob(2, w.data(), w.size());
  ins.bind(3, Json::object()
                  .set("backend", "classic")
                  .set("version", kClassicVersion)
                  .set("head_layers", head.toJson())
                  .dump());
  ins.run();
  return db.queryInt("SELECT last_insert_rowid()");
}

}  // namespace reef::test
