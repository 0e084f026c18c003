#include "core/project/combine.h"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>
#include <tuple>

#include "core/embed/sha256.h"
#include "core/project/import.h"
#include "core/project/project.h"
#include "core/store/database.h"
#include "core/store/schema.h"
#include "core/util/error.h"
#include "core/util/fileio.h"
#include "core/util/job.h"

namespace reef {

namespace fs = std::filesystem;

const OptionTable<CombineOptions>& CombineOptions::table() {
  using O = CombineOptions;
  static const OptionTable<O> t =
      OptionTable<O>()
          .flag("skip_duplicates", &O::skipDuplicates, "keep only the first copy of a source that is in several shards")
          .flag("no_clusterings", &O::noClusterings, "leave the shards' clusterings out (classes are kept)");
  return t;
}

Json CombineReport::toJson() const {
  Json s = Json::array();
  for (const auto& x : shards) s.push(x);
  return Json::object()
      .set("out", out)
      .set("shards", s)
      .set("sources", sources)
      .set("frames", frames)
      .set("sequences", sequences)
      .set("patches", patches)
      .set("models", models)
      .set("models_reused", modelsReused)
      .set("embeddings", embeddings)
      .set("classes", classes)
      .set("jobs", jobs)
      .set("skipped_sources", skippedSources)
      .set("skipped_train_runs", skippedTrainRuns)
      .set("dropped_clusterings", droppedClusterings)
      .set("seconds", seconds);
}

namespace {

const char* kAlias = "shard";

// What makes two models' embeddings the same numbers: the backend, the key the embedder wrote
// (weights or version, precision), the sequence rule and the input size; for a model without a key
// (a trained one), its parameters and the SHA-256 of its weights (read only for such a model).
std::string modelIdentity(Database& db, const std::string& schema, std::int64_t id, const std::string& backend,
                          const std::string& paramsText) {
  try {
    const Json p = Json::parse(paramsText, "models.params");
    const Json* key = p.find("key");
    if (key && key->isString()) {
      const Json* rule = p.find("sequence_rule");
      const Json* size = p.find("input_size");
      return backend + "|" + key->asString() + "|" + (rule && rule->isString() ? rule->asString() : "") + "|" +
             (size ? size->dump() : "");
    }
  } catch (const Error&) {
    // Unreadable params: compare them as text below.
  }
  auto& q = db.prepare("SELECT weights FROM " + schema + ".models WHERE id = ?");
  q.bind(1, id);
  std::string digest;
  if (q.step() && !q.isNull(0)) {
    const std::vector<unsigned char> w = q.blob(0);
    digest = sha256Hex(std::string(w.begin(), w.end()));
  }
  q.reset();
  return backend + "|" + paramsText + "|" + digest;
}

std::string fileLabel(const std::string& path) { return fs::path(path).filename().string(); }

// Checks a shard before anything is written: it opens (schema not newer, not older when read-only),
// has no clusterings unless they are to be dropped, and none of its sources is in `seen` (the
// sources of the target and of the shards before it) unless duplicates are skipped.
void checkShard(const std::string& path, const CombineOptions& o, std::map<std::string, std::string>& seen) {
  REEF_CHECK(pathExists(path), path, ": no such shard");
  auto p = Project::open(path, OpenMode::ReadOnly);
  Database& db = p->db();
  const std::int64_t clusterings = db.queryInt("SELECT COUNT(*) FROM clusterings");
  if (!o.noClusterings && clusterings != 0)
    throw OptionError::relation({path + ": has " + std::to_string(clusterings) +
                                     " clustering(s); the clusterings of different shards do not make one clustering "
                                     "(their labels live in them). Combine shards before clustering and cluster the "
                                     "result, or use ",
                                 "no_clusterings", " to leave them out (the classes are kept)"});
  auto& q = db.prepare("SELECT path FROM sources ORDER BY id");
  std::vector<std::string> paths;
  while (q.step()) paths.push_back(q.text(0));
  q.reset();
  for (const auto& s : paths) {
    auto it = seen.find(s);
    if (!o.skipDuplicates && it != seen.end())
      throw OptionError::relation({"the source " + s + " is in both " + it->second + " and " + path + "; use ",
                                   "skip_duplicates", " to keep only the first copy"});
    seen.emplace(s, path);
  }
}

struct Offsets {
  std::int64_t sources, sequences, patches, jobs, exemplars;
};

Offsets offsetsOf(Database& db) {
  return Offsets{db.queryInt("SELECT COALESCE(MAX(id), 0) FROM main.sources"),
                 db.queryInt("SELECT COALESCE(MAX(id), 0) FROM main.sequences"),
                 db.queryInt("SELECT COALESCE(MAX(id), 0) FROM main.patches"),
                 db.queryInt("SELECT COALESCE(MAX(id), 0) FROM main.jobs"),
                 db.queryInt("SELECT COALESCE(MAX(id), 0) FROM main.exemplars")};
}

std::string num(std::int64_t v) { return std::to_string(v); }

// Copies the attached shard into the main database (inside the caller's transaction).
void appendAttached(Database& db, const std::string& shardPath, const CombineOptions& o, CombineReport& r) {
  const Offsets off = offsetsOf(db);
  const std::string s = kAlias;
  // Sources (a duplicate path left out), then what hangs off the sources copied.
  const std::int64_t before = db.queryInt("SELECT COUNT(*) FROM main.sources");
  db.exec("INSERT INTO main.sources(id, path, kind, width, height, fps, frame_count, frames_read, frames_sampled, params, "
          "added_at) SELECT id + " + num(off.sources) + ", path, kind, width, height, fps, frame_count, frames_read, "
          "frames_sampled, params, added_at FROM " + s + ".sources WHERE path NOT IN (SELECT path FROM main.sources)");
  r.skippedSources += db.queryInt("SELECT COUNT(*) FROM " + s + ".sources") - (db.queryInt("SELECT COUNT(*) FROM main.sources") - before);
  db.exec("INSERT INTO main.sequences(id, source_id, kind, first_frame, last_frame, length) SELECT id + " + num(off.sequences) +
          ", source_id + " + num(off.sources) + ", kind, first_frame, last_frame, length FROM " + s +
          ".sequences WHERE source_id + " + num(off.sources) + " IN (SELECT id FROM main.sources WHERE id > " +
          num(off.sources) + ")");
  db.exec("INSERT INTO main.patches(id, sequence_id, ord, frame_index, x, y, w, h, encoding, image) SELECT id + " +
          num(off.patches) + ", sequence_id + " + num(off.sequences) + ", ord, frame_index, x, y, w, h, encoding, image FROM " + s +
          ".patches WHERE sequence_id + " + num(off.sequences) + " IN (SELECT id FROM main.sequences WHERE id > " +
          num(off.sequences) + ")");
  // Models: one already there with the same identity is reused; the others are added (renamed when
  // only the name is taken). Their parents are mapped afterwards.
  std::map<std::string, std::int64_t> known;  // identity -> main id
  {
    std::vector<std::tuple<std::int64_t, std::string, std::string>> mains;
    auto& q = db.prepare("SELECT id, backend, params FROM main.models");
    while (q.step()) mains.emplace_back(q.int64(0), q.text(1), q.text(2));
    q.reset();
    for (const auto& [id, backend, params] : mains) known.emplace(modelIdentity(db, "main", id, backend, params), id);
  }
  std::map<std::int64_t, std::int64_t> modelMap;  // shard id -> main id
  std::map<std::int64_t, std::int64_t> parents;   // shard id -> shard parent id
  {
    struct NewModel {
      std::int64_t id;
      std::string name, identity;
    };
    std::vector<NewModel> rows;
    struct ShardModel {
      std::int64_t id, parent;
      std::string name, backend, params;
    };
    std::vector<ShardModel> shardModels;
    auto& q = db.prepare("SELECT id, name, backend, params, COALESCE(parent_id, 0) FROM " + s + ".models ORDER BY id");
    while (q.step()) shardModels.push_back({q.int64(0), q.int64(4), q.text(1), q.text(2), q.text(3)});
    q.reset();
    for (const auto& m : shardModels) {
      const std::string identity = modelIdentity(db, s, m.id, m.backend, m.params);
      if (m.parent) parents[m.id] = m.parent;
      auto it = known.find(identity);
      if (it != known.end()) {
        modelMap[m.id] = it->second;
        ++r.modelsReused;
      } else {
        rows.push_back({m.id, m.name, identity});
      }
    }
    for (const auto& [id, name, identity] : rows) {
      std::string fresh = name;
      for (int k = 2; db.queryInt("SELECT COUNT(*) FROM main.models WHERE name = ?", fresh) > 0; ++k)
        fresh = name + "-" + std::to_string(k);
      auto& ins = db.prepare("INSERT INTO main.models(name, backend, weights, params, created_at) SELECT ?, backend, weights, "
                             "params, created_at FROM " + s + ".models WHERE id = ?");
      ins.bind(1, fresh).bind(2, id).run();
      modelMap[id] = db.lastInsertId();
      known.emplace(identity, modelMap[id]);
    }
    for (const auto& [child, parent] : parents) {
      auto c = modelMap.find(child), p = modelMap.find(parent);
      if (c == modelMap.end() || p == modelMap.end()) continue;
      db.prepare("UPDATE main.models SET parent_id = ? WHERE id = ? AND parent_id IS NULL").bind(1, p->second).bind(2, c->second).run();
    }
  }
  db.exec("CREATE TEMP TABLE IF NOT EXISTS combine_models(old INTEGER PRIMARY KEY, new INTEGER NOT NULL)");
  db.exec("DELETE FROM temp.combine_models");
  for (const auto& [from, to] : modelMap)
    db.prepare("INSERT INTO temp.combine_models(old, new) VALUES (?, ?)").bind(1, from).bind(2, to).run();
  db.exec("INSERT INTO main.embeddings(sequence_id, model_id, rows, cols, data) SELECT e.sequence_id + " + num(off.sequences) +
          ", m.new, e.rows, e.cols, e.data FROM " + s + ".embeddings e JOIN temp.combine_models m ON m.old = e.model_id " +
          "WHERE e.sequence_id + " + num(off.sequences) + " IN (SELECT id FROM main.sequences WHERE id > " + num(off.sequences) + ")");
  // Classes by name; searches by name; exemplars with their patch, source and class mapped.
  db.exec("INSERT OR IGNORE INTO main.classes(name, color, created_at) SELECT name, color, created_at FROM " + s + ".classes");
  db.exec("INSERT OR IGNORE INTO main.searches SELECT * FROM " + s + ".searches");
  db.exec("INSERT INTO main.exemplars(id, search, patch_id, source_id, frame_index, x, y, w, h, class_id, rank, weight, negative, "
          "origin, file_path, label, encoding, image) SELECT x.id + " + num(off.exemplars) + ", x.search, "
          "CASE WHEN x.patch_id IS NULL THEN NULL ELSE x.patch_id + " + num(off.patches) + " END, "
          "CASE WHEN x.source_id IS NULL THEN NULL ELSE x.source_id + " + num(off.sources) + " END, x.frame_index, x.x, x.y, "
          "x.w, x.h, (SELECT m.id FROM main.classes m JOIN " + s + ".classes c ON c.name = m.name WHERE c.id = x.class_id), "
          "x.rank, x.weight, x.negative, x.origin, x.file_path, x.label, x.encoding, x.image FROM " + s + ".exemplars x "
          "WHERE (x.patch_id IS NULL OR x.patch_id + " + num(off.patches) + " IN (SELECT id FROM main.patches WHERE id > " +
          num(off.patches) + ")) AND (x.source_id IS NULL OR x.source_id + " + num(off.sources) +
          " IN (SELECT id FROM main.sources WHERE id > " + num(off.sources) + "))");
  // Jobs: the shard's provenance, each marked with where it came from.
  auto& jobs = db.prepare("INSERT INTO main.jobs(id, kind, params, status, message, started_at, finished_at) SELECT id + " +
                          num(off.jobs) + ", kind, CASE WHEN json_valid(params) AND json_extract(params, '$.combined_from') "
                          "IS NOT NULL THEN params ELSE json_set(CASE WHEN json_valid(params) THEN params ELSE '{}' END, "
                          "'$.combined_from', ?) END, status, message, started_at, finished_at FROM " + s + ".jobs");
  jobs.bind(1, shardPath).run();
  r.skippedTrainRuns += db.queryInt("SELECT COUNT(*) FROM " + s + ".train_runs");
  if (o.noClusterings) r.droppedClusterings += db.queryInt("SELECT COUNT(*) FROM " + s + ".clusterings");
}

// Attaches `path` as the shard schema for the duration of fn (ATTACH is outside any transaction).
template <class F>
void withAttached(Database& db, const std::string& path, F&& fn) {
  db.prepare(std::string("ATTACH DATABASE ? AS ") + kAlias).bind(1, path).run();
  try {
    fn();
  } catch (...) {
    try {
      db.exec(std::string("DETACH DATABASE ") + kAlias);
    } catch (const Error&) {
    }
    throw;
  }
  db.exec(std::string("DETACH DATABASE ") + kAlias);
}

void tallyInto(Database& db, CombineReport& r) {
  r.sources = db.queryInt("SELECT COUNT(*) FROM main.sources");
  r.frames = db.queryInt("SELECT COALESCE(SUM(frames_sampled), 0) FROM main.sources");
  r.sequences = db.queryInt("SELECT COUNT(*) FROM main.sequences");
  r.patches = db.queryInt("SELECT COUNT(*) FROM main.patches");
  r.models = db.queryInt("SELECT COUNT(*) FROM main.models");
  r.embeddings = db.queryInt("SELECT COUNT(*) FROM main.embeddings");
  r.classes = db.queryInt("SELECT COUNT(*) FROM main.classes");
  r.jobs = db.queryInt("SELECT COUNT(*) FROM main.jobs");
}

void recordJob(Database& db, const std::vector<std::string>& shards, const CombineOptions& o, const CombineReport& r) {
  Json params = o.toJson();
  Json list = Json::array();
  for (const auto& x : shards) list.push(x);
  params.set("shards", list);
  db.prepare("INSERT INTO main.jobs(kind, params, status, message, finished_at) VALUES ('combine', ?, 'done', ?, "
             "strftime('%Y-%m-%dT%H:%M:%SZ', 'now'))")
      .bind(1, params.dump())
      .bind(2, std::to_string(shards.size()) + " shards: " + std::to_string(r.sequences) + " sequences")
      .run();
}

std::vector<std::string> canonicalShards(const std::vector<std::string>& shards, const std::string& target) {
  REEF_CHECK(!shards.empty(), "combine: no shard given");
  std::vector<std::string> out;
  std::set<std::string> seen;
  for (const auto& s : shards) {
    REEF_CHECK(pathExists(s), s, ": no such shard");
    const std::string c = canonicalSourcePath(s);
    REEF_CHECK(seen.insert(c).second, s, ": given twice");
    REEF_CHECK(c != target, s, ": is the project being written");
    out.push_back(c);
  }
  return out;
}

void removeDatabaseFiles(const std::string& path) {
  for (const char* suffix : {"", "-wal", "-shm", "-journal"}) std::remove((path + suffix).c_str());
}

}  // namespace

CombineReport combineProjects(const std::string& out, const std::vector<std::string>& shardsIn, const CombineOptions& o,
                              JobContext& ctx) {
  const auto t0 = std::chrono::steady_clock::now();
  REEF_CHECK(!out.empty(), "combine: no output project given");
  REEF_CHECK(!pathExists(out), out, ": exists; combine writes a new project (choose another name or remove it)");
  const fs::path parent = fs::absolute(out).parent_path();
  REEF_CHECK(fs::is_directory(parent), out, ": the folder ", parent.string(), " does not exist");
  REEF_CHECK(::access(parent.c_str(), W_OK) == 0, out, ": cannot write in ", parent.string());
  const std::vector<std::string> shards = canonicalShards(shardsIn, fs::absolute(out).lexically_normal().string());
  std::map<std::string, std::string> seen;
  for (std::size_t i = 0; i < shards.size(); ++i) {
    ctx.checkCancelled();
    ctx.report(static_cast<std::int64_t>(i), static_cast<std::int64_t>(shards.size()), "checking shards");
    checkShard(shards[i], o, seen);
  }
  CombineReport r;
  r.out = out;
  r.shards = shards;
  const std::string tmp = out + ".tmp-combine-" + std::to_string(::getpid());
  removeDatabaseFiles(tmp);
  try {
    {
      auto p = Project::create(tmp);
      Database& db = p->db();
      for (std::size_t i = 0; i < shards.size(); ++i) {
        ctx.checkCancelled();
        ctx.report(static_cast<std::int64_t>(i), static_cast<std::int64_t>(shards.size()), "combining " + fileLabel(shards[i]));
        withAttached(db, shards[i], [&] {
          Transaction tx(db);
          appendAttached(db, shards[i], o, r);
          tx.commit();
        });
      }
      Transaction tx(db);
      tallyInto(db, r);
      recordJob(db, shards, o, r);
      r.jobs += 1;
      tx.commit();
      db.exec("PRAGMA wal_checkpoint(TRUNCATE)");
    }
    ctx.checkCancelled();
    REEF_CHECK(!pathExists(tmp + "-wal") || fs::file_size(tmp + "-wal") == 0, tmp, ": the write-ahead log was not folded in");
    std::remove((tmp + "-wal").c_str());
    std::remove((tmp + "-shm").c_str());
    REEF_CHECK(!pathExists(out), out, ": appeared while combining; nothing was replaced");
    if (std::rename(tmp.c_str(), out.c_str()) != 0) REEF_FAIL(out, ": cannot move the combined project into place");
  } catch (...) {
    removeDatabaseFiles(tmp);
    throw;
  }
  ctx.report(static_cast<std::int64_t>(shards.size()), static_cast<std::int64_t>(shards.size()), "combined");
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

CombineReport importShards(Project& project, const std::vector<std::string>& shardsIn, const CombineOptions& o,
                           JobContext& ctx) {
  const auto t0 = std::chrono::steady_clock::now();
  Database& db = project.db();
  const std::vector<std::string> shards = canonicalShards(shardsIn, canonicalSourcePath(project.path()));
  std::map<std::string, std::string> seen;
  {
    auto& q = db.prepare("SELECT path FROM main.sources");
    while (q.step()) seen.emplace(q.text(0), project.path());
    q.reset();
  }
  for (const auto& s : shards) checkShard(s, o, seen);
  CombineReport r;
  r.out = project.path();
  r.shards = shards;
  // One shard is attached as it is; several are combined into a temporary project first, so that
  // the import is one transaction (ATTACH cannot happen inside one).
  std::string source = shards[0], tmp;
  if (shards.size() > 1) {
    tmp = (fs::temp_directory_path() / ("reef-shards-" + std::to_string(::getpid()) + ".reef")).string();
    removeDatabaseFiles(tmp);
    CombineReport staged = combineProjects(tmp, shards, o, ctx);
    {
      Database staging(tmp, OpenMode::ReadWrite);  // its own "combine" job is not the target's provenance
      staging.exec("DELETE FROM jobs WHERE kind = 'combine' AND id = (SELECT MAX(id) FROM jobs)");
    }
    r.skippedTrainRuns = staged.skippedTrainRuns;
    r.droppedClusterings = staged.droppedClusterings;
    r.skippedSources = staged.skippedSources;
    source = tmp;
  }
  try {
    ctx.report(0, 0, "adding the shards to " + fileLabel(project.path()));
    withAttached(db, source, [&] {
      Transaction tx(db);
      CombineReport one;
      appendAttached(db, source, o, one);
      if (shards.size() == 1) {
        r.skippedTrainRuns = one.skippedTrainRuns;
        r.droppedClusterings = one.droppedClusterings;
      }
      r.skippedSources += one.skippedSources;
      r.modelsReused = one.modelsReused;
      tallyInto(db, r);
      recordJob(db, shards, o, r);
      tx.commit();
    });
  } catch (...) {
    if (!tmp.empty()) removeDatabaseFiles(tmp);
    throw;
  }
  if (!tmp.empty()) removeDatabaseFiles(tmp);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace reef
