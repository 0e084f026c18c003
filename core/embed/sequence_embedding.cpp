#include "core/embed/sequence_embedding.h"

#include <cmath>
#include <cstdlib>

#include "core/util/error.h"

namespace reef {

const char* const kDefaultSequenceRule = "mean-2";

std::string SequenceEmbeddingOptions::name() const {
  switch (rule) {
    case SequenceRule::Random: return "random";
    case SequenceRule::First: return "first";
    case SequenceRule::Middle: return "middle";
    case SequenceRule::Mean: return maxPatches == 0 ? "mean-all" : "mean-" + std::to_string(maxPatches);
  }
  return "?";
}

SequenceEmbeddingOptions SequenceEmbeddingOptions::parse(const std::string& name, std::uint64_t seed) {
  SequenceEmbeddingOptions o;
  o.seed = seed;
  o.maxPatches = 0;
  if (name == "random") o.rule = SequenceRule::Random;
  else if (name == "first") o.rule = SequenceRule::First;
  else if (name == "middle") o.rule = SequenceRule::Middle;
  else if (name == "mean" || name == "mean-all") o.rule = SequenceRule::Mean;
  else if (name.rfind("mean-", 0) == 0 && name.size() > 5 && name.size() <= 9 &&
           name.find_first_not_of("0123456789", 5) == std::string::npos) {
    o.rule = SequenceRule::Mean;
    o.maxPatches = std::atoi(name.c_str() + 5);
    // In the rule's own words (the fields' checks below say the same by field).
    REEF_CHECK(o.maxPatches != 1, "sequence rule mean-1 is the rule first; use first");
    REEF_CHECK(o.maxPatches >= 2 && o.maxPatches <= 1000, "sequence rule ", name, ": mean-K takes K in [2, 1000]");
  } else {
    REEF_FAIL("unknown sequence-embedding rule '", name, "' (use random, first, middle, mean-all or mean-K)");
  }
  o.check();
  return o;
}

const char* sequenceRuleName(SequenceRule r) {
  switch (r) {
    case SequenceRule::Random: return "random";
    case SequenceRule::First: return "first";
    case SequenceRule::Middle: return "middle";
    case SequenceRule::Mean: return "mean";
  }
  return "?";
}

SequenceRule parseSequenceRule(const std::string& name) {
  for (SequenceRule r : {SequenceRule::Random, SequenceRule::First, SequenceRule::Middle, SequenceRule::Mean})
    if (name == sequenceRuleName(r)) return r;
  REEF_FAIL("unknown sequence rule '", name, "' (random, first, middle or mean)");
}

const OptionTable<SequenceEmbeddingOptions>& SequenceEmbeddingOptions::table() {
  using O = SequenceEmbeddingOptions;
  static const OptionTable<O> t =
      OptionTable<O>()
          .named("rule", &O::rule, "which patches of a sequence are described: random, first, middle or mean",
                 sequenceRuleName, parseSequenceRule, {"random", "first", "middle", "mean"})
          .integer("max_patches", &O::maxPatches, "mean: at most this many patches, spread over the sequence (0 = all)",
                   0, 1000)
          .also([](const O& o) {
            return o.rule == SequenceRule::Mean && o.maxPatches == 1 ? std::string("must not be 1 with the mean rule (that is rule first)")
                                                                     : std::string();
          })
          .uint64("seed", &O::seed, "random: the seed of the draw");
  return t;
}

void SequenceEmbeddingOptions::check() const { table().check(*this); }

std::vector<int> selectPatches(int length, std::int64_t sequenceId, const SequenceEmbeddingOptions& o) {
  REEF_CHECK(length >= 1, "sequence ", sequenceId, " has no patches");
  switch (o.rule) {
    case SequenceRule::First: return {0};
    case SequenceRule::Middle: return {(length - 1) / 2};
    case SequenceRule::Random: {
      std::uint64_t z = o.seed * 0x9E3779B97F4A7C15ull + static_cast<std::uint64_t>(sequenceId) + 0x632BE59BD9B4E019ull;
      z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
      z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
      z ^= z >> 31;
      return {static_cast<int>(z % static_cast<std::uint64_t>(length))};
    }
    case SequenceRule::Mean: {
      const int k = (o.maxPatches == 0 || o.maxPatches >= length) ? length : o.maxPatches;
      std::vector<int> out;
      if (k == length) {
        for (int i = 0; i < length; ++i) out.push_back(i);
        return out;
      }
      // k positions spread evenly, first and last included: round(i * (length - 1) / (k - 1)).
      for (int i = 0; i < k; ++i) {
        int p = static_cast<int>((static_cast<std::int64_t>(i) * (length - 1) * 2 + (k - 1)) / (2 * (k - 1)));
        if (out.empty() || p > out.back()) out.push_back(p);
      }
      return out;
    }
  }
  return {0};
}

double l2Normalize(float* v, std::size_t n) {
  double s = 0;
  for (std::size_t i = 0; i < n; ++i) s += double(v[i]) * v[i];
  const double norm = std::sqrt(s);
  if (norm > 0) {
    const float inv = static_cast<float>(1.0 / norm);
    for (std::size_t i = 0; i < n; ++i) v[i] *= inv;
  }
  return norm;
}

void aggregateSequence(const std::vector<const float*>& descriptors, std::size_t dim, float* out) {
  REEF_CHECK(!descriptors.empty(), "internal: aggregateSequence of nothing");
  std::vector<double> acc(dim, 0.0);
  for (const float* d : descriptors) {
    double s = 0;
    for (std::size_t i = 0; i < dim; ++i) s += double(d[i]) * d[i];
    const double inv = s > 0 ? 1.0 / std::sqrt(s) : 0.0;
    for (std::size_t i = 0; i < dim; ++i) acc[i] += d[i] * inv;
  }
  for (std::size_t i = 0; i < dim; ++i) out[i] = static_cast<float>(acc[i]);
  l2Normalize(out, dim);
}

}  // namespace reef
