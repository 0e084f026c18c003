#include "core/project/project.h"

#include "core/store/schema.h"
#include "core/util/error.h"

namespace reef {

Json ProjectInfo::toJson() const {
  Json j = Json::object()
      .set("path", path)
      .set("schema_version", schemaVersion)
      .set("sources", sources)
      .set("frames", frames)
      .set("sequences", sequences)
      .set("tracked_sequences", trackedSequences)
      .set("random_sequences", randomSequences)
      .set("imported_sequences", importedSequences)
      .set("patches", patches)
      .set("embeddings", embeddings)
      .set("models", models)
      .set("clusterings", clusterings)
      .set("clusters", clusters)
      .set("classes", classes)
      .set("exemplars", exemplars)
      .set("journal_entries", journal)
      .set("jobs", jobs);
  Json classesJson = Json::array();
  for (const auto& c : perClass)
    classesJson.push(Json::object().set("class", c.name).set("clusters", c.clusters).set("sequences", c.sequences));
  j.set("current_clustering", Json::object()
                                  .set("id", currentClustering)
                                  .set("clusters", currentClusters)
                                  .set("reviewed", reviewedClusters)
                                  .set("discarded", junkClusters)
                                  .set("with_class", labelledClusters)
                                  .set("sequences", currentSequences)
                                  .set("sequences_with_class", labelledSequences)
                                  .set("classes", classesJson));
  return j;
}

std::unique_ptr<Project> Project::create(const std::string& path) {
  auto db = std::make_unique<Database>(path, OpenMode::Create);
  initializeSchema(*db);
  {
    Transaction tx(*db);
    auto& s = db->prepare("INSERT INTO meta(key, value) VALUES (?, ?)");
    s.bind(1, "created_by").bind(2, "ReefSearch 0.1.0").run();
    s.bind(1, "created_at").bind(2, "now").run();
    db->exec("UPDATE meta SET value = strftime('%Y-%m-%dT%H:%M:%SZ', 'now') WHERE key = 'created_at'");
    tx.commit();
  }
  return std::unique_ptr<Project>(new Project(std::move(db)));
}

std::unique_ptr<Project> Project::open(const std::string& path, OpenMode mode) {
  REEF_CHECK(mode != OpenMode::Create, "internal: use Project::create");
  auto db = std::make_unique<Database>(path, mode);
  int version = checkSchema(*db);
  if (version < kSchemaVersion) {
    REEF_CHECK(mode == OpenMode::ReadWrite, path, ": an older project (version ", version,
               "); open it for writing once to upgrade it");
    migrate(*db);
  }
  return std::unique_ptr<Project>(new Project(std::move(db)));
}

ProjectInfo Project::info() {
  ProjectInfo i;
  Database& d = *m_db;
  i.path = d.path();
  i.schemaVersion = static_cast<int>(d.queryInt("PRAGMA user_version"));
  i.sources = d.queryInt("SELECT count(*) FROM sources");
  i.frames = d.queryInt("SELECT coalesce(sum(frames_read), 0) FROM sources");
  i.sequences = d.queryInt("SELECT count(*) FROM sequences");
  // An imported labelled sequence is stored as a 'tracked' one of a source whose params name the
  // import (core/project/label_import.cpp); it is counted as imported, not as tracked.
  i.importedSequences = d.queryInt(
      "SELECT count(*) FROM sequences q JOIN sources s ON s.id = q.source_id "
      "WHERE json_extract(s.params, '$.import') IS NOT NULL");
  i.trackedSequences = d.queryInt("SELECT count(*) FROM sequences WHERE kind = 'tracked'") - i.importedSequences;
  i.randomSequences = i.sequences - i.trackedSequences - i.importedSequences;
  i.patches = d.queryInt("SELECT count(*) FROM patches");
  i.embeddings = d.queryInt("SELECT count(*) FROM embeddings");
  i.models = d.queryInt("SELECT count(*) FROM models");
  i.clusterings = d.queryInt("SELECT count(*) FROM clusterings");
  i.clusters = d.queryInt("SELECT count(*) FROM clusters");
  i.classes = d.queryInt("SELECT count(*) FROM classes");
  i.exemplars = d.queryInt("SELECT count(*) FROM exemplars");
  i.journal = d.queryInt("SELECT count(*) FROM journal");
  i.jobs = d.queryInt("SELECT count(*) FROM jobs");
  i.currentClustering = d.queryInt("SELECT coalesce((SELECT id FROM clusterings WHERE is_current = 1), 0)");
  if (i.currentClustering) {
    const std::int64_t c = i.currentClustering;
    i.currentClusters = d.queryInt("SELECT count(*) FROM clusters WHERE clustering_id = ?", c);
    i.reviewedClusters = d.queryInt("SELECT count(*) FROM clusters WHERE clustering_id = ? AND reviewed = 1", c);
    i.junkClusters = d.queryInt("SELECT count(*) FROM clusters WHERE clustering_id = ? AND junk = 1", c);
    i.labelledClusters = d.queryInt("SELECT count(*) FROM clusters WHERE clustering_id = ? AND class_id IS NOT NULL", c);
    i.currentSequences = d.queryInt("SELECT count(*) FROM cluster_members WHERE clustering_id = ?", c);
    auto& q = d.prepare(
        "SELECT k.name, count(DISTINCT c.id), count(m.sequence_id) FROM clusters c JOIN classes k ON k.id = c.class_id "
        "LEFT JOIN cluster_members m ON m.cluster_id = c.id WHERE c.clustering_id = ? AND c.junk = 0 "
        "GROUP BY k.id ORDER BY count(m.sequence_id) DESC, k.name");
    q.bind(1, c);
    while (q.step()) {
      i.perClass.push_back({q.text(0), q.int64(1), q.int64(2)});
      i.labelledSequences += q.int64(2);
    }
    q.reset();
  }
  return i;
}

std::int64_t Project::beginJob(const std::string& kind, const Json& params) {
  auto& s = m_db->prepare("INSERT INTO jobs(kind, params, status) VALUES (?, ?, 'running')");
  s.bind(1, kind).bind(2, params.dump()).run();
  return m_db->lastInsertId();
}

void Project::finishJob(std::int64_t id, const std::string& status, const std::string& message) {
  auto& s = m_db->prepare(
      "UPDATE jobs SET status = ?, message = ?, finished_at = strftime('%Y-%m-%dT%H:%M:%SZ', 'now') "
      "WHERE id = ?");
  s.bind(1, status).bind(2, message).bind(3, id).run();
}

void runRecordedJob(Project& project, const std::string& kind, const Json& params,
                    const std::function<void()>& work) {
  std::int64_t id = project.beginJob(kind, params);
  try {
    work();
  } catch (const Cancelled&) {
    try { project.finishJob(id, "cancelled", "cancelled by the user"); } catch (...) {}
    throw;
  } catch (const std::exception& e) {
    try { project.finishJob(id, "failed", e.what()); } catch (...) {}
    throw;
  }
  project.finishJob(id, "done", "");
}

}  // namespace reef
