#include "core/embed/image_input.h"
#include "core/project/embed_service.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <chrono>
#include <cmath>
#include <cstring>

#include "core/util/json.h"
#include "core/project/project.h"
#include "core/store/database.h"
#include "core/util/error.h"
#include "core/util/options.h"
#include "core/util/job.h"

namespace reef {

const OptionTable<EmbedOptions>& EmbedOptions::table() {
  using O = EmbedOptions;
  static const OptionTable<O> t =
      OptionTable<O>()
          .custom(
              "backend", "the descriptor backend's options (BackendOptions' table)",
              [](const O& o) { return o.backend.toJson(); },
              [](O& o, const Json& j) { o.backend = BackendOptions::table().fromJson(j, o.backend); }, nullptr)
          .text("rule", &O::rule,
                "sequence embedding: mean-K (mean of K patches spread over the sequence), mean-all, random (one random "
                "patch, the paper's rule), first or middle")
          .metavar("R")
          .also([](const O& o) -> std::string {
            try {
              SequenceEmbeddingOptions::parse(o.rule, o.ruleSeed);
              return "";
            } catch (const std::exception& e) {
              return std::string("must be a known rule: ") + e.what();
            }
          })
          .uint64("rule_seed", &O::ruleSeed, "seed of the random rule")
          .cliFlag("")  // the CLI uses --seed for both
          .integer("input_size", &O::inputSize, "patch input size in pixels (patches are resized when they differ)",
                   kCellSize, 1024, kCellSize)
          .cliFlag("size")
          .integer("commit_every", &O::commitEvery, "sequences per transaction", 1, kOptionUnbounded)
          .cliFlag("");
  return t;
}

void EmbedOptions::check() const {
  backend.check();
  table().check(*this);
}

Json EmbedOptions::toJson() const { return table().toJson(*this); }

Json EmbedReport::toJson() const {
  Json j = Json::object()
               .set("model_id", modelId)
               .set("model", modelName)
               .set("model_created", modelCreated)
               .set("sequences", sequences)
               .set("embedded", embedded)
               .set("skipped", skipped)
               .set("patches", patches)
               .set("dim", dim)
               .set("seconds", seconds)
               .set("patches_per_second", seconds > 0 ? static_cast<double>(patches) / seconds : 0.0);
  if (!warning.empty()) j.set("warning", warning);
  return j;
}

namespace {

// What identifies a model's numbers: the backend and its weights (not the file that carried them).
std::string modelKey(const DescriptorBackend& backend) {
  Json p = backend.params();
  std::string text = p.dump();
  Json v = Json::parse(text, "backend params");
  // bf16 embeddings are another model than the fp32 ones of the same weights (core/embed/descriptor.h).
  const Json* precision = v.find("precision");
  const std::string suffix = precision ? ":" + precision->asString("precision") : std::string();
  if (const Json* sha = v.find("weights_sha256"))
    return backend.backendName() + ":" + sha->asString("weights_sha256") + suffix;
  if (const Json* ver = v.find("version")) return backend.backendName() + ":" + ver->asString("version");
  return backend.backendName() + ":" + backend.modelName();
}

std::string ruleName(const EmbedOptions& o) { return SequenceEmbeddingOptions::parse(o.rule, o.ruleSeed).name(); }

cv::Mat decodePatch(Database& db, std::int64_t patchId, std::int64_t sequenceId, std::int64_t ord, int inputSize) {
  auto& s = db.prepare("SELECT encoding, image FROM patches WHERE id = ?");
  s.bind(1, patchId);
  REEF_CHECK(s.step(), "patch ", patchId, " vanished while embedding");
  const std::string encoding = s.text(0);
  std::vector<unsigned char> blob = s.blob(1);
  s.reset();
  const cv::Mat img = decodeImage(blob.data(), blob.size());
  REEF_CHECK(!img.empty(), "sequence ", sequenceId, ", patch ", ord, " (patch id ", patchId, "): the stored ", encoding,
             " image does not decode (", blob.size(), " bytes); nothing of the batch in progress was stored");
  return resizeForDescriptor(img, cv::Size(inputSize, inputSize));
}

}  // namespace

std::int64_t ensureEmbeddingModel(Database& db, const DescriptorBackend& backend, const EmbedOptions& options,
                                  bool* created) {
  const std::string key = modelKey(backend);
  const std::string rule = ruleName(options);
  if (created) *created = false;
  {
    auto& s = db.prepare("SELECT id, name, params FROM models WHERE backend = ? ORDER BY id");
    s.bind(1, backend.backendName());
    std::int64_t found = 0;
    std::string name, params;
    while (s.step()) {
      std::string text = s.text(2);
      try {
        Json p = Json::parse(text, "models.params");
        const Json* k = p.find("key");
        if (k && k->isString() && k->asString("key") == key) {
          found = s.int64(0);
          name = s.text(1);
          params = text;
          break;
        }
      } catch (const Error&) {
        // A row written by another tool with params we cannot read: not ours.
      }
    }
    s.reset();
    if (found) {
      Json p = Json::parse(params, "models.params");
      const Json* r = p.find("sequence_rule");
      const Json* in = p.find("input_size");
      if (r && r->isString())
        if (r->asString("rule") != rule)
          throw OptionError::relation({"model '" + name + "' embeds sequences with rule '" + r->asString("rule") +
                                           "', not '" + rule + "'; use ",
                                       "rule", " " + r->asString("rule") + " (one rule per model)"});
      if (in && in->isNumber())
        REEF_CHECK(in->asInt("input_size") == options.inputSize, "model '", name, "' embeds ", in->asInt("input_size"),
                   "-pixel patches, not ", options.inputSize);
      return found;
    }
  }
  const int grid = options.inputSize / kCellSize;
  Json params = backend.params();
  params.set("key", key)
      .set("purpose", "sequence embeddings for clustering")
      .set("input_size", options.inputSize)
      .set("descriptor_shape", Json::array().push(backend.channels()).push(grid).push(grid))
      .set("embedding_dim", static_cast<std::int64_t>(backend.channels()) * grid * grid)
      .set("flatten", "CHW")
      .set("sequence_rule", rule)
      .set("sequence_normalisation", "each patch descriptor flattened and L2-normalised; mean; L2-normalised");
  std::string name = backend.modelName();
  for (int k = 2; findModel(db, name) != 0; ++k) name = backend.modelName() + "-" + std::to_string(k);
  Transaction tx(db);
  auto& ins = db.prepare("INSERT INTO models(name, backend, params) VALUES (?, ?, ?)");
  ins.bind(1, name).bind(2, backend.backendName()).bind(3, params.dump()).run();
  std::int64_t id = db.lastInsertId();
  tx.commit();
  if (created) *created = true;
  return id;
}

EmbedReport embedSequences(Project& project, DescriptorBackend& backend, const EmbedOptions& options, JobContext& ctx) {
  options.check();
  const auto t0 = std::chrono::steady_clock::now();
  Database& db = project.db();
  EmbedReport r;
  r.warning = backend.warning();
  r.modelId = ensureEmbeddingModel(db, backend, options, &r.modelCreated);
  {
    auto& s = db.prepare("SELECT name FROM models WHERE id = ?");
    s.bind(1, r.modelId);
    if (s.step()) r.modelName = s.text(0);
    s.reset();
  }
  const SequenceEmbeddingOptions rule = SequenceEmbeddingOptions::parse(options.rule, options.ruleSeed);
  const int grid = options.inputSize / kCellSize;
  const std::size_t dim = static_cast<std::size_t>(backend.channels()) * grid * grid;
  r.dim = static_cast<std::int64_t>(dim);
  r.sequences = db.queryInt("SELECT count(*) FROM sequences");

  std::vector<std::int64_t> todo;
  {
    auto& s = db.prepare(
        "SELECT s.id FROM sequences s WHERE NOT EXISTS "
        "(SELECT 1 FROM embeddings e WHERE e.model_id = ? AND e.sequence_id = s.id) ORDER BY s.id");
    s.bind(1, r.modelId);
    while (s.step()) todo.push_back(s.int64(0));
    s.reset();
  }
  r.skipped = r.sequences - static_cast<std::int64_t>(todo.size());
  const std::string text = "embedding " + r.modelName;
  ctx.report(0, static_cast<std::int64_t>(todo.size()), text);
  if (todo.empty()) {
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return r;
  }

  const std::size_t batchSize = static_cast<std::size_t>(std::max(1, options.backend.batchSize));
  struct Pending {
    std::int64_t sequenceId;
    int needed, have = 0;
    std::vector<double> sum;
  };
  std::int64_t done = 0;
  for (std::size_t chunk = 0; chunk < todo.size(); chunk += static_cast<std::size_t>(options.commitEvery)) {
    const std::size_t chunkEnd = std::min(todo.size(), chunk + static_cast<std::size_t>(options.commitEvery));
    std::vector<Pending> pending;
    pending.reserve(chunkEnd - chunk);
    std::vector<cv::Mat> batch;
    std::vector<std::size_t> owner;
    std::vector<float> rows;  // finished embeddings of this chunk, in `pending` order
    rows.reserve((chunkEnd - chunk) * dim);
    std::vector<std::int64_t> rowIds;
    auto finish = [&](Pending& p) {
      std::vector<float> e(dim);
      for (std::size_t i = 0; i < dim; ++i) e[i] = static_cast<float>(p.sum[i]);
      l2Normalize(e.data(), dim);
      rows.insert(rows.end(), e.begin(), e.end());
      rowIds.push_back(p.sequenceId);
      p.sum.clear();
      p.sum.shrink_to_fit();
      ++done;
    };
    auto flush = [&] {
      if (batch.empty()) return;
      DescriptorBatch d = backend.describe(batch);
      weightPatchCells(d, backend.centreSigma());  // a model's centre weighting (descriptor.h)
      REEF_CHECK(d.imageSize() == dim, "internal: descriptor size ", d.imageSize(), " != ", dim);
      for (std::size_t i = 0; i < batch.size(); ++i) {
        Pending& p = pending[owner[i]];
        const float* v = d.image(static_cast<int>(i));
        double s = 0;
        for (std::size_t k = 0; k < dim; ++k) s += double(v[k]) * v[k];
        const double inv = s > 0 ? 1.0 / std::sqrt(s) : 0.0;
        for (std::size_t k = 0; k < dim; ++k) p.sum[k] += v[k] * inv;
        if (++p.have == p.needed) finish(p);
      }
      r.patches += static_cast<std::int64_t>(batch.size());
      batch.clear();
      owner.clear();
      ctx.checkCancelled();
      ctx.report(done, static_cast<std::int64_t>(todo.size()), text);
    };
    for (std::size_t q = chunk; q < chunkEnd; ++q) {
      const std::int64_t seq = todo[q];
      std::vector<std::pair<std::int64_t, std::int64_t>> patches;  // (id, ord)
      {
        auto& s = db.prepare("SELECT id, ord FROM patches WHERE sequence_id = ? ORDER BY ord");
        s.bind(1, seq);
        while (s.step()) patches.emplace_back(s.int64(0), s.int64(1));
        s.reset();
      }
      if (patches.empty()) {
        ctx.note("sequence " + std::to_string(seq) + " has no patches; not embedded");
        continue;
      }
      std::vector<int> chosen = selectPatches(static_cast<int>(patches.size()), seq, rule);
      pending.push_back(Pending{seq, static_cast<int>(chosen.size()), 0, std::vector<double>(dim, 0.0)});
      for (int c : chosen) {
        const auto& [pid, ord] = patches[static_cast<std::size_t>(c)];
        batch.push_back(decodePatch(db, pid, seq, ord, options.inputSize));
        owner.push_back(pending.size() - 1);
        if (batch.size() >= batchSize) flush();
      }
    }
    flush();
    ctx.checkCancelled();
    Transaction tx(db);
    auto& ins = db.prepare(
        "INSERT INTO embeddings(sequence_id, model_id, rows, cols, data) VALUES (?, ?, 1, ?, ?) "
        "ON CONFLICT(model_id, sequence_id) DO NOTHING");
    for (std::size_t i = 0; i < rowIds.size(); ++i) {
      ins.bind(1, rowIds[i]).bind(2, r.modelId).bind(3, static_cast<std::int64_t>(dim));
      ins.bindBlob(4, rows.data() + i * dim, dim * sizeof(float));
      ins.run();
    }
    tx.commit();
    r.embedded += static_cast<std::int64_t>(rowIds.size());
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ctx.report(done, static_cast<std::int64_t>(todo.size()), text);
  return r;
}

EmbedReport embedSequences(Project& project, const EmbedOptions& options, JobContext& ctx) {
  options.check();
  auto backend = createBackend(options.backend, &ctx);
  return embedSequences(project, *backend, options, ctx);
}

}  // namespace reef
