#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <random>

#include "core/project/cluster_service.h"
#include "core/project/curation.h"
#include "core/project/project.h"
#include "core/store/database.h"
#include "core/util/error.h"
#include "core/util/job.h"
#include "tests/common/temp_dir.h"

using namespace reef;

namespace {

std::string tempPath() { return reef::scratchDir("reef_clsvc") + "/p.reef"; }

// n sequences in `groups` well separated Gaussian groups of dimension d, embedded under model "m".
std::unique_ptr<Project> makeProject(int n, int groups, int d, std::vector<int>* truth = nullptr) {
  auto p = Project::create(tempPath());
  Database& db = p->db();
  Transaction tx(db);
  db.exec("INSERT INTO sources(id, path, kind, width, height, fps, frame_count) VALUES (1, 'v', 'video', 64, 64, 10, 1)");
  db.exec("INSERT INTO models(id, name, backend) VALUES (1, 'm', 'test')");
  std::mt19937 rng(3);
  std::normal_distribution<float> noise(0.f, 0.05f);
  std::vector<std::vector<float>> centres(static_cast<size_t>(groups), std::vector<float>(static_cast<size_t>(d)));
  for (auto& c : centres)
    for (auto& v : c) v = std::normal_distribution<float>(0.f, 1.f)(rng);
  auto& seq = db.prepare("INSERT INTO sequences(source_id, kind, first_frame, last_frame, length) VALUES (1, 'tracked', 0, 1, 2)");
  auto& emb = db.prepare("INSERT INTO embeddings(sequence_id, model_id, rows, cols, data) VALUES (?, 1, 1, ?, ?)");
  for (int i = 0; i < n; ++i) {
    seq.run();
    std::int64_t id = db.lastInsertId();
    std::vector<float> x = centres[static_cast<size_t>(i % groups)];
    for (auto& v : x) v += noise(rng);
    emb.bind(1, id).bind(2, d).bindBlob(3, x.data(), x.size() * 4).run();
    if (truth) truth->push_back(i % groups);
  }
  tx.commit();
  return p;
}

}  // namespace

TEST(ClusterService, RecoversSeparatedGroupsAndStoresEverything) {
  std::vector<int> truth;
  auto p = makeProject(120, 4, 32, &truth);
  SilentJobContext ctx;
  ClusterOptions o;
  o.clusters = 4;
  ClusterReport r = clusterProject(*p, o, ctx);
  EXPECT_EQ(r.clusters, 4);
  EXPECT_EQ(r.sequences, 120);
  EXPECT_EQ(r.pca, 0);
  EXPECT_EQ(r.smallest, 30);
  EXPECT_EQ(r.largest, 30);
  // Each cluster holds exactly one true group.
  EXPECT_EQ(p->db().queryInt("SELECT count(*) FROM (SELECT cluster_id FROM cluster_members GROUP BY cluster_id "
                             "HAVING count(DISTINCT (sequence_id - 1) % 4) = 1)"), 4);
  EXPECT_EQ(p->db().queryInt("SELECT count(*) FROM clusterings WHERE is_current = 1"), 1);
  EXPECT_EQ(p->db().queryInt("SELECT length(dendrogram) FROM clusterings"), 119 * 4 * 8);
  // A second clustering becomes current; the first stays with its clusters.
  o.clusters = 8;
  ClusterReport r2 = clusterProject(*p, o, ctx);
  EXPECT_EQ(p->db().queryInt("SELECT id FROM clusterings WHERE is_current = 1"), r2.clusteringId);
  EXPECT_EQ(p->db().queryInt("SELECT count(*) FROM clusters WHERE clustering_id = " + std::to_string(r.clusteringId)), 4);
}

// --method micro (core/cluster/micro_ward.h) stores a whole dendrogram and recovers the groups as
// exact Ward does; "auto" stays exact at this size; an unknown method is refused.
TEST(ClusterService, MicroClusterWardRecoversTheGroupsToo) {
  auto p = makeProject(1500, 6, 16);
  SilentJobContext ctx;
  ClusterOptions o;
  o.clusters = 6;
  o.wardMethod = "micro";
  ClusterReport r = clusterProject(*p, o, ctx);
  EXPECT_EQ(r.wardMethod, "micro");
  EXPECT_EQ(r.smallest, 250);
  EXPECT_EQ(r.largest, 250);
  EXPECT_EQ(p->db().queryInt("SELECT count(*) FROM (SELECT cluster_id FROM cluster_members WHERE clustering_id = " +
                             std::to_string(r.clusteringId) + " GROUP BY cluster_id HAVING count(DISTINCT (sequence_id - 1) % 6) = 1)"),
            6);
  EXPECT_EQ(p->db().queryInt("SELECT length(dendrogram) FROM clusterings WHERE id = " + std::to_string(r.clusteringId)),
            1499 * 4 * 8);
  o.wardMethod = "auto";
  EXPECT_EQ(clusterProject(*p, o, ctx).wardMethod, "exact");
  o.wardMethod = "fast";
  EXPECT_THROW(o.check(), Error);
}

