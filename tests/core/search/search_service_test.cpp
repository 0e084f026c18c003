// Exemplars and searches stored in a project (core/project/search_service): every way to add one,
// list/reorder/weight/negative/remove with dense ranks, refusals that change nothing, and an engine
// opened from the project equal to one built by hand.
#include "core/project/search_service.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include <sys/stat.h>

#include <fstream>

#include "core/embed/classic.h"
#include "tests/common/model_fixture.h"
#include "core/project/project.h"
#include "core/store/database.h"
#include "core/store/schema.h"
#include "core/util/error.h"
#include "core/util/fileio.h"
#include "search_test_util.h"

namespace reef {
namespace {

class SearchServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = test::tempDir("service");
    frames = dir + "/frames";
    ASSERT_EQ(::mkdir(frames.c_str(), 0755), 0);
    for (int i = 0; i < 3; ++i) {
      cv::Mat f = test::seabed({i * 40, 0}, {320, 240});
      if (i == 1) test::oddPatch().copyTo(f(cv::Rect(100, 60, 128, 128)));
      cv::imwrite(frames + "/img" + std::to_string(i) + ".png", f);
    }
    project = Project::create(dir + "/p.reef");
    Database& db = project->db();
    db.exec("INSERT INTO sources(id, path, kind, width, height, fps, frame_count) VALUES (1, '" + frames +
            "', 'image_folder', 320, 240, 10, 3)");
    db.exec("INSERT INTO sequences(id, source_id, kind, first_frame, last_frame, length) VALUES (1, 1, 'tracked', 0, 2, 3)");
    for (int i = 0; i < 3; ++i) {
      cv::Mat f = cv::imread(frames + "/img" + std::to_string(i) + ".png");
      std::vector<unsigned char> png;
      cv::imencode(".png", f(cv::Rect(100, 60, 128, 128)), png);
      auto& ins = db.prepare(
          "INSERT INTO patches(id, sequence_id, ord, frame_index, x, y, w, h, encoding, image) "
          "VALUES (?, 1, ?, ?, 100, 60, 128, 128, 'png', ?)");
      ins.bind(1, 10 + i).bind(2, i).bind(3, i).bindBlob(4, png.data(), png.size());
      ins.run();
    }
  }

  std::vector<std::int64_t> ids(const std::string& search = "default") {
    std::vector<std::int64_t> v;
    for (const auto& e : listExemplars(*project, search)) v.push_back(e.id);
    return v;
  }
  std::int64_t count() { return project->db().queryInt("SELECT count(*) FROM exemplars"); }

  std::string dir, frames;
  std::unique_ptr<Project> project;
};

