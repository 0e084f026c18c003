// Shards combined into one project (core/project/combine.h): two synthetic reefs tracked and
// embedded into projects of their own combine into exactly the sum of their sources, frames,
// sequences, patches and embeddings, one shared model and their jobs as provenance, with every patch
// byte for byte where it was; the result clusters. Refusals leave nothing behind; --skip-duplicates
// and --no-clusterings do what they say; importShards adds shards to an open project atomically.

#include <gtest/gtest.h>

#include <unistd.h>

#include <map>
#include <string>
#include <tuple>

#include "core/project/cluster_service.h"
#include "core/project/combine.h"
#include "core/project/curation.h"
#include "core/project/embed_service.h"
#include "core/project/import.h"
#include "core/project/project.h"
#include "core/store/database.h"
#include "core/synth/synth.h"
#include "core/util/error.h"
#include "core/util/fileio.h"
#include "core/util/job.h"
#include "tests/common/curation_fixture.h"
#include "tests/common/error_of.h"
#include "tests/common/temp_dir.h"

namespace reef {
namespace {

// (source path, frame, box, ord) -> the patch's stored bytes, over a whole project.
using PatchMap = std::map<std::tuple<std::string, std::int64_t, std::int64_t, std::int64_t, std::int64_t>, std::vector<unsigned char>>;

PatchMap patchesOf(const std::string& path) {
  auto p = Project::open(path, OpenMode::ReadOnly);
  PatchMap m;
  auto& q = p->db().prepare(
      "SELECT s.path, p.frame_index, p.x, p.y, p.ord, p.image FROM patches p JOIN sequences q ON q.id = p.sequence_id "
      "JOIN sources s ON s.id = q.source_id");
  while (q.step()) m[{q.text(0), q.int64(1), q.int64(2), q.int64(3), q.int64(4)}] = q.blob(5);
  q.reset();
  return m;
}

std::int64_t count(const std::string& path, const std::string& sql) {
  auto p = Project::open(path, OpenMode::ReadOnly);
  return p->db().queryInt(sql);
}

class Combine : public ::testing::Test {
 protected:
  // Two small synthetic reefs, each tracked and embedded (classic) into a shard of its own.
  static void SetUpTestSuite() {
    dir = new TempDir("reef_combine");
    SilentJobContext ctx;
    for (int k = 0; k < 2; ++k) {
      SynthOptions s;
      s.seed = 7 + static_cast<std::uint64_t>(k);
      s.frames = 16;
      s.width = 320;
      s.height = 240;
      const std::string data = dir->path + "/synth" + std::to_string(k);
      writeSynthDataset(s, data, ctx);
      const std::string shard = dir->path + "/shard" + std::to_string(k) + ".reef";
      auto p = Project::create(shard);
      importSource(*p, data + "/reef.avi", ImportOptions{}, ctx);
      embedSequences(*p, EmbedOptions{}, ctx);
      shards.push_back(shard);
    }
  }
  static void TearDownTestSuite() {
    delete dir;
    dir = nullptr;
    shards.clear();
  }
  std::string path(const std::string& name) { return dir->path + "/" + name; }
  static TempDir* dir;
  static std::vector<std::string> shards;
  SilentJobContext ctx;
};
TempDir* Combine::dir = nullptr;
std::vector<std::string> Combine::shards;

TEST_F(Combine, HoldsExactlyTheSumOfItsShardsAndClusters) {
  const std::string out = path("all.reef");
  const CombineReport r = combineProjects(out, shards, CombineOptions{}, ctx);
  for (const char* table : {"sources", "sequences", "patches", "embeddings"}) {
    const std::string sql = std::string("SELECT COUNT(*) FROM ") + table;
    EXPECT_EQ(count(out, sql), count(shards[0], sql) + count(shards[1], sql)) << table;
    EXPECT_GT(count(shards[1], sql), 0) << table;
  }
  const std::string frames = "SELECT SUM(frames_sampled) FROM sources";
  EXPECT_EQ(count(out, frames), count(shards[0], frames) + count(shards[1], frames));
  EXPECT_EQ(r.frames, count(out, frames));
  EXPECT_EQ(r.sequences, count(out, "SELECT COUNT(*) FROM sequences"));
  // One model: the second shard's classic-v1 is the first's (same key), so nothing is recomputed.
  EXPECT_EQ(r.models, 1);
  EXPECT_EQ(r.modelsReused, 1);
  // Every patch where it was, byte for byte, and no two sequences merged.
  PatchMap all = patchesOf(out), a = patchesOf(shards[0]), b = patchesOf(shards[1]);
  a.insert(b.begin(), b.end());
  EXPECT_EQ(all, a);
  EXPECT_EQ(count(out, "SELECT COUNT(DISTINCT sequence_id) FROM patches"), r.sequences);
  // Provenance: the shards' jobs, marked with their shard, and the combine itself.
  EXPECT_EQ(count(out, "SELECT COUNT(*) FROM jobs WHERE json_extract(params, '$.combined_from') IS NOT NULL"),
            count(shards[0], "SELECT COUNT(*) FROM jobs") + count(shards[1], "SELECT COUNT(*) FROM jobs"));
  EXPECT_EQ(count(out, "SELECT COUNT(*) FROM jobs WHERE kind = 'combine'"), 1);
  // Embed has nothing left to do; cluster runs on it.
  auto p = Project::open(out, OpenMode::ReadWrite);
  EXPECT_EQ(embedSequences(*p, EmbedOptions{}, ctx).embedded, 0);
  ClusterOptions co;
  co.clusters = 12;
  const ClusterReport c = clusterProject(*p, co, ctx);
  EXPECT_EQ(c.sequences, r.sequences);
  EXPECT_FALSE(pathExists(out + ".tmp-combine-" + std::to_string(::getpid())));
}

TEST_F(Combine, RefusalsLeaveNothingBehind) {
  const std::string out = path("refused.reef");
  const auto refused = [&](const std::vector<std::string>& s, const CombineOptions& o) {
    const std::string e = errorOf([&] { combineProjects(out, s, o, ctx); });
    EXPECT_FALSE(pathExists(out)) << e;
    return e;
  };
  EXPECT_NE(refused({shards[0], shards[0]}, {}).find("given twice"), std::string::npos);
  EXPECT_NE(refused({shards[0], path("nowhere.reef")}, {}).find("no such shard"), std::string::npos);
  // The same source in two shards.
  const std::string copy = path("copy.reef");
  writeFileAtomic(copy, readFile(shards[0]));
  EXPECT_NE(refused({shards[0], copy}, {}).find("is in both"), std::string::npos);
  // A shard with a clustering.
  const std::string clustered = path("clustered.reef");
  writeFileAtomic(clustered, readFile(shards[1]));
  {
    auto p = Project::open(clustered, OpenMode::ReadWrite);
    ClusterOptions co;
    co.clusters = 5;
    clusterProject(*p, co, ctx);
  }
  EXPECT_NE(refused({shards[0], clustered}, {}).find("clustered.reef: has 1 clustering(s)"), std::string::npos);
  // A project of a newer schema; a file that is no project.
  const std::string newer = path("newer.reef");
  writeFileAtomic(newer, readFile(shards[1]));
  { Database db(newer, OpenMode::ReadWrite); db.exec("PRAGMA user_version = 99"); }
  EXPECT_NE(refused({shards[0], newer}, {}).find("newer"), std::string::npos);
  const std::string garbage = path("garbage.reef");
  writeFileAtomic(garbage, "this is not a project");
  EXPECT_NE(refused({shards[0], garbage}, {}), "(no error)");
  // An existing output is never replaced.
  writeFileAtomic(out, "keep me");
  EXPECT_NE(errorOf([&] { combineProjects(out, shards, {}, ctx); }).find("exists"), std::string::npos);
  EXPECT_EQ(readFile(out), "keep me");
}

TEST_F(Combine, SkipDuplicatesAndNoClusteringsDoWhatTheySay) {
  const std::string copy = path("copy2.reef");
  writeFileAtomic(copy, readFile(shards[0]));
  CombineOptions skip;
  skip.skipDuplicates = true;
  const CombineReport r = combineProjects(path("skip.reef"), {shards[0], copy}, skip, ctx);
  EXPECT_EQ(r.skippedSources, 1);
  EXPECT_EQ(r.sequences, count(shards[0], "SELECT COUNT(*) FROM sequences"));
  EXPECT_EQ(r.patches, count(shards[0], "SELECT COUNT(*) FROM patches"));
  // A labelled, clustered shard: its clusterings left out, its classes kept.
  const std::string labelled = path("labelled.reef");
  writeFileAtomic(labelled, readFile(shards[1]));
  {
    auto p = Project::open(labelled, OpenMode::ReadWrite);
    ClusterOptions co;
    co.clusters = 4;
    clusterProject(*p, co, ctx);
    Curation cur(*p);
    cur.createClass("brain coral", "#ff0000");
  }
  CombineOptions drop;
  drop.noClusterings = true;
  const CombineReport d = combineProjects(path("drop.reef"), {shards[0], labelled}, drop, ctx);
  EXPECT_EQ(d.droppedClusterings, 1);
  EXPECT_EQ(count(path("drop.reef"), "SELECT COUNT(*) FROM clusterings"), 0);
  EXPECT_EQ(count(path("drop.reef"), "SELECT COUNT(*) FROM classes WHERE name = 'brain coral'"), 1);
}

TEST_F(Combine, AModelThatOnlySharesANameStaysApart) {
  // The second shard re-embedded at another input size: another model under the same name.
  const std::string other = path("other.reef");
  writeFileAtomic(other, readFile(shards[1]));
  {
    Database db(other, OpenMode::ReadWrite);
    db.exec("DELETE FROM embeddings; DELETE FROM models;");
  }
  {
    auto p = Project::open(other, OpenMode::ReadWrite);
    EmbedOptions o;
    o.inputSize = 64;
    embedSequences(*p, o, ctx);
  }
  const std::string out = path("two-models.reef");
  const CombineReport r = combineProjects(out, {shards[0], other}, {}, ctx);
  EXPECT_EQ(r.models, 2);
  EXPECT_EQ(r.modelsReused, 0);
  EXPECT_EQ(count(out, "SELECT COUNT(*) FROM models WHERE name = 'classic-v1-2'"), 1);
  EXPECT_EQ(r.embeddings, count(shards[0], "SELECT COUNT(*) FROM embeddings") + count(other, "SELECT COUNT(*) FROM embeddings"));
}

TEST_F(Combine, TrainedModelsWithoutAKeyMatchByTheirWeights) {
  // A trained model has no embedder key: the same weights in two shards are one model, other
  // weights under the same name another.
  const std::string a = path("wa.reef"), b = path("wb.reef"), c = path("wc.reef");
  for (const auto& [file, from, bytes] : {std::tuple<std::string, std::string, std::string>{a, shards[0], "weights-1"},
                                          {b, shards[1], "weights-1"}}) {
    writeFileAtomic(file, readFile(from));
    Database db(file, OpenMode::ReadWrite);
    db.prepare("INSERT INTO models(name, backend, weights, params) VALUES ('weak-head-run1', 'classic-head', ?, '{}')")
        .bindBlob(1, bytes.data(), bytes.size())
        .run();
  }
  CombineReport r = combineProjects(path("same.reef"), {a, b}, {}, ctx);
  EXPECT_EQ(r.models, 2);       // classic-v1 and the trained head, each once
  EXPECT_EQ(r.modelsReused, 2);
  writeFileAtomic(c, readFile(b));
  {
    Database db(c, OpenMode::ReadWrite);
    db.exec("UPDATE models SET weights = x'0102' WHERE name = 'weak-head-run1'");
  }
  r = combineProjects(path("other-weights.reef"), {a, c}, CombineOptions{true, false}, ctx);
  EXPECT_EQ(r.models, 3);
  EXPECT_EQ(count(path("other-weights.reef"), "SELECT COUNT(*) FROM models WHERE name = 'weak-head-run1-2'"), 1);
}

TEST_F(Combine, ImportShardsIntoAnOpenProjectIsOneTransaction) {
  const std::string target = path("target.reef");
  writeFileAtomic(target, readFile(shards[0]));
  auto p = Project::open(target, OpenMode::ReadWrite);
  const std::vector<const char*> tables = {"SELECT COUNT(*) FROM sources", "SELECT COUNT(*) FROM sequences",
                                           "SELECT COUNT(*) FROM patches", "SELECT COUNT(*) FROM jobs"};
  const std::string before = testing::tableSnapshot(*p, tables);
  // The first shard is already in the target: refused, nothing changed.
  EXPECT_NE(errorOf([&] { importShards(*p, {shards[1], shards[0]}, {}, ctx); }).find("is in both"), std::string::npos);
  EXPECT_EQ(testing::tableSnapshot(*p, tables), before);
  const CombineReport r = importShards(*p, {shards[1]}, {}, ctx);
  EXPECT_EQ(r.sequences, count(shards[0], "SELECT COUNT(*) FROM sequences") + count(shards[1], "SELECT COUNT(*) FROM sequences"));
  EXPECT_EQ(p->db().queryInt("SELECT COUNT(*) FROM embeddings"), r.sequences);
}

}  // namespace
}  // namespace reef
