#include <gtest/gtest.h>
#include <unistd.h>

#include <map>
#include <random>
#include <sstream>

#include "core/project/curation.h"
#include "core/project/project.h"
#include "core/store/database.h"
#include "core/util/error.h"
#include "tests/common/curation_fixture.h"
#include "tests/common/temp_dir.h"

using namespace reef;

namespace {

std::string tempPath() { return reef::scratchDir("reef_curation") + "/p.reef"; }

std::unique_ptr<Project> makeProject(const std::string& path, int n, int k) {
  return reef::testing::makeRoundRobinProject(path, n, k);
}

// Everything an edit can change, as text, for before/after comparisons.
std::string snapshot(Project& p) {
  return reef::testing::tableSnapshot(p, {"SELECT id, name, coalesce(class_id, 0), reviewed, junk, label FROM clusters ORDER BY id",
                                          "SELECT sequence_id, cluster_id FROM cluster_members ORDER BY sequence_id",
                                          "SELECT id, name, color FROM classes ORDER BY id",
                                          "SELECT a, b, kind FROM cluster_links ORDER BY a, b, kind"});
}

void checkInvariants(Project& p, std::int64_t clustering, int sequences) {
  Database& db = p.db();
  // Every sequence in exactly one cluster of the clustering.
  ASSERT_EQ(db.queryInt("SELECT count(*) FROM cluster_members WHERE clustering_id = " + std::to_string(clustering)), sequences);
  ASSERT_EQ(db.queryInt("SELECT count(DISTINCT sequence_id) FROM cluster_members"), sequences);
  // Members point at clusters of the same clustering; no empty clusters.
  ASSERT_EQ(db.queryInt("SELECT count(*) FROM cluster_members m JOIN clusters c ON c.id = m.cluster_id WHERE c.clustering_id != m.clustering_id"), 0);
  ASSERT_EQ(db.queryInt("SELECT count(*) FROM clusters c WHERE NOT EXISTS (SELECT 1 FROM cluster_members m WHERE m.cluster_id = c.id)"), 0);
  // Classes referenced exist.
  ASSERT_EQ(db.queryInt("SELECT count(*) FROM clusters WHERE class_id IS NOT NULL AND class_id NOT IN (SELECT id FROM classes)"), 0);
  ASSERT_EQ(db.queryInt("PRAGMA foreign_key_check"), 0);
}

}  // namespace

TEST(Curation, MergeUndoRedoRoundTrip) {
  auto p = makeProject(tempPath(), 30, 6);
  Curation c(*p);
  auto clusters = c.clusters();
  ASSERT_EQ(clusters.size(), 6u);
  std::string before = snapshot(*p);
  EditResult r = c.merge({clusters[0].id, clusters[1].id, clusters[2].id});
  EXPECT_EQ(r.removedClusters, (std::vector<std::int64_t>{clusters[1].id, clusters[2].id}));
  EXPECT_EQ(c.cluster(clusters[0].id).size, 15);
  EXPECT_EQ(c.clusters().size(), 4u);
  std::string after = snapshot(*p);
  EditResult u = c.undo();
  EXPECT_EQ(snapshot(*p), before);
  EXPECT_EQ(u.addedClusters.size(), 2u);
  c.redo();
  EXPECT_EQ(snapshot(*p), after);
  EXPECT_THROW(c.redo(), Error);
}

// Merging a labelled cluster into an unlabelled one keeps the person's label (it was dropped); with
// two different classes among the merged the target stays without; undo restores all of it.
TEST(Curation, MergeIntoAnUnlabelledTargetKeepsTheOnlyClass) {
  auto p = makeProject(tempPath(), 30, 6);
  Curation c(*p);
  auto cl = c.clusters();
  c.createClass("coral", "#ff0000");
  const std::int64_t coral = c.lastCreatedClass();
  c.createClass("sand", "#00ff00");
  const std::int64_t sand = c.lastCreatedClass();
  c.assignClass({cl[1].id}, coral);
  const std::string before = snapshot(*p);
  c.merge({cl[0].id, cl[1].id});  // target cl[0] has no class
  EXPECT_EQ(c.cluster(cl[0].id).classId, coral);
  c.undo();
  EXPECT_EQ(snapshot(*p), before);
  EXPECT_EQ(c.cluster(cl[0].id).classId, 0);
  c.redo();
  EXPECT_EQ(c.cluster(cl[0].id).classId, coral);
  // Two classes among the merged: no guess.
  c.assignClass({cl[3].id}, coral);
  c.assignClass({cl[4].id}, sand);
  c.merge({cl[2].id, cl[3].id, cl[4].id});
  EXPECT_EQ(c.cluster(cl[2].id).classId, 0);
  // A labelled target keeps its own class.
  c.merge({cl[0].id, cl[5].id});
  EXPECT_EQ(c.cluster(cl[0].id).classId, coral);
  checkInvariants(*p, c.clusteringId(), 30);
}