TEST_F(SearchServiceTest, AddFromPatchSequenceSourceBoxAndFiles) {
  const auto p = addPatchExemplar(*project, "default", 10);
  const auto seq = addSequenceExemplars(*project, "default", 1);  // the middle patch: 11
  ASSERT_EQ(seq.size(), 1u);
  EXPECT_EQ(getExemplar(*project, seq[0]).patchId, 11);
  const auto all = addSequenceExemplars(*project, "other", 1, true);
  EXPECT_EQ(all.size(), 3u);
  ExemplarAdd neg;
  neg.negative = true;
  neg.weight = 0.5;
  neg.label = "sand, not this";
  const auto box = addSourceBoxExemplar(*project, "default", 1, 2, cv::Rect(10, 100, 200, 100), neg);
  // Any image file, and a frame of any video file.
  const std::string still = dir + "/still.jpg";
  cv::imwrite(still, test::seabed({900, 900}, {300, 200}));
  const auto file = addFileBoxExemplar(*project, "default", still, 0, cv::Rect(50, 50, 96, 96));
  const std::string video = dir + "/clip.avi";
  {
    cv::VideoWriter w(video, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10, cv::Size(320, 240));
    ASSERT_TRUE(w.isOpened());
    for (int i = 0; i < 6; ++i) w.write(test::seabed({i * 30, 500}, {320, 240}));
  }
  const auto vid = addFileBoxExemplar(*project, "default", video, 4, cv::Rect(0, 0, 128, 128));

  auto list = listExemplars(*project, "default");
  ASSERT_EQ(list.size(), 5u);
  EXPECT_EQ(ids(), (std::vector<std::int64_t>{p, seq[0], box, file, vid}));
  for (int i = 0; i < 5; ++i) EXPECT_EQ(list[i].rank, i + 1);
  EXPECT_EQ(list[0].origin, ExemplarOrigin::Patch);
  EXPECT_EQ(list[0].sourceId, 1);
  EXPECT_EQ(list[0].box, cv::Rect(100, 60, 128, 128));
  EXPECT_EQ(list[2].origin, ExemplarOrigin::SourceFrame);
  EXPECT_TRUE(list[2].negative);
  EXPECT_DOUBLE_EQ(list[2].weight, 0.5);
  EXPECT_EQ(list[2].label, "sand, not this");
  EXPECT_EQ(list[2].frameIndex, 2);
  EXPECT_EQ(list[3].origin, ExemplarOrigin::File);
  EXPECT_EQ(list[3].filePath, still);
  EXPECT_EQ(list[4].frameIndex, 4);
  // Images: the patch as stored, boxes resized to multiples of 32 (200x100 -> 128x64).
  EXPECT_EQ(loadExemplarImage(*project, list[0]).size(), cv::Size(128, 128));
  EXPECT_EQ(loadExemplarImage(*project, list[2]).size(), cv::Size(128, 64));
  EXPECT_EQ(loadExemplarImage(*project, list[3]).size(), cv::Size(128, 128));
  // The stored crop survives the file going away.
  ASSERT_EQ(std::remove(still.c_str()), 0);
  EXPECT_EQ(loadExemplarImage(*project, list[3]).size(), cv::Size(128, 128));
  EXPECT_EQ(listSearches(*project), (std::vector<std::string>{"default", "other"}));
  EXPECT_EQ(project->info().exemplars, 8);
}

TEST_F(SearchServiceTest, RankEditsKeepRanksDense) {
  std::vector<std::int64_t> e;
  for (int i = 0; i < 4; ++i) e.push_back(addPatchExemplar(*project, "s", 10 + (i % 3)));
  moveExemplar(*project, e[3], 1);
  EXPECT_EQ(ids("s"), (std::vector<std::int64_t>{e[3], e[0], e[1], e[2]}));
  moveExemplar(*project, e[3], 4);
  EXPECT_EQ(ids("s"), (std::vector<std::int64_t>{e[0], e[1], e[2], e[3]}));
  reorderExemplars(*project, "s", {e[2], e[0], e[3], e[1]});
  EXPECT_EQ(ids("s"), (std::vector<std::int64_t>{e[2], e[0], e[3], e[1]}));
  removeExemplar(*project, e[0]);
  auto list = listExemplars(*project, "s");
  ASSERT_EQ(list.size(), 3u);
  EXPECT_EQ(project->db().queryInt("SELECT max(rank) FROM exemplars WHERE search = 's'"), 3);
  ExemplarAdd at2;
  at2.rank = 2;
  const auto ins = addPatchExemplar(*project, "s", 10, at2);
  EXPECT_EQ(ids("s"), (std::vector<std::int64_t>{e[2], ins, e[3], e[1]}));
  setExemplarWeight(*project, ins, 2.5);
  setExemplarNegative(*project, ins, true);
  setExemplarLabel(*project, ins, "hello");
  Exemplar x = getExemplar(*project, ins);
  EXPECT_DOUBLE_EQ(x.weight, 2.5);
  EXPECT_TRUE(x.negative);
  EXPECT_EQ(x.label, "hello");
  setExemplarNegative(*project, ins, false);
  EXPECT_FALSE(getExemplar(*project, ins).negative);
  // Refusals change nothing.
  const auto before = ids("s");
  EXPECT_THROW(moveExemplar(*project, ins, 9), Error);
  EXPECT_THROW(reorderExemplars(*project, "s", {e[2], ins}), Error);
  EXPECT_THROW(reorderExemplars(*project, "s", {e[2], ins, e[3], e[3]}), Error);
  EXPECT_THROW(setExemplarWeight(*project, ins, 0), Error);
  EXPECT_THROW(setExemplarWeight(*project, 999, 1), Error);
  EXPECT_THROW(removeExemplar(*project, 999), Error);
  ExemplarAdd far;
  far.rank = 9;
  EXPECT_THROW(addPatchExemplar(*project, "s", 10, far), Error);
  EXPECT_EQ(ids("s"), before);
  EXPECT_DOUBLE_EQ(getExemplar(*project, ins).weight, 2.5);
  deleteSearch(*project, "s");
  EXPECT_TRUE(ids("s").empty());
  EXPECT_THROW(deleteSearch(*project, "s"), Error);
}

