#pragma once
// Model blobs: everything needed to rebuild a descriptor model from bytes, with no file and no
// project around it (reference models, trained models, the dive pack).
//
//   backend "resnet18": weights = .safetensors bytes of the trunk (resnet18Spec() names), or ""
//                       for torchvision's random initialisation from params["random_seed"].
//   backend "classic":  weights = "" for the plain classic-v1 descriptors, or .safetensors bytes
//                       of a classic head (core/embed/classic_head.h: the standardised per-cell MLP
//                       that core/train builds, or round 1's linear "projection" [Cout, 48] + "bias"),
//                       applied to every 32x32 cell's 48 classic values, giving Cout channels per cell.
//
// Serialised form (serializeModelBlob / parseModelBlob):
//   "REEFMDL1" | u64 LE header length | header JSON {"name","backend","params"} |
//   u64 LE weights length | weights bytes
// parseModelBlob refuses anything else (wrong magic, lengths beyond the data, trailing bytes, bad
// JSON, unknown backend, weights that are not valid safetensors for the backend) with a reef::Error
// naming `what`; it is a fuzz target.
//
// LibTorch stays out of this header and its .cpp (the resnet18 backend is behind its own pimpl).

#include <memory>
#include <string>

#include "core/embed/classic_head.h"
#include "core/embed/descriptor.h"
#include "core/embed/weights.h"
#include "core/util/json.h"

namespace reef {

struct ModelBlob {
  std::string name;     // the model's name ("classic-v1", "resnet18-random-seed0", "weak-3", ...)
  std::string backend;  // "resnet18" or "classic"
  Json params = Json::object();  // what made it; resnet18 random: "random_seed"
  std::string weights;  // .safetensors bytes, "" as described above
};

// Builds the backend a blob describes. From `runtime` only threads, batchSize, mode and precision are used.
// Throws reef::Error (naming the model) for an unknown backend, weights that fail the trunk check
// (names, shapes, finite values), or a projection of the wrong shape.
std::unique_ptr<DescriptorBackend> createBackendFromBlob(const ModelBlob& blob, const BackendOptions& runtime);

// The blob of what createBackend(options) would run: classic -> plain classic; resnet18 -> the
// weights file read (any supported format) and re-encoded as safetensors of the trunk, or random
// init (weights "random", or "" when the default file does not exist) with options.randomSeed.
ModelBlob blobFromBackendOptions(const BackendOptions& options);

// The blob of a trunk held in memory (e.g. trained weights); `params` is stored as given.
ModelBlob blobFromResNet18Weights(const std::string& name, const StateDict& trunk, const Json& params);

std::string serializeModelBlob(const ModelBlob& blob);
ModelBlob parseModelBlob(const std::string& bytes, const std::string& what = "model blob");

// The classic backend followed by a learned per-cell head (what a classic model trains).
class ProjectedClassicBackend : public DescriptorBackend {
 public:
  ProjectedClassicBackend(ClassicHead head, int threads, std::string name);
  std::string backendName() const override { return "classic"; }
  std::string modelName() const override { return m_name; }
  Json params() const override;
  int channels() const override { return m_out; }
  double centreSigma() const override { return m_head.centreSigma; }
  DescriptorBatch describe(const std::vector<cv::Mat>& images) override;

 private:
  ClassicHead m_head;
  int m_out;
  int m_threads;
  std::string m_name, m_sha;
};


}  // namespace reef
