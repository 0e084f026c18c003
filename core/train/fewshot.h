#pragma once
// Few-shot retrieval accuracy by nearest class mean, the evaluation `reefsearch train` reports
// before and after training: in each episode, `shots` random items of every class are the support,
// their mean embedding (L2-normalised) the class prototype, and every other item is classified by
// the prototype with the highest cosine similarity. Accuracy is the fraction of queries right,
// pooled over episodes. Classes with fewer than shots + 1 items take no part (they would leave no
// query). Deterministic for a seed. LibTorch-free.

#include <cstdint>
#include <string>
#include <vector>

#include "core/util/json.h"

namespace reef {

struct FewShotResult {
  int shots = 0;
  int classes = 0;          // classes that took part
  std::int64_t queries = 0; // pooled over episodes
  double accuracy = 0;      // NaN-free: 0 when there was no query
  Json toJson() const;
};

// `embeddings`: n x dim row-major, each row L2-normalised; `labels`: n class labels.
FewShotResult fewShotAccuracy(const std::vector<float>& embeddings, int dim, const std::vector<std::int64_t>& labels,
                              int shots, int episodes, std::uint64_t seed);

// Labelled images from an ImageFolder tree: DIR/<class>/<image> (.png, .jpg, .jpeg, .bmp, .tif),
// classes and files in name order. Throws reef::Error naming the folder when it has no class folder
// with an image, or an image does not decode.
struct LabelledImages {
  std::vector<std::string> classNames;
  std::vector<std::string> paths;
  std::vector<std::int64_t> labels;  // index into classNames
};
LabelledImages listImageFolder(const std::string& dir, int maxPerClass = 0);

}  // namespace reef
