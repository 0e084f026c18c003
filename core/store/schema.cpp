#include "core/store/schema.h"

#include <vector>

#include "core/store/database.h"
#include "core/util/error.h"

namespace reef {

namespace {

// Ordered migrations: kMigrations[i] takes the schema from version i to i+1. Never edit a released
// migration; append a new one.
const std::vector<const char*> kMigrations = {
    // 0 -> 1: the project's aggregates.
    R"SQL(
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE sources (
  id INTEGER PRIMARY KEY,
  path TEXT NOT NULL UNIQUE,
  kind TEXT NOT NULL CHECK (kind IN ('video', 'image_folder')),
  width INTEGER NOT NULL, height INTEGER NOT NULL,
  fps REAL NOT NULL, frame_count INTEGER NOT NULL,
  frames_read INTEGER NOT NULL DEFAULT 0,
  frames_sampled INTEGER NOT NULL DEFAULT 0,
  params TEXT NOT NULL DEFAULT '{}',
  added_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%SZ', 'now')));
CREATE TABLE sequences (
  id INTEGER PRIMARY KEY,
  source_id INTEGER NOT NULL REFERENCES sources(id) ON DELETE CASCADE,
  kind TEXT NOT NULL CHECK (kind IN ('tracked', 'random')),
  first_frame INTEGER NOT NULL, last_frame INTEGER NOT NULL,
  length INTEGER NOT NULL);
CREATE TABLE patches (
  id INTEGER PRIMARY KEY,
  sequence_id INTEGER NOT NULL REFERENCES sequences(id) ON DELETE CASCADE,
  ord INTEGER NOT NULL,
  frame_index INTEGER NOT NULL,
  x INTEGER NOT NULL, y INTEGER NOT NULL, w INTEGER NOT NULL, h INTEGER NOT NULL,
  encoding TEXT NOT NULL CHECK (encoding IN ('png', 'jpg')),
  image BLOB NOT NULL,
  UNIQUE (sequence_id, ord));
CREATE TABLE models (
  id INTEGER PRIMARY KEY,
  name TEXT NOT NULL UNIQUE,
  backend TEXT NOT NULL,
  parent_id INTEGER REFERENCES models(id) ON DELETE SET NULL,
  weights BLOB,
  params TEXT NOT NULL DEFAULT '{}',
  created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%SZ', 'now')));
CREATE TABLE embeddings (
  sequence_id INTEGER NOT NULL REFERENCES sequences(id) ON DELETE CASCADE,
  model_id INTEGER NOT NULL REFERENCES models(id) ON DELETE CASCADE,
  rows INTEGER NOT NULL, cols INTEGER NOT NULL,
  data BLOB NOT NULL,
  PRIMARY KEY (model_id, sequence_id));
CREATE TABLE clusterings (
  id INTEGER PRIMARY KEY,
  model_id INTEGER REFERENCES models(id) ON DELETE SET NULL,
  params TEXT NOT NULL DEFAULT '{}',
  dendrogram BLOB,
  is_current INTEGER NOT NULL DEFAULT 0,
  created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%SZ', 'now')));
CREATE TABLE classes (
  id INTEGER PRIMARY KEY,
  name TEXT NOT NULL UNIQUE,
  color TEXT NOT NULL DEFAULT '#808080',
  created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%SZ', 'now')));
CREATE TABLE clusters (
  id INTEGER PRIMARY KEY,
  clustering_id INTEGER NOT NULL REFERENCES clusterings(id) ON DELETE CASCADE,
  name TEXT NOT NULL DEFAULT '',
  class_id INTEGER REFERENCES classes(id) ON DELETE SET NULL,
  reviewed INTEGER NOT NULL DEFAULT 0,
  junk INTEGER NOT NULL DEFAULT 0);
CREATE TABLE cluster_members (
  clustering_id INTEGER NOT NULL REFERENCES clusterings(id) ON DELETE CASCADE,
  sequence_id INTEGER NOT NULL REFERENCES sequences(id) ON DELETE CASCADE,
  cluster_id INTEGER NOT NULL REFERENCES clusters(id) ON DELETE CASCADE,
  PRIMARY KEY (clustering_id, sequence_id));
CREATE TABLE exemplars (
  id INTEGER PRIMARY KEY,
  search TEXT NOT NULL DEFAULT 'default',
  patch_id INTEGER REFERENCES patches(id) ON DELETE CASCADE,
  source_id INTEGER REFERENCES sources(id) ON DELETE CASCADE,
  frame_index INTEGER, x INTEGER, y INTEGER, w INTEGER, h INTEGER,
  class_id INTEGER REFERENCES classes(id) ON DELETE SET NULL,
  rank INTEGER NOT NULL DEFAULT 1,
  weight REAL NOT NULL DEFAULT 1.0,
  negative INTEGER NOT NULL DEFAULT 0);
CREATE TABLE journal (
  id INTEGER PRIMARY KEY,
  at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%SZ', 'now')),
  kind TEXT NOT NULL,
  payload TEXT NOT NULL DEFAULT '{}',
  undone INTEGER NOT NULL DEFAULT 0);
CREATE TABLE jobs (
  id INTEGER PRIMARY KEY,
  kind TEXT NOT NULL,
  params TEXT NOT NULL DEFAULT '{}',
  status TEXT NOT NULL CHECK (status IN ('running', 'done', 'failed', 'cancelled')),
  message TEXT NOT NULL DEFAULT '',
  started_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%SZ', 'now')),
  finished_at TEXT);
)SQL",
    // 1 -> 2: indexes for the lookups the workbench and the tracker make.
    R"SQL(
CREATE INDEX sequences_by_source ON sequences(source_id);
CREATE INDEX patches_by_sequence ON patches(sequence_id, ord);
CREATE INDEX members_by_cluster ON cluster_members(cluster_id);
CREATE INDEX clusters_by_clustering ON clusters(clustering_id);
CREATE INDEX embeddings_by_sequence ON embeddings(sequence_id);
)SQL",
    // 2 -> 3: the curation step: journal entries belong to a clustering; pairs of clusters the
    // person marked "not the same" (or whose merge suggestion they rejected); cluster provenance.
    R"SQL(
ALTER TABLE journal ADD COLUMN clustering_id INTEGER REFERENCES clusterings(id) ON DELETE CASCADE;
CREATE INDEX journal_by_clustering ON journal(clustering_id, id);
CREATE TABLE cluster_links (
  clustering_id INTEGER NOT NULL REFERENCES clusterings(id) ON DELETE CASCADE,
  a INTEGER NOT NULL, b INTEGER NOT NULL,
  kind TEXT NOT NULL CHECK (kind IN ('not_same', 'rejected')),
  PRIMARY KEY (clustering_id, a, b, kind),
  CHECK (a < b));
ALTER TABLE clusters ADD COLUMN label INTEGER NOT NULL DEFAULT -1;
)SQL",
    // 3 -> 4: searches. Exemplars say where they came from ('patch', 'source' frame box, any
    // 'file' box), keep the crop of box exemplars (so the search survives the file moving) and a
    // label; a searches table holds each search's settings (core/search/exemplars.h).
    R"SQL(
ALTER TABLE exemplars ADD COLUMN origin TEXT NOT NULL DEFAULT 'patch';
ALTER TABLE exemplars ADD COLUMN file_path TEXT;
ALTER TABLE exemplars ADD COLUMN label TEXT NOT NULL DEFAULT '';
ALTER TABLE exemplars ADD COLUMN encoding TEXT;
ALTER TABLE exemplars ADD COLUMN image BLOB;
CREATE INDEX exemplars_by_search ON exemplars(search, rank);
CREATE TABLE searches (
  name TEXT PRIMARY KEY,
  rank_rule TEXT NOT NULL DEFAULT 'inverse',
  negative_gain REAL NOT NULL DEFAULT 1.0,
  fit TEXT NOT NULL DEFAULT 'letterbox' CHECK (fit IN ('letterbox', 'crop', 'squash')),
  size INTEGER NOT NULL DEFAULT 512,
  exemplar_size INTEGER NOT NULL DEFAULT 128,
  model TEXT NOT NULL DEFAULT '',
  hold_seconds REAL NOT NULL DEFAULT 10.0,
  params TEXT NOT NULL DEFAULT '{}',
  created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%SZ', 'now')));
)SQL",
    // 4 -> 5: triplet fine-tuning runs (core/train): options, state, the last epoch's checkpoint
    // (weights and optimizer state as safetensors blobs), the best epoch's weights, the curve.
    R"SQL(
CREATE TABLE train_runs (
  id INTEGER PRIMARY KEY,
  key TEXT NOT NULL,
  state TEXT NOT NULL CHECK (state IN ('unfinished', 'done')),
  params TEXT NOT NULL DEFAULT '{}',
  epoch INTEGER NOT NULL DEFAULT 0,
  weights BLOB,
  optimizer BLOB,
  best_epoch INTEGER NOT NULL DEFAULT 0,
  best_weights BLOB,
  curve TEXT NOT NULL DEFAULT '[]',
  model_id INTEGER REFERENCES models(id) ON DELETE SET NULL,
  created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%SZ', 'now')),
  updated_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%SZ', 'now')));
CREATE INDEX train_runs_by_key ON train_runs(key, state);
)SQL",
};

static_assert(kSchemaVersion >= 1, "schema version");

}  // namespace

void initializeSchema(Database& db) {
  REEF_CHECK(db.queryInt("SELECT count(*) FROM sqlite_master") == 0, db.path(),
             ": cannot initialise a project in a non-empty database");
  db.exec("PRAGMA application_id=" + std::to_string(kApplicationId));
  migrate(db);
}

int checkSchema(Database& db) {
  std::int64_t app = db.queryInt("PRAGMA application_id");
  std::int64_t version = db.queryInt("PRAGMA user_version");
  if (app != kApplicationId) {
    REEF_FAIL(db.path(), ": not a ReefSearch project (an SQLite database of another program)");
  }
  if (version > kSchemaVersion) {
    REEF_FAIL(db.path(), ": written by a newer ReefSearch (project version ", version,
              ", this build reads up to ", kSchemaVersion, "); update ReefSearch. Nothing was changed.");
  }
  return static_cast<int>(version);
}

void migrateTo(Database& db, int version) {
  REEF_CHECK(version >= 0 && version <= kSchemaVersion, "unknown schema version ", version);
  REEF_CHECK(static_cast<int>(kMigrations.size()) == kSchemaVersion, "internal: migration list length");
  int current = static_cast<int>(db.queryInt("PRAGMA user_version"));
  for (int v = current; v < version; ++v) {
    Transaction tx(db);
    db.exec(kMigrations[static_cast<size_t>(v)]);
    db.exec("PRAGMA user_version=" + std::to_string(v + 1));
    tx.commit();
  }
}

void migrate(Database& db) { migrateTo(db, kSchemaVersion); }

}  // namespace reef