TEST_F(SearchServiceTest, BadBoxesAndFilesAreRefusedAndNothingIsWritten) {
  try {
    addSourceBoxExemplar(*project, "default", 1, 0, cv::Rect(10, 10, 20, 90));
    FAIL() << "expected reef::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("smaller than one descriptor cell"), std::string::npos) << e.what();
  }
  EXPECT_THROW(addSourceBoxExemplar(*project, "default", 1, 7, cv::Rect(0, 0, 64, 64)), Error);  // 3 frames only
  EXPECT_THROW(addSourceBoxExemplar(*project, "default", 5, 0, cv::Rect(0, 0, 64, 64)), Error);  // no source 5
  EXPECT_THROW(addPatchExemplar(*project, "default", 77), Error);
  EXPECT_THROW(addSequenceExemplars(*project, "default", 9), Error);
  const std::string broken = dir + "/broken.png";
  std::ofstream(broken) << "garbage";
  try {
    addFileBoxExemplar(*project, "default", broken, 0, cv::Rect(0, 0, 64, 64));
    FAIL() << "expected reef::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("broken.png"), std::string::npos) << e.what();
  }
  // A video that ends before the frame asked for.
  const std::string video = dir + "/short.avi";
  {
    cv::VideoWriter w(video, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10, cv::Size(160, 120));
    for (int i = 0; i < 3; ++i) w.write(test::seabed({i, 0}, {160, 120}));
  }
  try {
    addFileBoxExemplar(*project, "default", video, 10, cv::Rect(0, 0, 64, 64));
    FAIL() << "expected reef::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("short.avi"), std::string::npos) << e.what();
  }
  const std::string still = dir + "/s.png";
  cv::imwrite(still, test::seabed({0, 0}, {100, 100}));
  EXPECT_THROW(addFileBoxExemplar(*project, "default", still, 1, cv::Rect(0, 0, 64, 64)), Error);  // frame 1 of a still
  EXPECT_THROW(addFileBoxExemplar(*project, "default", still, 0, cv::Rect(80, 80, 64, 64)), Error);  // clipped to 20
  ExemplarAdd bad;
  bad.weight = -1;
  EXPECT_THROW(addPatchExemplar(*project, "default", 10, bad), Error);
  EXPECT_EQ(count(), 0);
}

