// core/train without training: data, split, sampling, mining, few-shot, bad input.

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <functional>
#include <tuple>
#include <vector>

#include <set>

#include "core/project/model_service.h"
#include "core/train/fewshot.h"
#include "core/project/train_service.h"
#include "core/train/train_data.h"
#include "core/train/triplet_net.h"
#include "tests/common/curation_fixture.h"
#include "tests/common/error_of.h"
#include "tests/core/train/train_fixture.h"

namespace reef {
namespace {

class TrainDataTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { dir = testing::makeTempDir("train-data"); }
  static std::string dir;
};
std::string TrainDataTest::dir;

TEST_F(TrainDataTest, SplitKeepsEverySourceFrameOnOneSide) {
  auto p = Project::open(testing::labelledReefCopy(dir));
  for (const char* mode : {"weak", "clusters", "sequences"}) {
    TrainData d = loadTrainData(p->db(), mode, 0.2);
    ASSERT_GE(d.train.size(), 10u) << mode;
    ASSERT_GE(d.val.size(), 4u) << mode;
    std::int64_t lastTrain = -1, firstVal = 1 << 30;
    for (int i : d.train) lastTrain = std::max(lastTrain, d.sequences[static_cast<size_t>(i)].lastFrame);
    for (int i : d.val) firstVal = std::min(firstVal, d.sequences[static_cast<size_t>(i)].firstFrame);
    EXPECT_LT(lastTrain, firstVal) << mode << ": a frame is on both sides of the split";
    std::set<int> tr(d.train.begin(), d.train.end());
    for (int i : d.val) EXPECT_EQ(tr.count(i), 0u);
    EXPECT_EQ(d.train.size() + d.val.size() + d.dropped.size(), d.sequences.size());
    const double valShare = static_cast<double>(d.val.size()) / static_cast<double>(d.sequences.size());
    EXPECT_GT(valShare, 0.1) << mode;
    EXPECT_LT(valShare, 0.3) << mode;
    if (std::string(mode) == "sequences") {
      EXPECT_FALSE(d.trainNegatives.empty()) << "random patches should serve as negatives";
      for (int i : d.trainNegatives) EXPECT_TRUE(d.sequences[static_cast<size_t>(i)].random);
    }
  }
}

TEST_F(TrainDataTest, EpochPairsAreBalancedAndReproducible) {
  auto p = Project::open(testing::labelledReefCopy(dir));
  TrainData d = loadTrainData(p->db(), "weak", 0.2);
  const auto a = sampleEpochPairs(d, 600, 7, 3), b = sampleEpochPairs(d, 600, 7, 3), c = sampleEpochPairs(d, 600, 7, 4);
  ASSERT_EQ(a.size(), 600u);
  std::map<std::int64_t, int> count;
  bool same = true, differs = false;
  std::unordered_map<std::int64_t, std::int64_t> groupOfPatch;
  for (const auto& s : d.sequences)
    for (auto pid : s.patches) groupOfPatch[pid] = s.group;
  for (size_t i = 0; i < a.size(); ++i) {
    ++count[a[i].group];
    same = same && a[i].anchor == b[i].anchor && a[i].positive == b[i].positive;
    differs = differs || a[i].anchor != c[i].anchor;
    EXPECT_EQ(groupOfPatch.at(a[i].anchor), a[i].group);
    EXPECT_EQ(groupOfPatch.at(a[i].positive), a[i].group);
    EXPECT_NE(a[i].anchor, a[i].positive);
  }
  EXPECT_TRUE(same) << "the same epoch must give the same pairs";
  EXPECT_TRUE(differs) << "another epoch must give other pairs";
  int lo = 1 << 30, hi = 0;
  for (const auto& [g, n] : count) {
    lo = std::min(lo, n);
    hi = std::max(hi, n);
  }
  EXPECT_LE(hi - lo, 1) << "every class should get the same number of triplets";
  // Validation triplets come from validation sequences only, the negative from another class.
  std::set<std::int64_t> valPatches;
  for (int i : d.val)
    for (auto pid : d.sequences[static_cast<size_t>(i)].patches) valPatches.insert(pid);
  for (const auto& t : sampleValTriplets(d, 200, 1)) {
    EXPECT_TRUE(valPatches.count(t.anchor) && valPatches.count(t.positive) && valPatches.count(t.negative));
    EXPECT_EQ(groupOfPatch.at(t.anchor), groupOfPatch.at(t.positive));
    EXPECT_NE(groupOfPatch.at(t.anchor), groupOfPatch.at(t.negative));
  }
}

TEST_F(TrainDataTest, AugmentationIsDeterministicAndChangesThePatch) {
  auto p = Project::open(testing::labelledReefCopy(dir));
  TrainData d = loadTrainData(p->db(), "weak", 0.2);
  const cv::Mat img = decodeTrainPatch(d, d.sequences[0].patches[0], 128);
  auto r1 = derivedRng(1, 4, 1, 0), r2 = derivedRng(1, 4, 1, 0), r3 = derivedRng(1, 4, 1, 1);
  const cv::Mat a = augmentPatch(img, r1), b = augmentPatch(img, r2), c = augmentPatch(img, r3);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a, img, cv::NORM_L1), 0.0);
  EXPECT_GT(cv::norm(a, c, cv::NORM_L1), 0.0);
  EXPECT_EQ(a.size(), img.size());
  EXPECT_EQ(a.type(), CV_8UC3);
}