TEST(ClusterService, DefaultCountAndAutomaticPca) {
  EXPECT_EQ(defaultClusterCount(2), 2);
  EXPECT_EQ(defaultClusterCount(2421), 122);
  EXPECT_EQ(defaultClusterCount(100000), 1000);
  auto p = makeProject(60, 3, kAutoPcaAbove + 100);
  SilentJobContext ctx;
  ClusterReport r = clusterProject(*p, ClusterOptions{}, ctx);
  EXPECT_EQ(r.pca, 0 < kAutoPcaDims && kAutoPcaDims < kAutoPcaAbove + 100 ? kAutoPcaDims : 0);
  EXPECT_EQ(r.dimensions, kAutoPcaDims);
  EXPECT_EQ(r.clusters, defaultClusterCount(60));
  ClusterOptions off;
  off.pca = 0;
  off.clusters = 3;
  ClusterReport r2 = clusterProject(*p, off, ctx);
  EXPECT_EQ(r2.dimensions, kAutoPcaAbove + 100);
}

TEST(ClusterService, BadInputIsRefusedAndStoresNothing) {
  SilentJobContext ctx;
  {
    auto p = Project::create(tempPath());
    EXPECT_THROW(clusterProject(*p, ClusterOptions{}, ctx), Error);  // no embeddings
  }
  auto p = makeProject(10, 2, 8);
  ClusterOptions tooMany;
  tooMany.clusters = 11;
  EXPECT_THROW(clusterProject(*p, tooMany, ctx), Error);
  ClusterOptions both;
  both.clusters = 2;
  both.height = 1.0;
  EXPECT_THROW(both.check(), Error);
  ClusterOptions missing;
  missing.model = "nope";
  EXPECT_THROW(clusterProject(*p, missing, ctx), Error);
  // A NaN embedding names its sequence.
  float nan = std::nanf("");
  auto& s = p->db().prepare("UPDATE embeddings SET data = ? WHERE sequence_id = 3");
  std::vector<float> bad(8, nan);
  s.bindBlob(1, bad.data(), 32).run();
  try {
    clusterProject(*p, ClusterOptions{}, ctx);
    FAIL() << "clustered NaN";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("sequence 3"), std::string::npos) << e.what();
  }
  EXPECT_EQ(p->db().queryInt("SELECT count(*) FROM clusterings"), 0);
}

TEST(ClusterService, SplitProposalSeparatesMixedMembers) {
  auto p = makeProject(40, 2, 16);
  SilentJobContext ctx;
  ClusterOptions one;
  one.clusters = 1;
  clusterProject(*p, one, ctx);
  Curation c(*p);
  auto clusters = c.clusters();
  ASSERT_EQ(clusters.size(), 1u);
  auto groups = proposeSplit(*p, c, clusters[0].id, 2);
  ASSERT_EQ(groups.size(), 2u);
  for (const auto& g : groups) {
    ASSERT_EQ(g.size(), 20u);
    for (auto s : g) EXPECT_EQ((s - 1) % 2, (g[0] - 1) % 2);  // one true group each
  }
  c.split(clusters[0].id, groups);
  EXPECT_EQ(c.clusters().size(), 2u);
  // Atypical first: the ordering puts a far-off member first.
  auto order = orderByAtypicality(*p, c, c.members(c.clusters()[0].id));
  EXPECT_EQ(order.size(), 20u);
  EXPECT_THROW(proposeSplit(*p, c, c.clusters()[0].id, 50), Error);
}