TEST_F(SearchServiceTest, SettingsAndAnEngineFromTheProject) {
  SearchSettings s = searchSettings(*project, "odd");
  EXPECT_EQ(s.name, "odd");
  EXPECT_EQ(s.fit, FitMode::Letterbox);
  EXPECT_EQ(s.centre, Centre::Frame);  // a new search
  s.rankRule = "linear";
  s.centre = Centre::None;
  s.negativeGain = 0.25;
  s.fit = FitMode::Squash;
  s.holdSeconds = 4;
  setSearchSettings(*project, s);
  SearchSettings t = searchSettings(*project, "odd");
  EXPECT_EQ(t.rankRule, "linear");
  EXPECT_DOUBLE_EQ(t.negativeGain, 0.25);
  EXPECT_EQ(t.fit, FitMode::Squash);
  EXPECT_DOUBLE_EQ(t.holdSeconds, 4);
  EXPECT_EQ(t.centre, Centre::None);
  // A row saved before centring existed (params without it) keeps the raw cosine.
  t.centre = Centre::Frame;
  setSearchSettings(*project, t);
  EXPECT_EQ(searchSettings(*project, "odd").centre, Centre::Frame);
  project->db().prepare("UPDATE searches SET params = '{}' WHERE name = 'odd'").run();
  EXPECT_EQ(searchSettings(*project, "odd").centre, Centre::None);
  SearchSettings bad = t;
  bad.size = 500;
  EXPECT_THROW(setSearchSettings(*project, bad), Error);
  EXPECT_EQ(searchSettings(*project, "odd").size, 512);
  // A model is stored only when the project has it and can describe with it; the refusal names the
  // project's models and keeps the stored choice.
  test::insertClassicHeadModel(project->db(), "taught", test::randomClassicHead(2));
  project->db().exec("INSERT INTO models(name, backend, params) VALUES ('stored-only', 'synthetic', '{}')");
  SearchSettings typo = searchSettings(*project, "odd");
  typo.model = "taugt";
  try {
    setSearchSettings(*project, typo);
    ADD_FAILURE() << "an unknown model was stored";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("taught"), std::string::npos) << e.what();
  }
  typo.model = "stored-only";
  EXPECT_THROW(setSearchSettings(*project, typo), Error);
  EXPECT_EQ(searchSettings(*project, "odd").model, "");
  typo.model = "taught";
  setSearchSettings(*project, typo);
  EXPECT_EQ(searchSettings(*project, "odd").model, "taught");
  EXPECT_EQ(resolveSearchModel(*project, "odd").name, "taught");
  EXPECT_EQ(searchModelNamed(*project, "").name, "classic-v1");  // no clustering: classic
  typo.model.clear();
  setSearchSettings(*project, typo);
  EXPECT_EQ(SearchSettings::fromJson(t.toJson()).toJson().dump(), t.toJson().dump());
  // The stored row keeps its text through the option table; a bad field is named by its key.
  EXPECT_EQ(SearchSettings().toJson().dump(),
            "{\"name\":\"default\",\"rank_rule\":\"inverse\",\"negative_gain\":1,\"fit\":\"letterbox\",\"size\":512,"
            "\"exemplar_size\":128,\"model\":\"\",\"hold_seconds\":10,\"centre\":\"frame\"}");
  try {
    bad.check();
    ADD_FAILURE() << "size 500 passed";
  } catch (const OptionError& e) {
    EXPECT_EQ(e.field(), "size");
    EXPECT_STREQ(e.what(), "size must be a multiple of 32 in [128, 4096], got 500");
  }
  bad = t;
  bad.exemplarSize = 1024;
  EXPECT_THROW(bad.check(), OptionError);
  bad = t;
  bad.rankRule = "log";
  EXPECT_THROW(SearchSettings::fromJson(bad.toJson()), OptionError);

  EXPECT_THROW(openSearchEngine(*project, "odd"), Error);  // no exemplars yet
  const auto a = addPatchExemplar(*project, "odd", 11);
  ExemplarAdd neg;
  neg.negative = true;
  addSourceBoxExemplar(*project, "odd", 1, 0, cv::Rect(200, 100, 100, 100), neg);
  ExemplarAdd second;
  second.weight = 3;
  addSourceBoxExemplar(*project, "odd", 1, 2, cv::Rect(0, 0, 128, 128), second);
  // No clustering: the plain classic model.
  SearchModel m = resolveSearchModel(*project, "odd");
  EXPECT_EQ(m.modelId, 0);
  EXPECT_EQ(m.name, "classic-v1");
  EXPECT_THROW(resolveSearchModel(*project, "odd", "no-such-model"), Error);
  auto engine = openSearchEngine(*project, "odd");
  // By hand: ranks 1 (a), 3 (second) among positives -> linear weights 1 and 1/2, times user weights.
  auto backend = std::make_shared<ClassicBackend>();
  SearchSpec spec = loadSearchSpec(*project, "odd");
  ASSERT_EQ(spec.exemplars.size(), 3u);
  EXPECT_EQ(spec.exemplars[0].id, a);
  EXPECT_DOUBLE_EQ(spec.fusionWeights[0], 1.0);
  EXPECT_DOUBLE_EQ(spec.fusionWeights[1], 1.0);  // the only negative
  EXPECT_DOUBLE_EQ(spec.fusionWeights[2], 3.0 * 0.5);
  EngineSettings es;
  es.fit = FitMode::Squash;
  es.negativeGain = 0.25;
  es.centre = Centre::None;  // the row's params were emptied above
  SearchEngine byHand(backend,
                      describeExemplars(*backend, {{loadExemplarImage(*project, spec.exemplars[0]), 1.0, false, ""},
                                                   {loadExemplarImage(*project, spec.exemplars[1]), 1.0, true, ""},
                                                   {loadExemplarImage(*project, spec.exemplars[2]), 1.5, false, ""}}),
                      es);
  cv::Mat frame = cv::imread(frames + "/img1.png");
  EXPECT_LT(cv::norm(engine->heatmap(frame).map, byHand.heatmap(frame).map, cv::NORM_INF), 1e-6);
  // The map peaks on one of the two positives as frame 1 shows them: the odd patch (centre 164,124)
  // or the seabed that frame 2's box shows (frame 1 sees it 40 px further left: centre 104,64).
  cv::Point peak;
  cv::minMaxLoc(engine->heatmap(frame).map, nullptr, nullptr, nullptr, &peak);
  const double d = std::min(cv::norm(cv::Point2d(peak) - cv::Point2d(164, 124)),
                            cv::norm(cv::Point2d(peak) - cv::Point2d(104, 64)));
  EXPECT_LT(d, 48.0) << peak;
}

