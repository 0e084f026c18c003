#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fstream>
#include <functional>
#include <utility>
#include <vector>

#include "core/project/curation.h"
#include "core/project/demo.h"
#include "core/project/import.h"
#include "core/project/project.h"
#include "core/store/schema.h"
#include "core/synth/synth.h"
#include "core/util/error.h"
#include "core/util/fileio.h"
#include "core/util/job.h"
#include "tests/common/curation_fixture.h"
#include "tests/common/temp_dir.h"

using namespace reef;

namespace {

std::string tempDir() { return reef::scratchDir("reef_project"); }

// A small synthetic reef video shared by the tests of this file.
const std::string& synthVideo() {
  static std::string path = [] {
    std::string dir = tempDir() + "/synth";
    SynthOptions o;
    o.frames = 24;
    o.width = 320;
    o.height = 240;
    SilentJobContext ctx;
    writeSynthDataset(o, dir, ctx);
    return dir + "/reef.avi";
  }();
  return path;
}

// Cancels the job once it has reported `after` progress updates.
class CancelAfter : public JobContext {
 public:
  explicit CancelAfter(int after) : m_after(after) {}
  void report(std::int64_t, std::int64_t, const std::string&) override {
    if (--m_after <= 0) cancel();
  }

 private:
  int m_after;
};

}  // namespace

TEST(Project, CreateOpenAndCount) {
  std::string path = tempDir() + "/p.reef";
  {
    auto p = Project::create(path);
    ProjectInfo i = p->info();
    EXPECT_EQ(i.schemaVersion, kSchemaVersion);
    EXPECT_EQ(i.sources, 0);
    EXPECT_EQ(i.sequences, 0);
  }
  auto p = Project::open(path, OpenMode::ReadOnly);
  EXPECT_EQ(p->info().journal, 0);
  EXPECT_NE(p->info().toJson().dump().find("\"journal_entries\":0"), std::string::npos);
}

TEST(Project, InfoCountsTheCurrentClusteringsReviewAndClasses) {
  // 12 sequences round-robin in 4 clusters (3 each).
  auto p = reef::testing::makeRoundRobinProject(tempDir() + "/info.reef", 12, 4);
  EXPECT_EQ(p->info().currentClusters, 4);
  EXPECT_EQ(p->info().reviewedClusters, 0);
  EXPECT_TRUE(p->info().perClass.empty());
  Curation c(*p);
  const auto rows = c.clusters();
  ASSERT_EQ(rows.size(), 4u);
  c.createClass("coral", "#ff0000");
  const std::int64_t coral = c.lastCreatedClass();
  c.createClass("sand", "#00ff00");
  const std::int64_t sand = c.lastCreatedClass();
  c.assignClass({rows[0].id, rows[1].id}, coral);
  c.assignClass({rows[2].id}, sand);
  c.setReviewed({rows[0].id, rows[2].id}, true);
  c.setJunk({rows[3].id}, true);
  const ProjectInfo i = p->info();
  EXPECT_EQ(i.currentClustering, c.clusteringId());
  EXPECT_EQ(i.currentClusters, 4);
  EXPECT_EQ(i.reviewedClusters, 2);
  EXPECT_EQ(i.junkClusters, 1);
  EXPECT_EQ(i.labelledClusters, 3);
  EXPECT_EQ(i.currentSequences, 12);
  EXPECT_EQ(i.labelledSequences, 9);
  ASSERT_EQ(i.perClass.size(), 2u);
  EXPECT_EQ(i.perClass[0].name, "coral");  // most sequences first
  EXPECT_EQ(i.perClass[0].clusters, 2);
  EXPECT_EQ(i.perClass[0].sequences, 6);
  EXPECT_EQ(i.perClass[1].name, "sand");
  EXPECT_EQ(i.perClass[1].sequences, 3);
  const std::string j = i.toJson().dump();
  EXPECT_NE(j.find("\"reviewed\":2"), std::string::npos) << j;
  EXPECT_NE(j.find("\"class\":\"coral\""), std::string::npos) << j;
}

TEST(Project, RefusesNewerProjectWithoutTouchingIt) {
  std::string path = tempDir() + "/p.reef";
  {
    auto p = Project::create(path);
    p->db().exec("PRAGMA user_version=99");
  }
  std::string before = readFile(path);
  try {
    Project::open(path);
    FAIL() << "opened a newer project";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("newer ReefSearch"), std::string::npos) << e.what();
  }
  EXPECT_EQ(readFile(path), before);
}

