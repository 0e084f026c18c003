#include "core/project/train_service.h"

#include <chrono>

#include "core/embed/descriptor.h"
#include "core/embed/model_blob.h"
#include "core/project/cluster_service.h"
#include "core/project/embed_service.h"
#include "core/project/model_service.h"
#include "core/project/project.h"
#include "core/store/database.h"
#include "core/train/train_data.h"
#include "core/train/triplet_net.h"
#include "core/util/error.h"
#include "core/util/options.h"
#include "core/util/fileio.h"
#include "core/util/job.h"

namespace reef {

namespace {

// The project's train_runs and models tables as the run's store; every call is one transaction.
class ProjectTrainStore final : public TrainStore {
 public:
  explicit ProjectTrainStore(Database& db) : m_db(db) {}
  std::string where() const override { return m_db.path(); }

  void discardUnfinished(const std::string& key) override {
    Transaction tx(m_db);
    m_db.prepare("DELETE FROM train_runs WHERE key = ? AND state = 'unfinished'").bind(1, key).run();
    tx.commit();
  }

  bool loadUnfinished(const std::string& key, TrainCheckpoint* out) override {
    auto& s = m_db.prepare(
        "SELECT id, epoch, weights, optimizer, best_epoch, best_weights, curve, params FROM train_runs WHERE key = ? AND "
        "state = 'unfinished' ORDER BY id DESC LIMIT 1");
    s.bind(1, key);
    if (!s.step()) {
      s.reset();
      return false;
    }
    auto text = [](const std::vector<unsigned char>& b) { return std::string(b.begin(), b.end()); };
    out->runId = s.int64(0);
    out->epoch = static_cast<int>(s.int64(1));
    out->weights = text(s.blob(2));
    out->optimizer = text(s.blob(3));
    out->bestEpoch = static_cast<int>(s.int64(4));
    out->best = text(s.blob(5));
    out->curve = Json::parse(s.text(6), "train_runs.curve");
    const Json params = Json::parse(s.text(7), "train_runs.params");
    s.reset();
    out->before = params["before"];
    return true;
  }

  std::int64_t begin(const std::string& key, const Json& params, const TrainCheckpoint& c) override {
    Transaction tx(m_db);
    auto& ins = m_db.prepare(
        "INSERT INTO train_runs(key, state, params, epoch, weights, optimizer, best_epoch, best_weights, curve) VALUES "
        "(?, 'unfinished', ?, ?, ?, ?, ?, ?, ?)");
    ins.bind(1, key).bind(2, params.dump()).bind(3, c.epoch).bindBlob(4, c.weights.data(), c.weights.size());
    ins.bindBlob(5, c.optimizer.data(), c.optimizer.size()).bind(6, c.bestEpoch);
    ins.bindBlob(7, c.best.data(), c.best.size()).bind(8, c.curve.dump()).run();
    const std::int64_t id = m_db.lastInsertId();
    tx.commit();
    return id;
  }

  void checkpoint(const TrainCheckpoint& c) override {
    Transaction tx(m_db);
    auto& up = m_db.prepare(
        "UPDATE train_runs SET epoch = ?, weights = ?, optimizer = ?, best_epoch = ?, best_weights = ?, curve = ?, "
        "updated_at = strftime('%Y-%m-%dT%H:%M:%SZ', 'now') WHERE id = ?");
    up.bind(1, c.epoch).bindBlob(2, c.weights.data(), c.weights.size()).bindBlob(3, c.optimizer.data(), c.optimizer.size());
    up.bind(4, c.bestEpoch).bindBlob(5, c.best.data(), c.best.size()).bind(6, c.curve.dump()).bind(7, c.runId).run();
    tx.commit();
  }

  bool modelExists(const std::string& name) override { return findModel(m_db, name) != 0; }

  std::int64_t storeModel(std::int64_t runId, const ModelBlob& blob, std::int64_t parentId, const Json& params) override {
    Transaction tx(m_db);
    auto& ins = m_db.prepare("INSERT INTO models(name, backend, parent_id, weights, params) VALUES (?, ?, ?, ?, ?)");
    ins.bind(1, blob.name).bind(2, blob.backend);
    if (parentId)
      ins.bind(3, parentId);
    else
      ins.bindNull(3);
    ins.bindBlob(4, blob.weights.data(), blob.weights.size()).bind(5, params.dump()).run();
    const std::int64_t modelId = m_db.lastInsertId();
    auto& up = m_db.prepare(
        "UPDATE train_runs SET state = 'done', model_id = ?, updated_at = strftime('%Y-%m-%dT%H:%M:%SZ', 'now') WHERE id = ?");
    up.bind(1, modelId).bind(2, runId).run();
    tx.commit();
    return modelId;
  }

 private:
  Database& m_db;
};

// The start named by the options: a model of the project (--from), else the backend's own (the
// classic descriptor, or resnet18 with --weights / random init), a row when the project has it.
TrainStart resolveStart(Database& db, const TrainOptions& o) {
  ModelBlob blob;
  std::int64_t modelId = 0;
  if (!o.from.empty()) {
    modelId = resolveModel(db, o.from);
    blob = loadModelBlob(db, modelId);
  } else {
    BackendOptions b;
    b.backend = o.trainable == "head" ? "classic" : "resnet18";
    b.weights = o.weights;
    b.randomSeed = o.seed;
    blob = blobFromBackendOptions(b);
    modelId = findModel(db, blob.name);
  }
  return prepareStart(std::move(blob), modelId, o);
}

}  // namespace

std::string resolveTrainable(Database& db, const TrainOptions& o) {
  if (!o.trainable.empty()) return o.trainable;
  if (!o.from.empty()) return loadModelBlob(db, resolveModel(db, o.from)).backend == "classic" ? "head" : "last";
  if (!o.weights.empty()) return "last";  // a weight file, or "random"
  return pathExists(defaultWeightsPath()) ? "last" : "head";
}

TrainOptions preflightTraining(Project& project, const TrainOptions& options) {
  options.check();
  REEF_CHECK(trainingAvailable(), "training needs LibTorch: this build has none (install libtorch-dev and configure "
             "with -DREEF_WITH_TORCH=ON)");
  TrainOptions o = options;
  o.trainable = resolveTrainable(project.db(), options);
  o = withTrainDefaults(o);
  if (!o.name.empty() && findModel(project.db(), o.name) != 0)
    throw OptionError::relation(
        {project.db().path() + ": a model named '" + o.name + "' exists already; choose another ", "name"});
  return o;
}

TrainReport trainModel(Project& project, const TrainOptions& options, JobContext& ctx) {
  const auto t0 = std::chrono::steady_clock::now();
  const TrainOptions o = preflightTraining(project, options);
  Database& db = project.db();
  // Everything that can be refused is checked before any work.
  const TrainStart start = resolveStart(db, o);
  const TrainData data = loadTrainData(db, o.mode, o.valFraction);
  ProjectTrainStore store(db);
  TrainReport r = runTraining(o, start, data, store, ctx);
  if (o.reembed) {
    BackendOptions runtime;
    runtime.threads = o.threads;
    auto backend = openModelBackend(db, r.modelId, runtime);
    EmbedOptions eo;
    eo.inputSize = o.inputSize;
    eo.backend.threads = o.threads;
    EmbedReport er = embedSequences(project, *backend, eo, ctx);
    ClusterOptions co;
    co.model = r.modelName;
    co.threads = o.threads;
    ClusterReport cr = clusterProject(project, co, ctx);
    r.reembed = Json::object().set("embed", er.toJson()).set("cluster", cr.toJson());
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace reef