TEST(Curation, HistorySurvivesReopening) {
  std::string path = tempPath();
  std::string initial, merged;
  {
    auto p = makeProject(path, 20, 5);
    initial = snapshot(*p);
    Curation c(*p);
    auto cl = c.clusters();
    c.merge({cl[0].id, cl[1].id});
    c.createClass("coral", "#ff8800");
    c.assignClass({cl[0].id}, c.lastCreatedClass());
    merged = snapshot(*p);
  }
  auto p = Project::open(path);
  Curation c(*p);
  EXPECT_EQ(snapshot(*p), merged);
  auto h = c.history();
  ASSERT_EQ(h.size(), 3u);
  EXPECT_EQ(h[0].kind, "merge");
  EXPECT_EQ(h[2].kind, "assign");
  c.undo();
  c.undo();
  c.undo();
  EXPECT_EQ(snapshot(*p), initial);
  EXPECT_FALSE(c.canUndo());
  EXPECT_TRUE(c.canRedo());
}

// A page of suggestions confirmed is one edit: one journal entry, undone as a whole also after the
// project was closed (before, one entry per class: a reload split the page into several undos).
TEST(Curation, SeveralClassesAssignedAtOnceAreOneUndoAcrossReopening) {
  std::string path = tempPath();
  std::string initial, assigned;
  {
    auto p = makeProject(path, 30, 6);
    Curation c(*p);
    c.createClass("coral", "#ff8800");
    const auto coral = c.lastCreatedClass();
    c.createClass("sand", "#ffff00");
    const auto sand = c.lastCreatedClass();
    initial = snapshot(*p);
    auto cl = c.clusters();
    EXPECT_THROW(c.assignClasses({{{cl[0].id}, coral}, {{cl[0].id}, sand}}), Error);  // one class per cluster
    EXPECT_THROW(c.assignClasses({{{cl[0].id}, 999}}), Error);
    EXPECT_EQ(snapshot(*p), initial);
    EditResult r = c.assignClasses({{{cl[0].id, cl[1].id}, coral}, {{cl[2].id}, sand}, {{cl[3].id}, coral}});
    EXPECT_GT(r.journalId, 0);
    assigned = snapshot(*p);
    EXPECT_EQ(p->db().queryInt("SELECT count(*) FROM clusters WHERE class_id = " + std::to_string(coral)), 3);
    EXPECT_EQ(p->db().queryInt("SELECT count(*) FROM clusters WHERE class_id = " + std::to_string(sand)), 1);
  }
  auto p = Project::open(path);
  Curation c(*p);
  auto h = c.history();
  ASSERT_EQ(h.size(), 3u);  // two classes created, one assignment
  EXPECT_EQ(h[2].kind, "assign");
  c.undo();
  EXPECT_EQ(snapshot(*p), initial);
  c.redo();
  EXPECT_EQ(snapshot(*p), assigned);
}

TEST(Curation, NewEditAfterUndoDropsTheRedoPath) {
  auto p = makeProject(tempPath(), 12, 4);
  Curation c(*p);
  auto cl = c.clusters();
  c.setReviewed({cl[0].id}, true);
  c.undo();
  ASSERT_TRUE(c.canRedo());
  c.setJunk({cl[1].id}, true);
  EXPECT_FALSE(c.canRedo());
  auto h = c.history();
  ASSERT_EQ(h.size(), 2u);
  EXPECT_EQ(h[0].state, 2);  // dropped, kept for the audit trail
}