TEST(Project, ImportStoresSequencesPatchesAndParameters) {
  std::string path = tempDir() + "/p.reef";
  auto p = Project::create(path);
  SilentJobContext ctx;
  ImportOptions o;
  o.encoding = "png";
  ImportReport r = importSource(*p, synthVideo(), o, ctx);
  EXPECT_FALSE(r.skipped);
  EXPECT_GT(r.stats.sequences, 0);
  ProjectInfo i = p->info();
  EXPECT_EQ(i.sources, 1);
  EXPECT_EQ(i.sequences, r.stats.sequences + r.stats.randomSequences);
  EXPECT_EQ(i.patches, r.stats.patches);
  EXPECT_EQ(i.frames, r.stats.framesRead);
  // Every tracked sequence has at least two patches, in frame order, with 128x128 source boxes
  // (the synthetic video is not downscaled).
  EXPECT_EQ(p->db().queryInt("SELECT count(*) FROM sequences WHERE kind='tracked' AND length < 2"), 0);
  EXPECT_EQ(p->db().queryInt("SELECT count(*) FROM sequences s WHERE length != (SELECT count(*) FROM patches WHERE sequence_id = s.id)"), 0);
  EXPECT_EQ(p->db().queryInt("SELECT count(*) FROM patches WHERE w != 128 OR h != 128"), 0);
  EXPECT_EQ(p->db().queryInt("SELECT count(*) FROM patches a JOIN patches b ON a.sequence_id = b.sequence_id AND b.ord = a.ord + 1 WHERE b.frame_index <= a.frame_index"), 0);
  auto& q = p->db().prepare("SELECT params FROM sources");
  ASSERT_TRUE(q.step());
  EXPECT_NE(q.text(0).find("\"max_distance\""), std::string::npos);
  q.reset();
  // The stored image is the decodable 128x128 patch.
  auto& img = p->db().prepare("SELECT image FROM patches LIMIT 1");
  ASSERT_TRUE(img.step());
  EXPECT_EQ(img.blob(0).size() > 100, true);
  img.reset();
}

TEST(Project, DuplicateSourceChangesNothingUnlessReplace) {
  std::string path = tempDir() + "/p.reef";
  auto p = Project::create(path);
  SilentJobContext ctx;
  ImportOptions o;
  ImportReport first = importSource(*p, synthVideo(), o, ctx);
  std::int64_t patches = p->info().patches;
  ImportReport again = importSource(*p, synthVideo(), o, ctx);
  EXPECT_TRUE(again.skipped);
  EXPECT_EQ(p->info().patches, patches);
  EXPECT_EQ(p->info().sources, 1);
  o.replace = true;
  o.track.randomPerFrame = 0;
  ImportReport replaced = importSource(*p, synthVideo(), o, ctx);
  EXPECT_TRUE(replaced.replaced);
  EXPECT_EQ(p->info().sources, 1);
  EXPECT_EQ(p->info().randomSequences, 0);
  EXPECT_LT(p->info().patches, patches);
}

TEST(Project, CancelLeavesNoHalfSource) {
  std::string path = tempDir() + "/p.reef";
  auto p = Project::create(path);
  SilentJobContext ok;
  importSource(*p, synthVideo(), ImportOptions{}, ok);
  ProjectInfo before = p->info();
  // A second copy of the video under another name, cancelled half way.
  std::string copy = tempDir() + "/copy.avi";
  writeFileAtomic(copy, readFile(synthVideo()));
  CancelAfter cancel(10);
  EXPECT_THROW(importSource(*p, copy, ImportOptions{}, cancel), Cancelled);
  ProjectInfo after = p->info();
  EXPECT_EQ(after.sources, before.sources);
  EXPECT_EQ(after.sequences, before.sequences);
  EXPECT_EQ(after.patches, before.patches);
  EXPECT_FALSE(p->db().inTransaction());
}

