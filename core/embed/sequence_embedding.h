#pragma once
// Sequence embeddings for clustering: one vector per patch sequence, made from the descriptors of
// some of its patches. Each chosen patch's C x 4 x 4 grid is flattened (C order) and L2-normalised;
// the sequence embedding is the L2-normalised mean of those (one chosen patch: just that patch).
//
// Rules (SequenceRule):
//  - random: one patch drawn at random (the paper's rule), reproducibly from (seed, sequence id);
//  - first / middle: one fixed patch;
//  - mean:   `maxPatches` patches spread evenly over the sequence (all when it has fewer; all when
//            maxPatches is 0).
// The default (kDefaultSequenceRule) was chosen by measurement, see core/embed/README.md.

#include <cstdint>
#include <string>
#include <vector>

#include "core/util/options.h"

namespace reef {

enum class SequenceRule { Random, First, Middle, Mean };
const char* sequenceRuleName(SequenceRule r);             // "random", "first", "middle", "mean"
SequenceRule parseSequenceRule(const std::string& name);  // one of those; reef::Error otherwise

struct SequenceEmbeddingOptions {
  SequenceRule rule = SequenceRule::Mean;
  int maxPatches = 2;      // mean only: at most this many patches (0 = all)
  std::uint64_t seed = 0;  // random only

  // Each field bound once: rule (by name), max_patches, seed.
  static const OptionTable<SequenceEmbeddingOptions>& table();
  // The options' one-word name, as records and the CLI give it: "random", "first", "middle",
  // "mean-all", "mean-K"; parse() accepts these and "mean" (= mean-all), then checks the fields.
  std::string name() const;
  static SequenceEmbeddingOptions parse(const std::string& name, std::uint64_t seed = 0);
  void check() const;  // the first bad field, as an OptionError whose message starts with its key
};

// The default rule's name ("mean-2": first and last patch).
extern const char* const kDefaultSequenceRule;

// Positions (0-based, ascending, distinct) of the patches to describe in a sequence of `length`
// patches. Deterministic in (options, sequenceId, length). length must be >= 1.
std::vector<int> selectPatches(int length, std::int64_t sequenceId, const SequenceEmbeddingOptions& options);

// L2-normalises v in place (a zero vector stays zero). Returns the norm before.
double l2Normalize(float* v, std::size_t n);

// out = L2(mean_i L2(descriptors[i])), each descriptor of `dim` floats.
void aggregateSequence(const std::vector<const float*>& descriptors, std::size_t dim, float* out);

}  // namespace reef