TEST(ClusterService, ReclusteringInheritsEveryLabel) {
  // 120 sequences in 4 true groups, clustered into 4, the person names groups 0 and 1 (and, by
  // mistake, labels one sequence of group 2 as class A); a re-cluster into 8 must keep every label.
  std::vector<int> truth;
  auto p = makeProject(120, 4, 32, &truth);
  SilentJobContext ctx;
  ClusterOptions o;
  o.clusters = 4;
  const ClusterReport first = clusterProject(*p, o, ctx);
  Database& db = p->db();
  db.exec("INSERT INTO classes(id, name) VALUES (1, 'A'), (2, 'B')");
  // Sequence ids are 1-based: group = (id - 1) % 4. Label the clusters holding sequences 1 and 2.
  auto clusterOf = [&](std::int64_t clustering, std::int64_t seq) {
    return db.queryInt("SELECT cluster_id FROM cluster_members WHERE clustering_id = ? AND sequence_id = ?", clustering, seq);
  };
  db.prepare("UPDATE clusters SET class_id = 1, reviewed = 1 WHERE id = ?").bind(1, clusterOf(first.clusteringId, 1)).run();
  db.prepare("UPDATE clusters SET class_id = 2, reviewed = 1 WHERE id = ?").bind(1, clusterOf(first.clusteringId, 2)).run();
  // A conflicting label: sequence 3 (group 2) moved into class A's cluster.
  db.prepare("UPDATE cluster_members SET cluster_id = ? WHERE clustering_id = ? AND sequence_id = 3")
      .bind(1, clusterOf(first.clusteringId, 1)).bind(2, first.clusteringId).run();
  // And a labelled sequence without an embedding (e.g. an imported patch not yet embedded).
  db.exec("INSERT INTO sequences(id, source_id, kind, first_frame, last_frame, length) VALUES (500, 1, 'tracked', 0, 0, 1)");
  db.prepare("INSERT INTO cluster_members(clustering_id, sequence_id, cluster_id) VALUES (?, 500, ?)")
      .bind(1, first.clusteringId).bind(2, clusterOf(first.clusteringId, 2)).run();
  const std::int64_t labelled =
      db.queryInt("SELECT count(*) FROM cluster_members m JOIN clusters c ON c.id = m.cluster_id WHERE m.clustering_id = ? "
                  "AND c.class_id IS NOT NULL", first.clusteringId);
  EXPECT_EQ(labelled, 30 + 30 + 1 + 1);
  o.clusters = 8;
  const ClusterReport second = clusterProject(*p, o, ctx);
  ASSERT_FALSE(second.inherited.isNull());
  EXPECT_EQ(second.inherited["labelled_sequences"].asInt(), labelled);
  EXPECT_EQ(second.inherited["kept"].asInt(), labelled);
  EXPECT_EQ(second.inherited["not_embedded"].asInt(), 1);
  EXPECT_EQ(second.inherited["conflicts_split_off"].asInt(), 1);  // sequence 3 sits among group 2's, unlabelled
  // It keeps class A in a cluster of its own, flagged for review.
  EXPECT_EQ(db.queryInt("SELECT count(*) FROM clusters c JOIN cluster_members m ON m.cluster_id = c.id WHERE "
                        "c.clustering_id = ? AND m.sequence_id = 3 AND c.class_id = 1 AND c.reviewed = 0 AND c.name = "
                        "'conflict: check the class'",
                        second.clusteringId),
            1);
  // Every labelled sequence has its class in the new clustering.
  EXPECT_EQ(db.queryInt("SELECT count(*) FROM cluster_members a JOIN clusters ca ON ca.id = a.cluster_id JOIN "
                        "cluster_members b ON b.sequence_id = a.sequence_id JOIN clusters cb ON cb.id = b.cluster_id WHERE "
                        "a.clustering_id = ? AND b.clustering_id = ? AND ca.class_id IS NOT NULL AND cb.class_id IS "
                        "ca.class_id",
                        first.clusteringId, second.clusteringId),
            labelled);
  // Clusters made only of group-0 sequences (all labelled A before) come reviewed; the second pass
  // has only the conflict's neighbourhood and unlabelled groups left to look at.
  EXPECT_GT(second.inherited["clusters_reviewed"].asInt(), 0);
  EXPECT_EQ(db.queryInt("SELECT count(*) FROM cluster_members m JOIN clusters c ON c.id = m.cluster_id WHERE "
                        "m.clustering_id = ? AND c.class_id = 1 AND c.reviewed = 1 AND (m.sequence_id - 1) % 4 = 0",
                        second.clusteringId),
            30);
  // --no-inherit: a plain clustering.
  o.inherit = false;
  const ClusterReport third = clusterProject(*p, o, ctx);
  EXPECT_TRUE(third.inherited.isNull());
  EXPECT_EQ(db.queryInt("SELECT count(*) FROM clusters WHERE clustering_id = ? AND class_id IS NOT NULL", third.clusteringId), 0);
}