TEST(TripletMining, ChoosesSemiHardThenMildestHardThenClosestEasy) {
  const std::int64_t labels[] = {0, 0, 1, 2, 3, 4};
  bool semi = false;
  // dap = 0.3, margin 0.5: 0.45 and 0.6 are semi-hard; the closest (0.45) is taken.
  const float d1[] = {0, 0.3f, 0.6f, 0.45f, 0.1f, 0.95f};
  EXPECT_EQ(chooseNegative(d1, labels, 6, 0, 0.3f, 0.5f, &semi), 3);
  EXPECT_TRUE(semi);
  // No semi-hard: hard ones 0.1 and 0.25 -> the mildest (0.25).
  const float d2[] = {0, 0.3f, 0.1f, 0.25f, 0.9f, 0.95f};
  EXPECT_EQ(chooseNegative(d2, labels, 6, 0, 0.3f, 0.5f, &semi), 3);
  EXPECT_FALSE(semi);
  // Only easy ones: the closest.
  const float d3[] = {0, 0.3f, 0.9f, 0.85f, 1.2f, 0.95f};
  EXPECT_EQ(chooseNegative(d3, labels, 6, 0, 0.3f, 0.5f, &semi), 3);
  // Nobody with another label.
  const std::int64_t same[] = {0, 0, 0};
  EXPECT_EQ(chooseNegative(d3, same, 3, 0, 0.3f, 0.5f, &semi), -1);
}

TEST(FewShot, NearestClassMeanOnKnownEmbeddings) {
  // Two classes along two axes with small noise: every query is right.
  std::vector<float> e;
  std::vector<std::int64_t> labels;
  std::mt19937_64 rng(3);
  for (int i = 0; i < 40; ++i) {
    const int c = i % 2;
    float x = c == 0 ? 1.0f : 0.0f, y = c == 0 ? 0.0f : 1.0f;
    x += 0.1f * static_cast<float>(uniform01(rng));
    y += 0.1f * static_cast<float>(uniform01(rng));
    const float n = std::sqrt(x * x + y * y);
    e.push_back(x / n);
    e.push_back(y / n);
    labels.push_back(c);
  }
  FewShotResult r = fewShotAccuracy(e, 2, labels, 1, 5, 1);
  EXPECT_EQ(r.classes, 2);
  EXPECT_EQ(r.queries, 5 * 38);
  EXPECT_DOUBLE_EQ(r.accuracy, 1.0);
  // Labels independent of the embedding: about chance.
  std::vector<std::int64_t> shuffled = labels;
  for (size_t i = 0; i < shuffled.size(); ++i) shuffled[i] = (i / 2) % 2;
  FewShotResult s = fewShotAccuracy(e, 2, shuffled, 5, 20, 1);
  EXPECT_GT(s.accuracy, 0.2);
  EXPECT_LT(s.accuracy, 0.8);
  // A class with fewer than shots + 1 items takes no part.
  EXPECT_EQ(fewShotAccuracy(e, 2, labels, 25, 1, 1).classes, 0);
}

