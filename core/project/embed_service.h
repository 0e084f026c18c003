#pragma once
// Embedding the project's patch sequences for clustering: one L2-normalised vector per sequence per
// model, stored in the embeddings table (float32 blob, rows = 1, cols = C * 4 * 4 for 128 input)
// together with a models row that says what produced them.
//
// A model row exists per (backend, weights): resnet18 weights are identified by the SHA-256 of their
// trunk tensors (the same weights as .pth or .safetensors are one model), the classic backend by
// its version. Its name is the backend's modelName() ("resnet18-imagenet" for torchvision's
// official file, "resnet18-random-seed0", "resnet18-<hash>", "classic-v1"); its params JSON records
// the backend, weights file and sha256s, input size and normalisation, and the sequence-embedding
// rule. A model's embeddings all use one rule and input size: asking for another is refused.
// Weights are not copied into the project (models.weights stays NULL for these reference models).
//
// Resumable: sequences that already have an embedding for the model are skipped; the others are
// computed in chunks of `commitEvery` sequences and each chunk is written in one short transaction
// (computing happens outside it, so the GUI can keep editing). Cancel or failure keeps the chunks
// already written and nothing of the one in progress.

#include <cstdint>
#include <string>
#include <vector>

#include "core/embed/descriptor.h"
#include "core/embed/sequence_embedding.h"
#include "core/util/json.h"

namespace reef {

class Database;
class JobContext;
class Project;

struct EmbedOptions {
  BackendOptions backend;                   // which backend (default classic: no download)
  std::string rule = kDefaultSequenceRule;  // sequence-embedding rule, see sequence_embedding.h
  std::uint64_t ruleSeed = 0;               // for the "random" rule
  int inputSize = 128;                      // patches are resized to this (multiple of 32) when they differ
  int commitEvery = 256;                    // sequences per transaction, >= 1

  // Each field bound once (core/util/options.h); `backend` is stored as BackendOptions' record.
  static const OptionTable<EmbedOptions>& table();
  void check() const;  // backend's fields, then these: an OptionError whose message starts with the key
  Json toJson() const;
};

struct EmbedReport {
  std::int64_t modelId = 0;
  std::string modelName;
  bool modelCreated = false;
  std::int64_t sequences = 0;  // in the project
  std::int64_t embedded = 0;   // newly embedded by this run
  std::int64_t skipped = 0;    // already had an embedding for the model
  std::int64_t patches = 0;    // patch images described
  std::int64_t dim = 0;        // embedding length
  double seconds = 0;
  std::string warning;         // the backend's warning (random weights), if any
  Json toJson() const;
};

// Embeds every sequence of `project` that lacks an embedding for `backend`'s model. Progress:
// ctx.report(sequences done, sequences to do, "embedding <model>"); cancellation is checked after
// every forward batch. Throws reef::Error for a patch image that does not decode (naming sequence,
// patch and ord) or a rule/input-size conflict with the model's earlier embeddings.
EmbedReport embedSequences(Project& project, DescriptorBackend& backend, const EmbedOptions& options, JobContext& ctx);
// The same with a backend made from options.backend (createBackend; its warning goes to ctx.note).
EmbedReport embedSequences(Project& project, const EmbedOptions& options, JobContext& ctx);

// Finds or creates the models row for a backend with these options; returns its id. Throws
// reef::Error when the model exists with another rule or input size. *created tells which.
std::int64_t ensureEmbeddingModel(Database& db, const DescriptorBackend& backend, const EmbedOptions& options,
                                  bool* created = nullptr);

// Embeddings of a model, ordered by sequence id (for clustering), or of the given sequences only
// (in their order; sequences without one are left out). Throws reef::Error for a damaged blob,
// lengths that disagree, or a NaN/infinite value, naming the sequence.
struct EmbeddingMatrix {
  std::int64_t modelId = 0;
  std::int64_t cols = 0;
  std::vector<std::int64_t> sequenceIds;
  std::vector<float> data;  // sequenceIds.size() x cols, row-major
};
EmbeddingMatrix loadEmbeddings(Database& db, std::int64_t modelId, const std::vector<std::int64_t>* only = nullptr);
// A model's id by name; 0 when there is none.
std::int64_t findModel(Database& db, const std::string& name);

}  // namespace reef
