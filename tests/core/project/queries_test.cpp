// The typed reads the GUI's widgets use instead of SQL (core/project/queries.h), against the rows a
// test writes itself.
#include <gtest/gtest.h>

#include <filesystem>

#include "tests/common/curation_fixture.h"
#include "core/project/curation.h"
#include "core/project/project.h"
#include "core/project/queries.h"
#include "core/store/database.h"

namespace reef {
namespace {

namespace fs = std::filesystem;

class QueriesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = fs::temp_directory_path() / ("reef-queries-" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    path = (dir / "q.reef").string();
    // 9 sequences round-robin in 3 clusters: cluster k holds sequences k+1, k+4, k+7.
    p = testing::makeRoundRobinProject(path, 9, 3);
    Database& db = p->db();
    Transaction tx(db);
    db.exec("INSERT INTO sources(id, path, kind, width, height, fps, frame_count, frames_read) VALUES "
            "(2, '/data/b.mp4', 'video', 320, 240, 25, 50, 48)");
    auto& s = db.prepare("INSERT INTO sequences(source_id, kind, first_frame, last_frame, length) VALUES (2, 'tracked', 7, 11, 5)");
    s.run();
    extraSeq = db.lastInsertId();
    // Two patches per sequence, stored in reverse order of ord, with distinct bytes.
    auto& pa = db.prepare("INSERT INTO patches(sequence_id, ord, frame_index, x, y, w, h, encoding, image) "
                          "VALUES (?, ?, 0, 0, 0, 8, 8, 'png', ?)");
    for (std::int64_t seq = 1; seq <= extraSeq; ++seq)
      for (int ord : {1, 0}) {
        const std::string bytes = "img-" + std::to_string(seq) + "-" + std::to_string(ord);
        pa.bind(1, seq).bind(2, ord).bindBlob(3, bytes.data(), bytes.size()).run();
        patchOf[{seq, ord}] = db.lastInsertId();
      }
    db.exec("INSERT INTO models(id, name, backend) VALUES (1, 'classic-v1', 'classic'), (2, 'weak-1', 'classic')");
    db.exec("UPDATE models SET parent_id = 1, params = '{\"training\":{\"best_epoch\":3}}' WHERE id = 2");
    auto& e = db.prepare("INSERT INTO embeddings(sequence_id, model_id, rows, cols, data) VALUES (?, ?, 1, 1, x'00000000')");
    for (std::int64_t seq = 1; seq <= 9; ++seq) e.bind(1, seq).bind(2, 1).run();   // the old model: 9
    for (std::int64_t seq = 1; seq <= 4; ++seq) e.bind(1, seq).bind(2, 2).run();   // the newest: 4
    db.exec("INSERT INTO train_runs(id, key, state, params, epoch, best_epoch, curve) VALUES "
            "(1, 'a', 'unfinished', '{\"options\":{\"mode\":\"weak\"}}', 2, 1, '[{\"epoch\":0},{\"epoch\":1},{\"epoch\":2}]'),"
            "(2, 'b', 'done', '{}', 5, 4, '[]'),"
            "(3, 'c', 'unfinished', '{\"options\":{\"mode\":\"clusters\"}}', 1, 1, '[{\"epoch\":0}]')");
    tx.commit();
  }
  void TearDown() override {
    p.reset();
    fs::remove_all(dir);
  }
  fs::path dir;
  std::string path;
  std::unique_ptr<Project> p;
  std::int64_t extraSeq = 0;
  std::map<std::pair<std::int64_t, int>, std::int64_t> patchOf;
};

TEST_F(QueriesTest, SourcesWithTheirSequenceCounts) {
  const auto rows = listSources(*p);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].id, 1);
  EXPECT_EQ(rows[0].sequences, 9);
  EXPECT_EQ(rows[1].path, "/data/b.mp4");
  EXPECT_EQ(rows[1].width, 320);
  EXPECT_EQ(rows[1].height, 240);
  EXPECT_DOUBLE_EQ(rows[1].fps, 25);
  EXPECT_EQ(rows[1].frameCount, 50);
  EXPECT_EQ(rows[1].framesRead, 48);
  EXPECT_EQ(rows[1].sequences, 1);
  SourceRow r;
  ASSERT_TRUE(findSource(*p, 2, &r));
  EXPECT_EQ(r.kind, "video");
  EXPECT_EQ(r.import, "");  // not labelled patches of an import
  EXPECT_FALSE(findSource(*p, 99, &r));
}

TEST_F(QueriesTest, SequencesAndPatches) {
  EXPECT_EQ(sequenceLength(*p, extraSeq), 5);
  EXPECT_EQ(sequenceLength(*p, 999), 0);
  EXPECT_EQ(firstPatchOfSequence(*p, 4), (patchOf[{4, 0}]));
  EXPECT_EQ(firstPatchOfSequence(*p, 999), 0);
  const auto bytes = patchImage(*p, patchOf[{3, 1}]);
  EXPECT_EQ(std::string(bytes.begin(), bytes.end()), "img-3-1");
  EXPECT_TRUE(patchImage(*p, 12345).empty());
}

