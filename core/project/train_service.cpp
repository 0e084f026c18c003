#include "core/project/train_service.h"

#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <ctime>
#include <vector>

#include "core/embed/descriptor.h"
#include "core/embed/model_blob.h"
#include "core/project/cluster_service.h"
#include "core/project/embed_service.h"
#include "core/project/import.h"  // canonicalSourcePath: one name for the project file in the lease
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

// One training at a time per project: while a run trains, meta 'training' holds its process's
// pid, host, project path and start time, with the boot id and the process's start in clock ticks
// (so a pid the kernel gave to another process since is not taken for the holder). A lease of this
// process, of a process that is gone (killed, crashed, a zombie, before a reboot), of another host or
// of another path (a copy of the project) does not hold.
std::string hostName() {
  char h[256] = {0};
  return ::gethostname(h, sizeof h - 1) == 0 ? std::string(h) : std::string();
}

// A process's identity beyond its pid, which the kernel reuses: its state and start time (fields 3
// and 22 of /proc/PID/stat, after the parenthesised name) and this boot's id. "" where unreadable.
struct ProcessStart {
  char state = 0;
  std::string start;
};
ProcessStart processStart(pid_t pid) {
  ProcessStart r;
  std::string stat;
  try {
    stat = readFile("/proc/" + std::to_string(pid) + "/stat");
  } catch (const Error&) {
    return r;
  }
  const std::size_t close = stat.rfind(')');
  if (close == std::string::npos) return r;
  std::vector<std::string> fields;
  std::string f;
  for (std::size_t i = close + 2; i <= stat.size(); ++i) {
    if (i == stat.size() || stat[i] == ' ') {
      fields.push_back(f);
      f.clear();
    } else {
      f += stat[i];
    }
  }
  if (fields.size() > 19 && !fields[0].empty()) {  // fields[0] is field 3, fields[19] field 22
    r.state = fields[0][0];
    r.start = fields[19];
  }
  return r;
}
std::string bootId() {
  try {
    std::string b = readFile("/proc/sys/kernel/random/boot_id");
    while (!b.empty() && (b.back() == '\n' || b.back() == ' ')) b.pop_back();
    return b;
  } catch (const Error&) {
    return std::string();
  }
}

Json readLease(Database& db) {
  auto& q = db.prepare("SELECT value FROM meta WHERE key = 'training'");
  const std::string v = q.step() ? q.text(0) : std::string();
  q.reset();
  if (v.empty()) return Json();
  try {
    return Json::parse(v, "meta.training");
  } catch (const Error&) {
    return Json();  // unreadable: it holds nothing
  }
}

// The refusal while another live process trains this project ("" when none does).
std::string heldElsewhere(Database& db) {
  const Json j = readLease(db);
  const Json* pid = j.find("pid");
  const Json* host = j.find("host");
  const Json* path = j.find("path");
  const Json* since = j.find("since");
  if (!pid || !pid->isIntegral() || !host || !host->isString() || !path || !path->isString()) return std::string();
  const auto p = static_cast<pid_t>(pid->asInt());
  if (p <= 0 || p == ::getpid() || host->asString() != hostName() || path->asString() != canonicalSourcePath(db.path()))
    return std::string();
  if (::kill(p, 0) != 0 && errno == ESRCH) return std::string();  // gone
  // Alive, but is it the holder? Not after a reboot, not a zombie, not another process that got its pid.
  const Json* boot = j.find("boot");
  const Json* start = j.find("start");
  const std::string thisBoot = bootId();
  if (boot && boot->isString() && !thisBoot.empty() && boot->asString() != thisBoot) return std::string();
  const ProcessStart now = processStart(p);
  if (now.state == 'Z' || now.state == 'X') return std::string();
  if (start && start->isString() && !now.start.empty() && start->asString() != now.start) return std::string();
  return db.path() + ": another process (pid " + std::to_string(p) + ") is training this project" +
         (since && since->isString() ? " since " + since->asString() : std::string()) +
         "; wait for it to finish or stop it (its last checkpoint stays in the project, and the same "
         "options resume it)";
}

class TrainingLease {
 public:
  explicit TrainingLease(Database& db) : m_db(db) {
    Transaction tx(m_db);  // BEGIN IMMEDIATE: the check and the claim are one step
    const std::string held = heldElsewhere(m_db);
    REEF_CHECK(held.empty(), held);
    char since[32] = {0};
    const std::time_t now = std::time(nullptr);
    std::tm utc{};
    gmtime_r(&now, &utc);
    std::strftime(since, sizeof since, "%Y-%m-%dT%H:%M:%SZ", &utc);
    m_value = Json::object()
                  .set("pid", static_cast<std::int64_t>(::getpid()))
                  .set("host", hostName())
                  .set("path", canonicalSourcePath(m_db.path()))
                  .set("since", std::string(since))
                  .set("boot", bootId())
                  .set("start", processStart(::getpid()).start)
                  .dump();
    m_db.prepare("INSERT INTO meta(key, value) VALUES ('training', ?) ON CONFLICT(key) DO UPDATE SET value = excluded.value")
        .bind(1, m_value)
        .run();
    tx.commit();
  }
  ~TrainingLease() {
    for (int attempt = 0; attempt < 3; ++attempt) {
      try {
        m_db.prepare("DELETE FROM meta WHERE key = 'training' AND value = ?").bind(1, m_value).run();
        return;
      } catch (...) {
        // Busy or failing: try again; a lease left behind holds nothing once this process is gone,
        // and this process's next training takes it over.
      }
    }
  }
  TrainingLease(const TrainingLease&) = delete;
  TrainingLease& operator=(const TrainingLease&) = delete;

 private:
  Database& m_db;
  std::string m_value;
};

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
  std::string why;
  REEF_CHECK(trainingAvailable(&why), "training needs LibTorch: ", why);
  TrainOptions o = options;
  o.trainable = resolveTrainable(project.db(), options);
  o = withTrainDefaults(o);
  const std::string held = heldElsewhere(project.db());
  REEF_CHECK(held.empty(), held);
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
  const TrainingLease lease(db);  // refuses while another process trains this project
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
