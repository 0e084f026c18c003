#include "core/project/queries.h"

#include "core/project/project.h"
#include "core/store/database.h"

namespace reef {

namespace {
SourceRow sourceRow(Statement& q) {
  SourceRow r;
  r.id = q.int64(0);
  r.path = q.text(1);
  r.kind = q.text(2);
  r.width = q.int64(3);
  r.height = q.int64(4);
  r.fps = q.real(5);
  r.frameCount = q.int64(6);
  r.framesRead = q.int64(7);
  r.sequences = q.int64(8);
  r.import = q.isNull(9) ? std::string() : q.text(9);
  return r;
}
constexpr const char* kSourceColumns =
    "SELECT s.id, s.path, s.kind, s.width, s.height, s.fps, s.frame_count, s.frames_read, "
    "(SELECT count(*) FROM sequences q WHERE q.source_id = s.id), json_extract(s.params, '$.import') FROM sources s ";

TrainRunRow trainRunRow(Statement& q) {
  TrainRunRow r;
  r.id = q.int64(0);
  r.epoch = static_cast<int>(q.int64(1));
  r.bestEpoch = static_cast<int>(q.int64(2));
  r.params = Json::parse(q.text(3), "train_runs.params");
  r.curve = Json::parse(q.text(4), "train_runs.curve");
  return r;
}
constexpr const char* kRunColumns = "SELECT id, epoch, best_epoch, params, curve FROM train_runs ";
}  // namespace

std::vector<SourceRow> listSources(Project& project) {
  std::vector<SourceRow> out;
  auto& q = project.db().prepare(std::string(kSourceColumns) + "ORDER BY s.id");
  while (q.step()) out.push_back(sourceRow(q));
  q.reset();
  return out;
}

bool findSource(Project& project, std::int64_t id, SourceRow* out) {
  auto& q = project.db().prepare(std::string(kSourceColumns) + "WHERE s.id = ?");
  q.bind(1, id);
  const bool found = q.step();
  if (found) *out = sourceRow(q);
  q.reset();
  return found;
}

std::int64_t sequenceLength(Project& project, std::int64_t sequenceId) {
  return project.db().queryInt("SELECT length FROM sequences WHERE id = ?", sequenceId);
}

std::int64_t firstPatchOfSequence(Project& project, std::int64_t sequenceId) {
  return project.db().queryInt("SELECT id FROM patches WHERE sequence_id = ? ORDER BY ord LIMIT 1", sequenceId);
}

std::vector<unsigned char> patchImage(Project& project, std::int64_t patchId) {
  auto& q = project.db().prepare("SELECT image FROM patches WHERE id = ?");
  q.bind(1, patchId);
  std::vector<unsigned char> bytes;
  if (q.step()) bytes = q.blob(0);
  q.reset();
  return bytes;
}

ClusteringInput clusteringInput(Project& project) {
  ClusteringInput c;
  Database& db = project.db();
  c.modelId = db.queryInt("SELECT model_id FROM embeddings GROUP BY model_id ORDER BY max(rowid) DESC LIMIT 1");
  if (c.modelId == 0) return c;
  c.sequences = db.queryInt("SELECT count(DISTINCT sequence_id) FROM embeddings WHERE model_id = ?", c.modelId);
  auto& q = db.prepare("SELECT name FROM models WHERE id = ?");
  q.bind(1, c.modelId);
  if (q.step()) c.model = q.text(0);
  q.reset();
  return c;
}

std::int64_t currentClusteringId(Project& project) {
  return project.db().queryInt("SELECT coalesce((SELECT id FROM clusterings WHERE is_current = 1), 0)");
}

std::map<std::int64_t, std::vector<std::int64_t>> firstPatchesByCluster(Project& project, std::int64_t clusteringId) {
  std::map<std::int64_t, std::vector<std::int64_t>> out;
  auto& q = project.db().prepare(
      "SELECT m.cluster_id, p.id FROM cluster_members m JOIN patches p ON p.sequence_id = m.sequence_id AND p.ord = 0 "
      "WHERE m.clustering_id = ? ORDER BY m.cluster_id, m.sequence_id");
  q.bind(1, clusteringId);
  while (q.step()) out[q.int64(0)].push_back(q.int64(1));
  q.reset();
  return out;
}

std::vector<std::int64_t> representativePatches(Project& project, std::int64_t clusterId, int k) {
  std::vector<std::int64_t> reps;
  const std::int64_t size = project.db().queryInt("SELECT count(*) FROM cluster_members WHERE cluster_id = ?", clusterId);
  auto& q = project.db().prepare(
      "SELECT p.id FROM (SELECT sequence_id FROM cluster_members WHERE cluster_id = ? ORDER BY sequence_id LIMIT 1 OFFSET ?) m "
      "JOIN patches p ON p.sequence_id = m.sequence_id AND p.ord = 0");
  const std::int64_t n = std::min<std::int64_t>(k, size);
  for (std::int64_t i = 0; i < n; ++i) {
    q.bind(1, clusterId).bind(2, i * size / n);
    if (q.step()) reps.push_back(q.int64(0));
    q.reset();
  }
  return reps;
}

std::vector<SequenceTile> sequenceTiles(Project& project, const std::vector<std::int64_t>& clusters) {
  std::vector<SequenceTile> out;
  auto& q = project.db().prepare(
      "SELECT m.sequence_id, m.cluster_id, s.first_frame, src.path, p.id "
      "FROM cluster_members m JOIN sequences s ON s.id = m.sequence_id JOIN sources src ON src.id = s.source_id "
      "JOIN patches p ON p.sequence_id = m.sequence_id WHERE m.cluster_id = ? ORDER BY m.sequence_id, p.ord");
  for (auto cluster : clusters) {
    q.bind(1, cluster);
    while (q.step()) {
      const std::int64_t seq = q.int64(0);
      if (out.empty() || out.back().id != seq || out.back().cluster != q.int64(1)) {
        SequenceTile t;
        t.id = seq;
        t.cluster = q.int64(1);
        t.firstFrame = q.int64(2);
        t.source = q.text(3);
        out.push_back(std::move(t));
      }
      out.back().patches.push_back(q.int64(4));
    }
    q.reset();
  }
  return out;
}

std::vector<ModelRow> listModels(Project& project) {
  std::vector<ModelRow> out;
  auto& q = project.db().prepare("SELECT id, name, backend, coalesce(parent_id, 0), json_extract(params, '$.training') IS NOT NULL FROM models ORDER BY id");
  while (q.step()) {
    ModelRow m;
    m.id = q.int64(0);
    m.name = q.text(1);
    m.backend = q.text(2);
    m.parentId = q.int64(3);
    m.trained = q.int64(4) != 0;
    out.push_back(std::move(m));
  }
  q.reset();
  return out;
}

std::vector<TrainRunRow> unfinishedTrainRuns(Project& project) {
  std::vector<TrainRunRow> out;
  auto& q = project.db().prepare(std::string(kRunColumns) + "WHERE state = 'unfinished' ORDER BY id DESC");
  while (q.step()) out.push_back(trainRunRow(q));
  q.reset();
  return out;
}

bool findTrainRun(Project& project, std::int64_t runId, TrainRunRow* out) {
  auto& q = project.db().prepare(std::string(kRunColumns) + "WHERE id = ?");
  q.bind(1, runId);
  const bool found = q.step();
  if (found) *out = trainRunRow(q);
  q.reset();
  return found;
}

std::int64_t dataVersion(Project& project) { return project.db().queryInt("PRAGMA data_version"); }

std::int64_t curationSeconds(Project& project) {
  return project.db().queryInt(
      "SELECT coalesce((SELECT CAST(value AS INTEGER) FROM meta WHERE key = 'curation_seconds'), 0)");
}

void storeCurationSeconds(Project& project, std::int64_t seconds) {
  auto& s = project.db().prepare(
      "INSERT INTO meta(key, value) VALUES ('curation_seconds', ?) ON CONFLICT(key) DO UPDATE SET value = excluded.value");
  s.bind(1, std::to_string(seconds)).run();
}

void holdWalCheckpoints(Project& project) { project.db().exec("PRAGMA wal_autocheckpoint=0"); }

bool checkpointWal(const std::string& projectPath) {
  try {
    Database db(projectPath, OpenMode::ReadWrite, 100);
    db.exec("PRAGMA wal_checkpoint(PASSIVE)");
    return true;
  } catch (const std::exception&) {
    return false;
  }
}

}  // namespace reef