TEST_F(TrainDataTest, BadInputIsRefusedBeforeAnyWork) {
  // No classes in weak mode.
  {
    auto p = Project::open(testing::labelledReefCopy(dir));
    p->db().exec("UPDATE clusters SET class_id = NULL");
    const std::string m = errorOf([&] { loadTrainData(p->db(), "weak", 0.2); });
    EXPECT_NE(m.find("no classes"), std::string::npos) << m;
    EXPECT_NE(m.find("(or use mode clusters or sequences)"), std::string::npos) << m;
  }
  // A single class.
  {
    auto p = Project::open(testing::labelledReefCopy(dir));
    p->db().exec("UPDATE clusters SET class_id = (SELECT min(id) FROM classes)");
    const std::string m = errorOf([&] { loadTrainData(p->db(), "weak", 0.2); });
    EXPECT_NE(m.find("at least two classes"), std::string::npos) << m;
  }
  // A class with one sequence.
  {
    auto p = Project::open(testing::labelledReefCopy(dir));
    Database& db = p->db();
    db.exec("INSERT INTO classes(name) VALUES ('lonely')");
    const std::int64_t cls = db.lastInsertId();
    const std::int64_t clustering = db.queryInt("SELECT id FROM clusterings WHERE is_current = 1");
    const std::int64_t seq = db.queryInt("SELECT min(sequence_id) FROM cluster_members WHERE clustering_id = ?1", clustering);
    db.prepare("INSERT INTO clusters(clustering_id, name, class_id) VALUES (?, 'one', ?)").bind(1, clustering).bind(2, cls).run();
    const std::int64_t cl = db.lastInsertId();
    db.prepare("UPDATE cluster_members SET cluster_id = ? WHERE clustering_id = ? AND sequence_id = ?")
        .bind(1, cl)
        .bind(2, clustering)
        .bind(3, seq)
        .run();
    // Not refused: training skips the lonely class, and the summary says so.
    const TrainData d = loadTrainData(db, "weak", 0.2);
    ASSERT_EQ(d.notes.size(), 1u);
    EXPECT_NE(d.notes[0].find("class 'lonely' has a single sequence"), std::string::npos) << d.notes[0];
    EXPECT_EQ(d.summary()["notes"].items().size(), 1u);
    for (const auto& [group, members] : d.trainGroups) {
      if (group == cls) {
        EXPECT_EQ(members.size(), 1u);
      }
    }
    for (const auto& [group, members] : d.valGroups) {
      if (group == cls) {
        EXPECT_EQ(members.size(), 1u);
      }
    }
  }
  // Too few sequences for a split: a project with 8 sequences in two classes of one source.
  {
    const std::string path = dir + "/tiny.reef";
    auto p = testing::makeRoundRobinProject(path, 8, 2);
    Database& db = p->db();
    db.exec("UPDATE sequences SET first_frame = id, last_frame = id");
    db.exec("INSERT INTO classes(id, name) VALUES (1, 'a'), (2, 'b')");
    db.exec("UPDATE clusters SET class_id = 1 + (id % 2)");
    auto& ins = db.prepare("INSERT INTO patches(sequence_id, ord, frame_index, x, y, w, h, encoding, image) VALUES (?, 0, 0, 0, 0, 8, 8, 'png', x'00')");
    for (int s = 1; s <= 8; ++s) ins.bind(1, s).run();
    const std::string m = errorOf([&] { loadTrainData(db, "weak", 0.2); });
    EXPECT_NE(m.find("too few sequences for a train/validation split"), std::string::npos) << m;
  }
  // No clustering at all.
  {
    auto p = Project::create(dir + "/empty.reef");
    const std::string m = errorOf([&] { loadTrainData(p->db(), "clusters", 0.2); });
    EXPECT_NE(m.find("no clustering"), std::string::npos) << m;
  }
  // A missing starting model: the message lists the project's models.
  {
    auto p = Project::open(testing::labelledReefCopy(dir));
    const std::string m = errorOf([&] { resolveModel(p->db(), "no-such-model"); });
    EXPECT_NE(m.find("no model named 'no-such-model'"), std::string::npos) << m;
    EXPECT_NE(m.find("classic-v1"), std::string::npos) << m;
    TrainOptions o;
    o.from = "no-such-model";
    SilentJobContext ctx;
    const std::int64_t runsBefore = p->db().queryInt("SELECT count(*) FROM train_runs");
    const std::string t = errorOf([&] { trainModel(*p, o, ctx); });
    if (trainingAvailable()) EXPECT_NE(t.find("no model named 'no-such-model'"), std::string::npos) << t;
    else EXPECT_NE(t.find("training needs LibTorch"), std::string::npos) << t;
    EXPECT_EQ(p->db().queryInt("SELECT count(*) FROM train_runs"), runsBefore) << "nothing may be stored";
  }
  // A taken --name is refused before any work (it used to fail only when storing the model, after
  // the whole training), by the preflight that the CLI and the GUI share.
  {
    auto p = Project::open(testing::labelledReefCopy(dir));
    TrainOptions o;
    o.trainable = "head";
    o.name = "classic-v1";
    SilentJobContext ctx;
    const std::int64_t runsBefore = p->db().queryInt("SELECT count(*) FROM train_runs");
    const std::string pre = errorOf([&] { preflightTraining(*p, o); });
    const std::string t = errorOf([&] { trainModel(*p, o, ctx); });
    if (trainingAvailable()) {
      EXPECT_NE(pre.find("a model named 'classic-v1' exists already"), std::string::npos) << pre;
      EXPECT_EQ(t, pre);
    } else {
      EXPECT_NE(t.find("training needs LibTorch"), std::string::npos) << t;
    }
    EXPECT_EQ(p->db().queryInt("SELECT count(*) FROM train_runs"), runsBefore) << "nothing may be stored";
    // The preflight fills in what fits the head.
    o.name.clear();
    if (trainingAvailable()) {
      const TrainOptions r = preflightTraining(*p, o);
      EXPECT_EQ(r.epochs, 20);
      EXPECT_EQ(r.patience, 5);
      EXPECT_EQ(r.augment, 0);
    }
  }
  // Another live process training this project: refused, naming its pid, before any work and with
  // nothing stored (the CLI and the studio share the check). A lease whose process is gone holds
  // nothing, and a run leaves none behind.
  if (trainingAvailable()) {
    auto p = Project::open(testing::labelledReefCopy(dir));
    char host[256] = {0};
    ::gethostname(host, sizeof host - 1);
    auto lease = [&](pid_t pid, const std::string& start) {
      Json v = Json::object()
                   .set("pid", static_cast<std::int64_t>(pid))
                   .set("host", std::string(host))
                   .set("path", std::filesystem::canonical(p->db().path()).string())
                   .set("since", std::string("2026-12-25T07:44:24Z"));
      if (!start.empty()) v.set("start", start);
      p->db()
          .prepare("INSERT INTO meta(key, value) VALUES ('training', ?) ON CONFLICT(key) DO UPDATE SET value = excluded.value")
          .bind(1, v.dump())
          .run();
    };
    // A live holder: a child that sleeps until it is killed.
    const pid_t holder = ::fork();
    if (holder == 0) {
      ::sleep(60);
      ::_exit(0);
    }
    ASSERT_GT(holder, 0);
    struct Reap {
      pid_t pid;
      ~Reap() {
        ::kill(pid, SIGKILL);
        ::waitpid(pid, nullptr, 0);
      }
    } reap{holder};
    lease(holder, "");
    TrainOptions o;
    o.trainable = "head";
    o.epochs = 1;
    o.tripletsPerEpoch = 48;
    o.batch = 24;
    o.threads = 2;
    o.fewShotEpisodes = 2;
    SilentJobContext ctx;
    const std::int64_t runsBefore = p->db().queryInt("SELECT count(*) FROM train_runs");
    const std::int64_t modelsBefore = p->db().queryInt("SELECT count(*) FROM models");
    const std::string pre = errorOf([&] { preflightTraining(*p, o); });
    EXPECT_NE(pre.find("another process (pid " + std::to_string(holder) +
                       ") is training this project since 2026-12-25T07:44:24Z; wait for it to finish or stop it"),
              std::string::npos)
        << pre;
    EXPECT_EQ(errorOf([&] { trainModel(*p, o, ctx); }), pre);
    EXPECT_EQ(p->db().queryInt("SELECT count(*) FROM train_runs"), runsBefore) << "nothing may be stored";
    EXPECT_EQ(p->db().queryInt("SELECT count(*) FROM models"), modelsBefore);
    // The same pid with another start time is another process that got the pid: it holds nothing.
    lease(holder, "1");
    EXPECT_EQ(errorOf([&] { preflightTraining(*p, o); }), "(no error)");
    // A process that is gone (a killed training): its lease holds nothing.
    const pid_t gone = ::fork();
    if (gone == 0) ::_exit(0);
    ASSERT_GT(gone, 0);
    ::waitpid(gone, nullptr, 0);
    lease(gone, "");
    EXPECT_EQ(errorOf([&] { preflightTraining(*p, o); }), "(no error)");
    // While the run trains, the lease names this process (read on another connection).
    std::string during;
    CallbackJobContext watch([&](std::int64_t, std::int64_t, const std::string&) {
      if (!during.empty()) return;
      auto other = Project::open(p->db().path(), OpenMode::ReadOnly);
      auto& q = other->db().prepare("SELECT value FROM meta WHERE key = 'training'");
      during = q.step() ? q.text(0) : std::string("(none)");
      q.reset();
    });
    const TrainReport r = trainModel(*p, o, watch);
    EXPECT_NE(during.find("\"pid\":" + std::to_string(::getpid()) + ","), std::string::npos) << during;
    EXPECT_NE(during.find("\"start\":"), std::string::npos) << during;
    EXPECT_GT(r.modelId, 0);
    EXPECT_EQ(p->db().queryInt("SELECT count(*) FROM meta WHERE key = 'training'"), 0) << "the run leaves no lease";
  }
  // Options.
  TrainOptions o;
  o.trainable = "head";
  o.weights = "x.pth";
  EXPECT_NE(errorOf([&] { o.check(); }).find("weights is a resnet18 file"), std::string::npos);
}