TEST(SearchServiceMigration, AVersion3ProjectWithExemplarsMigrates) {
  const std::string dir = test::tempDir("migrate");
  const std::string path = dir + "/old.reef";
  {
    Database db(path, OpenMode::Create);
    db.exec("PRAGMA application_id=" + std::to_string(kApplicationId));
    migrateTo(db, 3);
    db.exec("INSERT INTO sources(id, path, kind, width, height, fps, frame_count) VALUES (1, '/nowhere', 'video', 320, 240, 10, 3)");
    db.exec("INSERT INTO sequences(id, source_id, kind, first_frame, last_frame, length) VALUES (1, 1, 'tracked', 0, 0, 1)");
    std::vector<unsigned char> png;
    cv::imencode(".png", test::oddPatch(), png);
    auto& ins = db.prepare("INSERT INTO patches(id, sequence_id, ord, frame_index, x, y, w, h, encoding, image) "
                           "VALUES (5, 1, 0, 0, 0, 0, 128, 128, 'png', ?)");
    ins.bindBlob(1, png.data(), png.size());
    ins.run();
    db.exec("INSERT INTO exemplars(search, patch_id, rank, weight, negative) VALUES ('old', 5, 1, 2.0, 0)");
  }
  auto project = Project::open(path, OpenMode::ReadWrite);
  EXPECT_EQ(project->db().queryInt("PRAGMA user_version"), kSchemaVersion);
  auto list = listExemplars(*project, "old");
  ASSERT_EQ(list.size(), 1u);
  EXPECT_EQ(list[0].origin, ExemplarOrigin::Patch);
  EXPECT_EQ(list[0].patchId, 5);
  EXPECT_DOUBLE_EQ(list[0].weight, 2.0);
  EXPECT_EQ(loadExemplarImage(*project, list[0]).size(), cv::Size(128, 128));
  EXPECT_EQ(searchSettings(*project, "old").rankRule, "inverse");  // no settings row: defaults
}

}  // namespace
}  // namespace reef
