#include "core/project/model_service.h"

#include <sstream>

#include "core/embed/resnet18.h"
#include "core/store/database.h"
#include "core/util/error.h"
#include "core/util/options.h"
#include "core/util/fileio.h"
#include "core/util/json.h"

namespace reef {

namespace {

std::string modelList(Database& db) {
  std::ostringstream out;
  auto& s = db.prepare("SELECT name, backend FROM models ORDER BY id");
  int n = 0;
  while (s.step()) out << (n++ ? ", " : "") << s.text(0) << " (" << s.text(1) << ")";
  s.reset();
  return n ? out.str() : std::string("none (run 'reefsearch embed' first)");
}

}  // namespace

std::int64_t resolveModel(Database& db, const std::string& nameOrEmpty) {
  if (nameOrEmpty.empty()) {
    const std::int64_t id =
        db.queryInt("SELECT model_id FROM clusterings WHERE is_current = 1 AND model_id IS NOT NULL ORDER BY id DESC LIMIT 1");
    REEF_CHECK(id != 0, db.path(), ": no current clustering with a model to take the model from; name one (models: ",
               modelList(db), ")");
    return id;
  }
  const std::int64_t id = db.queryInt("SELECT id FROM models WHERE name = ?1", nameOrEmpty);
  REEF_CHECK(id != 0, db.path(), ": no model named '", nameOrEmpty, "'; the project's models: ", modelList(db));
  return id;
}

ModelBlob loadModelBlob(Database& db, std::int64_t modelId) {
  auto& s = db.prepare("SELECT name, backend, params, weights, weights IS NULL FROM models WHERE id = ?");
  s.bind(1, modelId);
  REEF_CHECK(s.step(), db.path(), ": no model with id ", modelId, "; the project's models: ", modelList(db));
  ModelBlob b;
  b.name = s.text(0);
  b.backend = s.text(1);
  const std::string params = s.text(2);
  const bool noWeights = s.int64(4) != 0;
  std::vector<unsigned char> w = noWeights ? std::vector<unsigned char>{} : s.blob(3);
  s.reset();
  const std::string what = "model '" + b.name + "'";
  b.params = Json::parse(params, what + " params");
  REEF_CHECK(b.params.isObject(), what, ": params are not a JSON object");
  REEF_CHECK(b.backend == "classic" || b.backend == "resnet18", what, ": backend '", b.backend,
             "' cannot be rebuilt (only classic and resnet18 models can; '", b.backend,
             "' models hold stored embeddings only)");
  if (!noWeights) {
    b.weights.assign(w.begin(), w.end());
    REEF_CHECK(!b.weights.empty(), what, ": models.weights is an empty blob");
    // Validate now so that a damaged row is reported as the model's, not later as a backend error.
    b = parseModelBlob(serializeModelBlob(b), what);
    return b;
  }
  if (b.backend == "classic") {
    REEF_CHECK(!b.params.has("head"), what, ": a classic head model without its weights in the project");
    return b;
  }
  const Json* weights = b.params.find("weights");
  const std::string source = weights && weights->isString() ? weights->asString() : "random";
  if (source == "random") {
    const Json* seed = b.params.find("random_seed");
    REEF_CHECK(seed, what, ": random-init resnet18 model without params.random_seed");
    seed->asInt(what + " random_seed");
    return b;
  }
  if (!pathExists(source))
    throw OptionError::relation({what + " was made with the weights file " + source +
                                     ", which is missing; put the file back (or give ",
                                 "weights", " to embed anew)"});
  WeightFile f = readWeightFile(source);
  checkResNet18Weights(f.tensors, source);
  const std::string sha = resnet18WeightsSha256(f.tensors);
  const Json* expect = b.params.find("weights_sha256");
  REEF_CHECK(expect && expect->isString(), what, ": params record no weights_sha256 to check ", source, " against");
  REEF_CHECK(expect->asString() == sha, what, ": the weights file ", source, " has changed (trunk sha256 ",
             sha.substr(0, 16), "..., the model was made with ", expect->asString().substr(0, 16),
             "...); these are not the model's weights");
  ModelBlob r = blobFromResNet18Weights(b.name, f.tensors, b.params);
  return r;
}

std::unique_ptr<DescriptorBackend> openModelBackend(Database& db, std::int64_t modelId, const BackendOptions& runtime) {
  return createBackendFromBlob(loadModelBlob(db, modelId), runtime);
}

}  // namespace reef