// TrainOptions' table (core/util/options.h): the stored record keeps the exact form the run keys of
// earlier versions were made of, reads back into the same options, and a bad field is an OptionError
// naming its key, which each front end words its own way.
TEST(TrainOptionsTable, StoredRecordRoundTripAndFieldNamedErrors) {
  const TrainOptions d;
  EXPECT_EQ(d.toJson().dump(),
            "{\"mode\":\"weak\",\"trainable\":\"\",\"from\":\"\",\"weights\":\"\",\"seed\":0,\"epochs\":0,"
            "\"triplets_per_epoch\":2000,\"batch\":16,\"lr\":0.0006,\"margin\":0.5,\"val_fraction\":0.2,"
            "\"val_triplets\":300,\"patience\":0,\"input_size\":128,\"augment\":true,\"colour_jitter\":-1,"
            "\"optimizer\":\"adam(0.9, 0.999, 1e-8)\",\"distance\":\"cosine on L2-normalised flattened descriptors\","
            "\"mining\":\"semi-hard in batch\",\"batchnorm\":\"eval mode: running statistics frozen, affine trained\","
            "\"head_widths\":[128,64],\"few_shot_repeats\":10,\"select\":\"auto\","
            "\"selection\":\"best validation few-shot accuracy (eval classify's rule), else triplet accuracy\"}");
  TrainOptions o;
  o.mode = "sequences";
  o.trainable = "head";
  o.seed = 42;
  o.epochs = 7;
  o.lr = 3e-4;
  o.augment = 0;
  o.colourJitter = 1;
  o.headWidths = {96, 32, 16};
  o.fewShotEpisodes = 4;
  o.threads = 3;      // not stored
  o.name = "mine";    // not stored
  const TrainOptions back = TrainOptions::fromJson(Json::parse(o.toJson().dump(), "record"));
  EXPECT_EQ(back.toJson().dump(), o.toJson().dump());
  EXPECT_EQ(back.mode, "sequences");
  EXPECT_EQ(back.seed, 42u);
  EXPECT_EQ(back.lr, 3e-4);
  EXPECT_EQ(back.augment, 0);
  EXPECT_EQ(back.colourJitter, 1);
  EXPECT_EQ(back.headWidths, (std::vector<int>{96, 32, 16}));
  // A head run stores how its head starts, resolved; a resnet18 run's record has no such field.
  EXPECT_NE(o.toJson().dump().find("\"head_init\":\"auto\""), std::string::npos);
  EXPECT_EQ(withTrainDefaults(o).headInit, "random");  // 32 and 16 cannot carry the 48 channels
  TrainOptions wide = o;
  wide.headWidths = {128, 64};
  EXPECT_EQ(withTrainDefaults(wide).headInit, "identity");
  wide.headWidths = {48};
  EXPECT_EQ(withTrainDefaults(wide).headInit, "identity");
  TrainOptions narrow = o;
  narrow.headInit = "identity";
  EXPECT_EQ(errorOf([&] { narrow.check(); }),
            "head_init identity needs head widths that pass the 48 classic channels through (the last at least "
            "48, the others at least 96)");
  narrow.headInit = "random";
  EXPECT_EQ(errorOf([&] { narrow.check(); }), "(no error)");
  // A random start stores no head_init: its record and run key keep the form of the runs before the
  // identity start, and such a record (no head_init) reads back as random, so an unfinished one resumes.
  EXPECT_EQ(narrow.toJson().dump().find("head_init"), std::string::npos);
  EXPECT_EQ(TrainOptions::fromJson(narrow.toJson()).headInit, "random");
  EXPECT_EQ(TrainOptions::fromJson(wide.toJson()).headInit, "auto");
  narrow.headInit = "zeros";
  EXPECT_NE(errorOf([&] { narrow.check(); }).find("head_init must be one of"), std::string::npos);
  EXPECT_EQ(back.threads, d.threads);
  EXPECT_EQ(back.name, "");
  // A record from before a field existed keeps that field's default.
  EXPECT_EQ(TrainOptions::fromJson(Json::parse("{\"mode\":\"clusters\"}", "old")).valTriplets, d.valTriplets);
  // Type errors and bad values name the field.
  try {
    TrainOptions::fromJson(Json::parse("{\"batch\":\"many\"}", "record"));
    ADD_FAILURE() << "a string batch was read";
  } catch (const OptionError& e) {
    EXPECT_EQ(e.field(), "batch");
  }
  for (const auto& [edit, field, rest] : std::vector<std::tuple<std::function<void(TrainOptions&)>, std::string, std::string>>{
           {[](TrainOptions& t) { t.batch = 1; }, "batch", "must be in [2, 1024], got 1"},
           {[](TrainOptions& t) { t.inputSize = 100; }, "input_size", "must be a multiple of 32 in [32, 512], got 100"},
           {[](TrainOptions& t) { t.lr = 0; }, "lr", "must be in (0, 1), got 0"},
           {[](TrainOptions& t) { t.mode = "x"; }, "mode", "must be one of weak, clusters, sequences, got 'x'"},
           {[](TrainOptions& t) { t.headWidths = {1, 2, 3, 4, 5}; }, "head_widths", "takes 1 to 4 values, got 5"},
           {[](TrainOptions& t) { t.from = "m"; t.weights = "random"; }, "weights", "excludes from"}}) {
    TrainOptions t;
    edit(t);
    try {
      t.check();
      ADD_FAILURE() << field << " passed";
    } catch (const OptionError& e) {
      EXPECT_EQ(e.field(), field);
      EXPECT_EQ(std::string(e.what()).rfind(field + " ", 0), 0u) << e.what();
      EXPECT_NE(e.rest().find(rest), std::string::npos) << e.rest();
    }
  }
}

}  // namespace
}  // namespace reef