TEST_F(QueriesTest, ClustersTheirTilesAndRepresentatives) {
  Curation c(*p);
  const auto clusters = c.clusters();
  ASSERT_EQ(clusters.size(), 3u);
  EXPECT_EQ(currentClusteringId(*p), c.clusteringId());
  const auto firsts = firstPatchesByCluster(*p, c.clusteringId());
  ASSERT_EQ(firsts.size(), 3u);
  for (const auto& row : clusters) {
    const auto members = c.members(row.id);
    ASSERT_EQ(firsts.at(row.id).size(), members.size());
    for (std::size_t i = 0; i < members.size(); ++i) EXPECT_EQ(firsts.at(row.id)[i], (patchOf[{members[i], 0}]));
    const auto reps = representativePatches(*p, row.id, 2);
    ASSERT_EQ(reps.size(), 2u);  // members 0 and 1 of 3 (offsets 0 and 3/2)
    EXPECT_EQ(reps[0], (patchOf[{members[0], 0}]));
    EXPECT_EQ(reps[1], (patchOf[{members[1], 0}]));
    EXPECT_EQ(representativePatches(*p, row.id, 10).size(), 3u);
  }
  // Tiles: the clusters in the order given, sequences by id, patches by ord.
  const std::vector<std::int64_t> order = {clusters[2].id, clusters[0].id};
  const auto tiles = sequenceTiles(*p, order);
  ASSERT_EQ(tiles.size(), 6u);
  EXPECT_EQ(tiles[0].cluster, clusters[2].id);
  EXPECT_EQ(tiles[3].cluster, clusters[0].id);
  EXPECT_LT(tiles[0].id, tiles[1].id);
  for (const auto& t : tiles) {
    EXPECT_EQ(t.source, "v.mp4");
    ASSERT_EQ(t.patches.size(), 2u);
    EXPECT_EQ(t.patches[0], (patchOf[{t.id, 0}]));
    EXPECT_EQ(t.patches[1], (patchOf[{t.id, 1}]));
  }
  EXPECT_TRUE(sequenceTiles(*p, {}).empty());
}

TEST_F(QueriesTest, ClusteringInputIsTheNewestModelsSequences) {
  // `cluster` without --model takes the newest embedding's model: 4 sequences, not the 9 of all models.
  const ClusteringInput in = clusteringInput(*p);
  EXPECT_EQ(in.modelId, 2);
  EXPECT_EQ(in.model, "weak-1");
  EXPECT_EQ(in.sequences, 4);
  p->db().exec("DELETE FROM embeddings");
  EXPECT_EQ(clusteringInput(*p).modelId, 0);
  EXPECT_EQ(clusteringInput(*p).sequences, 0);
}

TEST_F(QueriesTest, ModelsAndTrainRuns) {
  const auto models = listModels(*p);
  ASSERT_EQ(models.size(), 2u);
  EXPECT_EQ(models[0].parentId, 0);
  EXPECT_EQ(models[1].parentId, 1);
  EXPECT_EQ(models[1].name, "weak-1");
  EXPECT_FALSE(models[0].trained);
  EXPECT_TRUE(models[1].trained);  // its params hold the run
  // A head trained on imported labels alone has no parent row (its start, classic-v1, was never
  // stored): it is trained by its params, not by a parent; a stored-embeddings row is not.
  p->db().exec("INSERT INTO models(id, name, backend, params) VALUES (7, 'weak-head-run4', 'classic', "
               "'{\"backend\":\"classic\",\"training\":{\"options\":{}}}')");
  p->db().exec("INSERT INTO models(id, name, backend, params) VALUES (8, 'outside', 'synthetic', '{}')");
  const auto more = listModels(*p);
  ASSERT_EQ(more.size(), 4u);
  EXPECT_EQ(more[2].parentId, 0);
  EXPECT_TRUE(more[2].trained);
  EXPECT_FALSE(more[3].trained);
  const auto runs = unfinishedTrainRuns(*p);
  ASSERT_EQ(runs.size(), 2u);  // the done one is left out, newest first
  EXPECT_EQ(runs[0].id, 3);
  EXPECT_EQ(runs[0].params["options"]["mode"].asString(), "clusters");
  EXPECT_EQ(runs[1].epoch, 2);
  TrainRunRow r;
  ASSERT_TRUE(findTrainRun(*p, 1, &r));
  EXPECT_EQ(r.bestEpoch, 1);
  EXPECT_EQ(r.curve.items().size(), 3u);
  EXPECT_FALSE(findTrainRun(*p, 42, &r));
}

TEST_F(QueriesTest, SessionTimeDataVersionAndCheckpoint) {
  EXPECT_EQ(curationSeconds(*p), 0);
  storeCurationSeconds(*p, 125);
  storeCurationSeconds(*p, 130);  // replaces
  EXPECT_EQ(curationSeconds(*p), 130);
  holdWalCheckpoints(*p);
  EXPECT_EQ(p->db().queryInt("PRAGMA wal_autocheckpoint"), 0);
  const std::int64_t v = dataVersion(*p);
  EXPECT_EQ(dataVersion(*p), v);  // own writes and reads do not move it
  {
    auto other = Project::open(path);
    storeCurationSeconds(*other, 7);
  }
  EXPECT_NE(dataVersion(*p), v);  // another connection committed
  EXPECT_EQ(curationSeconds(*p), 7);
  EXPECT_TRUE(checkpointWal(path));
  EXPECT_FALSE(checkpointWal((dir / "missing.reef").string()));
}

}  // namespace
}  // namespace reef