TEST(Curation, SplitAndMoveValidateAndRemoveEmptiedClusters) {
  auto p = makeProject(tempPath(), 12, 2);
  Curation c(*p);
  auto cl = c.clusters();
  auto m = c.members(cl[0].id);
  ASSERT_EQ(m.size(), 6u);
  EXPECT_THROW(c.split(cl[0].id, {{m[0], m[1]}, {m[2]}}), Error);                      // not all members
  EXPECT_THROW(c.split(cl[0].id, {{m[0], m[1], m[2]}, {m[2], m[3], m[4], m[5]}}), Error);  // twice
  EditResult s = c.split(cl[0].id, {{m[0], m[1]}, {m[2], m[3]}, {m[4], m[5]}});
  EXPECT_EQ(s.addedClusters.size(), 2u);
  EXPECT_EQ(c.cluster(cl[0].id).size, 2);
  // Move both sequences of the first cluster to a new one: the old one disappears.
  EditResult mv = c.moveSequences({m[0], m[1]}, 0);
  EXPECT_EQ(mv.removedClusters, (std::vector<std::int64_t>{cl[0].id}));
  EXPECT_EQ(mv.addedClusters.size(), 1u);
  EXPECT_THROW(c.cluster(cl[0].id), Error);
  c.undo();
  EXPECT_EQ(c.cluster(cl[0].id).size, 2);
  checkInvariants(*p, c.clusteringId(), 12);
}

TEST(Curation, DeletingAClassIsUndoneWithItsAssignments) {
  auto p = makeProject(tempPath(), 10, 5);
  Curation c(*p);
  auto cl = c.clusters();
  c.createClass("sand", "#e0d090");
  std::int64_t sand = c.lastCreatedClass();
  EXPECT_THROW(c.createClass("sand", "#000000"), Error);
  EXPECT_THROW(c.createClass("x", "red"), Error);
  c.assignClass({cl[0].id, cl[1].id, cl[2].id}, sand);
  std::string assigned = snapshot(*p);
  c.deleteClass(sand);
  EXPECT_EQ(c.cluster(cl[0].id).classId, 0);
  EXPECT_TRUE(c.classes().empty());
  c.undo();
  EXPECT_EQ(snapshot(*p), assigned);
  EXPECT_EQ(c.cluster(cl[2].id).classId, sand);
}

TEST(Curation, LinksRememberNotSameAndRejections) {
  auto p = makeProject(tempPath(), 10, 5);
  Curation c(*p);
  auto cl = c.clusters();
  c.link(cl[3].id, cl[1].id, "not_same");
  EXPECT_TRUE(c.notSame(cl[1].id, cl[3].id));
  EXPECT_FALSE(c.notSame(cl[1].id, cl[2].id));
  c.link(cl[1].id, cl[2].id, "rejected");
  EXPECT_TRUE(c.rejected(cl[2].id, cl[1].id));
  c.undo();
  EXPECT_FALSE(c.rejected(cl[2].id, cl[1].id));
  EXPECT_THROW(c.link(cl[1].id, cl[1].id, "not_same"), Error);
}

TEST(Curation, AFailedEditChangesNothing) {
  auto p = makeProject(tempPath(), 10, 5);
  Curation c(*p);
  std::string before = snapshot(*p);
  EXPECT_THROW(c.merge({c.clusters()[0].id, 999999}), Error);
  EXPECT_THROW(c.assignClass({c.clusters()[0].id}, 4242), Error);
  EXPECT_EQ(snapshot(*p), before);
  EXPECT_FALSE(c.canUndo());
}

// Random merge / split / move / assign / review / undo / redo steps; after every step the
// invariants hold, and undoing everything returns the initial state.
TEST(Curation, RandomEditsKeepInvariantsAndUndoAllRestores) {
  const int n = 60;
  auto p = makeProject(tempPath(), n, 12);
  Curation c(*p);
  const std::string initial = snapshot(*p);
  std::mt19937 rng(7);
  const int steps = 10000;
  for (int step = 0; step < steps; ++step) {
    ASSERT_NO_THROW(reef::testing::randomEditStep(c, rng, step));
    checkInvariants(*p, c.clusteringId(), n);
  }
  while (c.canUndo()) c.undo();
  EXPECT_EQ(snapshot(*p), initial);
}