TEST(Project, BadSourcesGiveAClearMessageAndWriteNothing) {
  std::string dir = tempDir();
  auto p = Project::create(dir + "/p.reef");
  SilentJobContext ctx;
  std::string corrupt = dir + "/corrupt.mp4";
  { std::ofstream(corrupt) << std::string(20000, 'x'); }
  std::string truncated = dir + "/cut.avi";
  std::string full = readFile(synthVideo());
  writeFileAtomic(truncated, full.substr(0, full.size() / 3));
  std::string empty = dir + "/empty_folder";
  ::mkdir(empty.c_str(), 0755);
  for (const std::string& bad : {corrupt, truncated, empty, dir + "/missing.mp4"}) {
    try {
      importSource(*p, bad, ImportOptions{}, ctx);
      ADD_FAILURE() << "imported " << bad;
    } catch (const Error& e) {
      std::string name = bad.substr(bad.find_last_of('/') + 1);
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  }
  EXPECT_EQ(p->info().sources, 0);
  EXPECT_EQ(p->info().patches, 0);
}

TEST(Project, RecordedJobsKeepTheirOutcome) {
  auto p = Project::create(tempDir() + "/p.reef");
  runRecordedJob(*p, "ok", Json::object(), [] {});
  EXPECT_THROW(runRecordedJob(*p, "bad", Json::object(), [] { throw Error("boom"); }), Error);
  EXPECT_THROW(runRecordedJob(*p, "stop", Json::object(), [] { throw Cancelled(); }), Cancelled);
  EXPECT_EQ(p->db().queryInt("SELECT count(*) FROM jobs WHERE kind='ok' AND status='done'"), 1);
  EXPECT_EQ(p->db().queryInt("SELECT count(*) FROM jobs WHERE kind='bad' AND status='failed' AND message='boom'"), 1);
  EXPECT_EQ(p->db().queryInt("SELECT count(*) FROM jobs WHERE kind='stop' AND status='cancelled'"), 1);
}

TEST(Demo, AnExistingDemoOfAnOlderVersionIsUpgradedNotRefused) {
  std::string dir = tempDir();
  {
    Database db(dir + "/demo.reef", OpenMode::Create);
    db.exec("PRAGMA application_id=" + std::to_string(kApplicationId));
    migrateTo(db, 3);  // what an earlier release wrote
  }
  DemoOptions o;
  SilentJobContext ctx;
  DemoResult r = buildDemo(dir, o, ctx);
  EXPECT_TRUE(r.reused);
  Database db(r.projectPath, OpenMode::ReadOnly);
  EXPECT_EQ(db.queryInt("PRAGMA user_version"), kSchemaVersion);
}

TEST(Demo, BuildsOnceAndReuses) {
  std::string dir = tempDir();
  DemoOptions o;
  o.synth.frames = 16;
  o.synth.width = 320;
  o.synth.height = 240;
  SilentJobContext ctx;
  DemoResult r = buildDemo(dir, o, ctx);
  EXPECT_FALSE(r.reused);
  auto p = Project::open(r.projectPath, OpenMode::ReadOnly);
  EXPECT_EQ(p->info().sources, 1);
  EXPECT_GT(p->info().sequences, 0);
  EXPECT_TRUE(pathExists(r.dataDir + "/masks/000000.png"));
  DemoResult again = buildDemo(dir, o, ctx);
  EXPECT_TRUE(again.reused);
  EXPECT_FALSE(pathExists(dir + "/.demo-building.reef"));
}

// ImportOptions' table nests the frame source's and the tracker's (core/util/options.h): the record
// stored with each source keeps its keys and order, reads back, and a bad field is an OptionError
// naming its key (the CLI words it with its flag: cli_test).
TEST(ImportOptionsTable, RecordKeysRoundTripAndFieldNamedErrors) {
  const ImportOptions d;
  std::string keys;
  const Json record = d.toJson();
  for (const auto& [k, v] : record.members()) keys += k + ",";
  EXPECT_EQ(keys,
            "target_fps,downscale,auto_max_side,max_frames,folder_fps,orb_features,orb_scale_factor,orb_levels,"
            "orb_fast_threshold,max_matches,max_distance,ransac,ransac_threshold,prefer_continuation,patch_size,nms_iou,"
            "min_length,max_length,random_per_frame,random_candidates,seed,encoding,");
  ImportOptions o;
  o.frames.targetFps = 2.5;
  o.frames.maxFrames = 40;
  o.track.orbScaleFactor = 1.5f;
  o.track.ransac = false;
  o.track.seed = 9;
  o.encoding = "png";
  const ImportOptions back = ImportOptions::table().fromJson(Json::parse(o.toJson().dump(), "record"));
  EXPECT_EQ(back.toJson().dump(), o.toJson().dump());
  EXPECT_EQ(back.frames.maxFrames, 40);
  EXPECT_EQ(back.track.orbScaleFactor, 1.5f);
  EXPECT_FALSE(back.track.ransac);
  EXPECT_EQ(back.encoding, "png");
  for (const auto& [field, edit] : std::vector<std::pair<std::string, std::function<void(ImportOptions&)>>>{
           {"target_fps", [](ImportOptions& t) { t.frames.targetFps = -1; }},
           {"max_length", [](ImportOptions& t) { t.track.maxLength = 1; }},
           {"random_candidates", [](ImportOptions& t) { t.track.randomCandidates = 1; }},
           {"encoding", [](ImportOptions& t) { t.encoding = "gif"; }}}) {
    ImportOptions t;
    edit(t);
    try {
      t.check();
      ADD_FAILURE() << field << " passed";
    } catch (const OptionError& e) {
      EXPECT_EQ(e.field(), field) << e.what();
      EXPECT_EQ(std::string(e.what()).rfind(field + " ", 0), 0u) << e.what();
    }
  }
  // The nested structs check on their own too, with the same keys.
  FrameSourceOptions f;
  f.folderFps = 0;
  EXPECT_THROW(f.check(), OptionError);
}
