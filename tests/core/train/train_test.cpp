// Training on the synthetic reef (LibTorch): it must raise validation triplet accuracy and few-shot
// accuracy over the starting model; resume after a cancel must give the uninterrupted result; the
// stored model must rebuild and re-embed.

#include <gtest/gtest.h>

#include <cstdio>

#include <dirent.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "core/embed/classic.h"
#include "core/embed/classic_head.h"
#include "core/embed/model_blob.h"
#include "core/eval/classify.h"
#include "core/project/label_import.h"
#include "core/util/fileio.h"
#include "core/embed/resnet18.h"
#include "core/embed/weights.h"
#include "core/project/embed_service.h"
#include "core/project/model_service.h"
#include "core/project/train_service.h"
#include "core/train/train_data.h"
#include "core/train/triplet_net.h"
#include "tests/core/train/train_fixture.h"

namespace reef {
namespace {

class TrainTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { dir = testing::makeTempDir("train"); }
  void SetUp() override {
    if (!trainingAvailable()) GTEST_SKIP() << "built without LibTorch: training is refused (tested in train_data_test)";
  }
  static std::string dir;
};
std::string TrainTest::dir;

double fewShot(const Json& fs, const char* shots) {
  return fs["val_sequences"][shots]["accuracy"].asDouble();
}

std::string weightsOf(Database& db, std::int64_t model) {
  auto& s = db.prepare("SELECT weights FROM models WHERE id = ?");
  s.bind(1, model);
  EXPECT_TRUE(s.step());
  auto b = s.blob(0);
  s.reset();
  return std::string(b.begin(), b.end());
}

double maxAbsDiff(const StateDict& a, const StateDict& b) {
  double m = 0;
  EXPECT_EQ(a.names(), b.names());
  for (const auto& n : a.names()) {
    const auto& x = a.find(n)->data;
    const auto& y = b.find(n)->data;
    EXPECT_EQ(x.size(), y.size()) << n;
    for (size_t i = 0; i < x.size() && i < y.size(); ++i) m = std::max(m, std::fabs(double(x[i]) - y[i]));
  }
  return m;
}

TEST_F(TrainTest, ClassicHeadWeakModeRaisesFewShotAccuracy) {
  // The default head (standardised input, 48 -> 128 -> ReLU -> 64 per cell) on the synthetic
  // reef's true classes: the validation few-shot accuracy by eval classify's rule must rise.
  auto p = Project::open(testing::labelledReefCopy(dir));
  TrainOptions o;
  o.mode = "weak";
  o.epochs = 4;
  o.tripletsPerEpoch = 480;
  o.batch = 24;
  o.seed = 3;
  o.patience = 4;
  o.threads = 2;
  o.fewShotEpisodes = 10;
  SilentJobContext ctx;
  TrainReport r = trainModel(*p, o, ctx);
  EXPECT_EQ(r.trainable, "head") << "without ImageNet weights the default trains the classic head";
  const double lossBefore = r.curve[0]["val_loss"].asDouble();
  const double lossLast = r.curve[r.curve.size() - 1]["val_loss"].asDouble();
  std::printf("[classic head, weak] val triplet loss %.3f -> %.3f, accuracy %.3f -> %.3f; 1-shot %.3f -> %.3f; "
              "5-shot %.3f -> %.3f; %.0f triplets/s\n",
              lossBefore, lossLast, r.valAccuracyBefore, r.valAccuracyAfter, fewShot(r.fewShotBefore, "1-shot"),
              fewShot(r.fewShotAfter, "1-shot"), fewShot(r.fewShotBefore, "5-shot"), fewShot(r.fewShotAfter, "5-shot"),
              r.tripletsPerSecond);
  EXPECT_GT(fewShot(r.fewShotAfter, "5-shot"), fewShot(r.fewShotBefore, "5-shot") + 0.02);
  EXPECT_GE(fewShot(r.fewShotAfter, "1-shot"), fewShot(r.fewShotBefore, "1-shot"));
  EXPECT_GT(r.bestEpoch, 0);
  EXPECT_TRUE(r.fewShotAfter["val_sequences"]["5-shot"].find("std")) << "the spread over repeats is reported";
  // The stored model: parent = classic-v1, its curve and key, and it rebuilds from the project as
  // the standardised MLP head.
  Database& db = p->db();
  EXPECT_EQ(db.queryInt("SELECT parent_id FROM models WHERE id = ?1", r.modelId), findModel(db, "classic-v1"));
  const ModelBlob blob = loadModelBlob(db, r.modelId);
  EXPECT_EQ(blob.backend, "classic");
  EXPECT_EQ(blob.params["training"]["curve"].size(), static_cast<size_t>(r.epochsRun + 1));
  EXPECT_EQ(blob.params["training"]["options"]["mode"].asString(), "weak");
  EXPECT_EQ(db.queryInt("SELECT count(*) FROM train_runs WHERE state = 'done' AND model_id = ?1", r.modelId), 1);
  auto backend = createBackendFromBlob(blob, BackendOptions{});
  EXPECT_EQ(backend->channels(), 64);
  const ClassicHead head = parseClassicHead(parseSafetensors(blob.weights, "head"), "head");
  EXPECT_EQ(head.mean.size(), 48u);
  ASSERT_EQ(head.layers.size(), 2u);
  EXPECT_EQ(head.layers[0].out, 128);
  // Its input statistics are those of every patch the run read, both sides of the split (they use
  // no label; the training side alone misjudges a channel's spread on a small import).
  {
    const TrainData data = loadTrainData(db, "weak", o.valFraction);
    ClassicBackend classic{ClassicOptions{}};
    auto meanOf = [&](const std::vector<int>& side) {
      std::vector<cv::Mat> imgs;
      for (int i : side)
        for (auto pid : data.sequences[static_cast<size_t>(i)].patches) imgs.push_back(decodeTrainPatch(data, pid, 128));
      const DescriptorBatch b = classic.describe(imgs);
      const size_t cells = static_cast<size_t>(b.rows) * b.cols;
      std::vector<double> m(kClassicChannels, 0.0);
      for (int k = 0; k < b.n; ++k)
        for (int c = 0; c < kClassicChannels; ++c)
          for (size_t j = 0; j < cells; ++j) m[static_cast<size_t>(c)] += b.image(k)[static_cast<size_t>(c) * cells + j];
      for (auto& v : m) v /= static_cast<double>(b.n) * static_cast<double>(cells);
      return m;
    };
    std::vector<int> all(data.sequences.size());
    for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
    ASSERT_LE(all.size(), 4000u) << "the fixture fits under the statistics' sample, so the mean is exact";
    const std::vector<double> both = meanOf(all), trainSide = meanOf(data.train);
    double offBoth = 0, offTrain = 0;
    for (int c = 0; c < kClassicChannels; ++c) {
      const double scale = std::fabs(both[static_cast<size_t>(c)]) + 1e-3;
      offBoth = std::max(offBoth, std::fabs(head.mean[static_cast<size_t>(c)] - both[static_cast<size_t>(c)]) / scale);
      offTrain = std::max(offTrain, std::fabs(head.mean[static_cast<size_t>(c)] - trainSide[static_cast<size_t>(c)]) / scale);
    }
    EXPECT_LT(offBoth, 1e-3) << "the head's input mean is the mean over both sides";
    EXPECT_GT(offTrain, 1e-3) << "and not the training side's (the sides differ on this fixture)";
  }
  // The trainer's float arithmetic and the backend's agree on a patch.
  TripletNetOptions no;
  no.backend = "classic";
  no.trainable = "head";
  no.start = parseSafetensors(blob.weights, "head");
  no.threads = 1;
  auto net = createTripletNet(no);
  cv::Mat patch(128, 128, CV_8UC3);
  cv::randu(patch, 0, 255);
  const std::vector<float> e = net->embed({patch});
  // The default new head is centre-weighted; the stored model says so, and a patch descriptor
  // (weightPatchCells, as embed and eval classify) is what the trainer computes.
  EXPECT_FLOAT_EQ(static_cast<float>(backend->centreSigma()), static_cast<float>(kDefaultCentreSigma));
  EXPECT_DOUBLE_EQ(blob.params["training"]["options"]["centre_sigma"].asDouble(), kDefaultCentreSigma);
  DescriptorBatch d = backend->describe({patch});
  weightPatchCells(d, backend->centreSigma());
  double norm = 0;
  for (float v : d.data) norm += double(v) * v;
  norm = std::sqrt(norm);
  double diff = 0;
  for (size_t i = 0; i < e.size(); ++i) diff = std::max(diff, std::fabs(e[i] - d.data[i] / norm));
  EXPECT_LT(diff, 1e-5);

  // Continuing the trained head builds no new head: widths and start asked for a new one take no
  // part in the run (its record and key are those of the same run without them).
  TrainOptions more = o;
  more.from = r.modelName;
  more.epochs = 1;
  more.tripletsPerEpoch = 48;
  more.fewShotEpisodes = 1;
  more.headWidths = {256, 128};
  more.headInit = "random";
  TrainReport r2 = trainModel(*p, more, ctx);
  const ModelBlob blob2 = loadModelBlob(db, r2.modelId);
  EXPECT_EQ(blob2.params["training"]["options"]["head_widths"].dump(), "[128,64]");
  EXPECT_EQ(blob2.params["training"]["options"]["head_init"].asString(), "identity");
  EXPECT_EQ(parseClassicHead(parseSafetensors(blob2.weights, "head"), "head").layers[0].out, 128);
  TrainOptions plain = more;
  plain.headWidths = TrainOptions().headWidths;
  plain.headInit = TrainOptions().headInit;
  auto keyOf = [&](std::int64_t model) {
    auto& q = db.prepare("SELECT key FROM train_runs WHERE model_id = ?");
    q.bind(1, model);
    const std::string k = q.step() ? q.text(0) : std::string();
    q.reset();
    return k;
  };
  TrainReport r3 = trainModel(*p, plain, ctx);
  EXPECT_FALSE(keyOf(r2.modelId).empty());
  EXPECT_EQ(keyOf(r3.modelId), keyOf(r2.modelId));
}

// A new head that starts as the identity (the default where its widths allow) gives, before any
// step, the standardised classic descriptor: epoch 0 is the standardised operator, not a random
// projection of it. Random initialisation does not (the control).
TEST_F(TrainTest, IdentityStartHeadOutputsTheStandardisedDescriptor) {
  cv::Mat patch(128, 128, CV_8UC3);
  cv::randu(patch, 0, 255);
  ClassicBackend classic(ClassicOptions{});
  const DescriptorBatch d = classic.describe({patch});
  const int cells = d.rows * d.cols;
  std::vector<float> mean(kClassicChannels), invStd(kClassicChannels);
  for (int c = 0; c < kClassicChannels; ++c) {
    mean[static_cast<size_t>(c)] = 0.01f * static_cast<float>(c % 7);
    invStd[static_cast<size_t>(c)] = 1.0f + 0.25f * static_cast<float>(c % 5);
  }
  std::vector<double> x(static_cast<size_t>(kClassicChannels * cells));
  for (int c = 0; c < kClassicChannels; ++c)
    for (int k = 0; k < cells; ++k) {
      const size_t i = static_cast<size_t>(c * cells + k);
      x[i] = (d.data[i] - mean[static_cast<size_t>(c)]) * invStd[static_cast<size_t>(c)];
    }
  auto headOptions = [&](bool identity, std::vector<int> widths) {
    TripletNetOptions no;
    no.backend = "classic";
    no.trainable = "head";
    no.inputMean = mean;
    no.inputInvStd = invStd;
    no.headWidths = std::move(widths);
    no.identityStart = identity;
    no.initSeed = 3;
    no.threads = 1;
    return no;
  };
  auto cosineToStandardised = [&](bool identity, std::vector<int> widths) {
    auto net = createTripletNet(headOptions(identity, widths));
    const std::vector<float> e = net->embed({patch});  // L2-normalised, CHW: the first 48 channels first
    EXPECT_EQ(e.size(), static_cast<size_t>(widths.back() * cells));
    double dot = 0, nx = 0;
    for (size_t i = 0; i < x.size(); ++i) dot += e[i] * x[i], nx += x[i] * x[i];
    return dot / std::sqrt(nx);
  };
  EXPECT_GT(cosineToStandardised(true, {128, 64}), 0.98);
  EXPECT_GT(cosineToStandardised(true, {96, 96, 48}), 0.98);
  EXPECT_GT(cosineToStandardised(true, {48}), 0.98);
  EXPECT_LT(std::fabs(cosineToStandardised(false, {128, 64})), 0.9);
  EXPECT_THROW(createTripletNet(headOptions(true, {64, 64})), Error);
}

TEST_F(TrainTest, RealSeathruSampleWeakTrainingRaisesClassifyAccuracy) {
  const char* shared = std::getenv("REEF_SHARED_DATA");
  const std::string root = shared ? std::string(shared) + "/seathru_d3/patches" : "";
  if (root.empty() || !pathExists(root + "/train")) GTEST_SKIP() << "REEF_SHARED_DATA/seathru_d3/patches is absent";
  // A small real sample: 60 training and 40 test patches per class (symlinks), imported as an
  // ImageFolder, trained in weak mode, evaluated with eval classify's rule on the test sample.
  const std::string tmp = testing::makeTempDir("train-real");
  auto sample = [&](const std::string& split, int perClass) {
    const std::string out = tmp + "/" + split;
    ::mkdir(out.c_str(), 0755);
    for (const char* cls : {"Coral", "DVR", "NotCoral", "SclBar"}) {
      const std::string from = root + "/" + split + "/" + cls, to = out + "/" + cls;
      ::mkdir(to.c_str(), 0755);
      std::vector<std::string> names;
      DIR* d = ::opendir(from.c_str());
      EXPECT_TRUE(d) << from;
      if (!d) continue;
      while (dirent* e = ::readdir(d))
        if (e->d_name[0] != '.') names.push_back(e->d_name);
      ::closedir(d);
      std::sort(names.begin(), names.end());
      for (int i = 0; i < perClass && i < static_cast<int>(names.size()); ++i)
        EXPECT_EQ(::symlink((from + "/" + names[static_cast<size_t>(i)]).c_str(), (to + "/" + names[static_cast<size_t>(i)]).c_str()), 0);
    }
    return out;
  };
  const std::string train = sample("train", 60), test = sample("test", 40);
  auto p = Project::create(tmp + "/real.reef");
  SilentJobContext ctx;
  LabelImportOptions io;
  io.imageFolder = train;
  const LabelImportReport ir = importLabelledPatches(*p, io, ctx);
  EXPECT_EQ(ir.patches, 4 * 60);
  TrainOptions o;
  o.mode = "weak";
  o.epochs = 4;
  o.tripletsPerEpoch = 600;
  o.threads = 2;
  o.seed = 1;
  const TrainReport r = trainModel(*p, o, ctx);
  ClassifyOptions co;
  co.shots = {5};
  co.repeats = 10;
  BackendOptions plain;
  plain.backend = "classic";
  auto untrained = createBackend(plain);
  auto trained = openModelBackend(p->db(), r.modelId, BackendOptions{});
  const double before = evaluateClassification(test, "", *untrained, co, ctx).results[0].accuracy.mean;
  const double after = evaluateClassification(test, "", *trained, co, ctx).results[0].accuracy.mean;
  std::printf("[real seathru sample, 240 train patches] 5-shot eval classify accuracy %.3f -> %.3f\n", before, after);
  EXPECT_GT(after, before + 0.05);
}

TEST_F(TrainTest, ResNetLastBlocksImprovesOverRandomInitAndReembeds) {
  auto p = Project::open(testing::labelledReefCopy(dir));
  TrainOptions o;
  o.mode = "weak";
  o.trainable = "last";
  o.weights = "random";
  o.epochs = 2;
  o.tripletsPerEpoch = 192;
  o.batch = 16;
  o.inputSize = 64;
  o.valTriplets = 150;
  o.fewShotEpisodes = 10;
  o.seed = 1;
  o.threads = 2;
  o.reembed = true;
  // This test is of the trunk's mechanics (which layers move, re-embedding, parents). From random
  // initialisation at 64 px and 384 triplets the validation few-shot score does not rise, so the
  // default selection rightly keeps epoch 0 (never worse than the start); the triplet score does.
  o.select = "triplet";
  SilentJobContext ctx;
  TrainReport r = trainModel(*p, o, ctx);
  std::printf("[resnet18 last, weak, random init, 64 px] val triplet accuracy %.3f -> %.3f; 1-shot %.3f -> %.3f; "
              "5-shot %.3f -> %.3f; %.1f triplets/s\n",
              r.valAccuracyBefore, r.valAccuracyAfter, fewShot(r.fewShotBefore, "1-shot"),
              fewShot(r.fewShotAfter, "1-shot"), fewShot(r.fewShotBefore, "5-shot"), fewShot(r.fewShotAfter, "5-shot"),
              r.tripletsPerSecond);
  EXPECT_GT(r.valAccuracyAfter, r.valAccuracyBefore + 0.01);
  // (few-shot under eval classify's rule is printed, not asserted: see the comment on o.select above)
  // Re-embedded with the new model (its own row, found by its key) and re-clustered with it.
  Database& db = p->db();
  EXPECT_EQ(db.queryInt("SELECT count(*) FROM embeddings WHERE model_id = ?1", r.modelId),
            db.queryInt("SELECT count(*) FROM sequences"));
  EXPECT_EQ(db.queryInt("SELECT model_id FROM clusterings WHERE is_current = 1"), r.modelId);
  EXPECT_EQ(resolveModel(db, ""), r.modelId);
  EXPECT_EQ(db.queryInt("SELECT count(*) FROM models WHERE name LIKE 'resnet18-%'"), 0)
      << "re-embedding must use the trained model's row, not make another";
  // Only layer3/layer4 changed (BatchNorm running statistics never).
  const StateDict start = resnet18RandomInit(1);
  const StateDict trained = parseSafetensors(weightsOf(db, r.modelId), "trained");
  for (const auto& n : start.names()) {
    const bool late = n.rfind("layer3.", 0) == 0 || n.rfind("layer4.", 0) == 0;
    const bool stat = n.find("running_") != std::string::npos;
    StateDict a, b;
    a.set(n, *start.find(n));
    b.set(n, *trained.find(n));
    if (late && !stat)
      EXPECT_GT(maxAbsDiff(a, b), 0.0) << n;
    else
      EXPECT_EQ(maxAbsDiff(a, b), 0.0) << n;
  }
  // A second run from the trained model, on the new (unlabelled) clusters, links it as the parent.
  TrainOptions o2 = o;
  o2.mode = "clusters";
  o2.weights.clear();
  o2.from = r.modelName;
  o2.epochs = 1;
  o2.tripletsPerEpoch = 32;
  o2.valTriplets = 30;
  o2.fewShotEpisodes = 1;
  o2.reembed = false;
  TrainReport r2 = trainModel(*p, o2, ctx);
  EXPECT_EQ(db.queryInt("SELECT parent_id FROM models WHERE id = ?1", r2.modelId), r.modelId);
}

// Cancel after the first checkpoint, resume as a new process would, compare with the uninterrupted
// run; in fp32 and, where the CPU has bf16 instructions, with bf16 autocast (fp32 master weights and
// Adam state: the resume is as exact). Returns the uninterrupted run's weights.
StateDict resumeEqualsUninterrupted(const std::string& dir, const std::string& precision) {
  TrainOptions o;
  o.precision = precision;
  o.mode = "weak";
  o.trainable = "last";
  o.weights = "random";
  o.epochs = 3;
  o.tripletsPerEpoch = 96;
  o.batch = 16;
  o.inputSize = 64;
  o.valTriplets = 60;
  o.seed = 5;
  o.patience = 10;
  o.threads = 2;
  o.fewShotEpisodes = 2;

  auto a = Project::open(testing::labelledReefCopy(dir));
  SilentJobContext quiet;
  TrainReport ra = trainModel(*a, o, quiet);
  EXPECT_EQ(ra.epochsRun, 3);

  const std::string pathB = testing::labelledReefCopy(dir);
  auto b = Project::open(pathB);
  int checkpoints = 0;
  CallbackJobContext* self = nullptr;
  CallbackJobContext cancelAfterFirst([](std::int64_t, std::int64_t, const std::string&) {},
                                      [&](const std::string& note) {
                                        if (note.find("checkpoint stored") != std::string::npos && ++checkpoints == 1)
                                          self->cancel();
                                      });
  self = &cancelAfterFirst;
  EXPECT_THROW(trainModel(*b, o, cancelAfterFirst), Cancelled);
  EXPECT_EQ(b->db().queryInt("SELECT epoch FROM train_runs WHERE state = 'unfinished'"), 1);
  EXPECT_EQ(b->db().queryInt("SELECT count(*) FROM models WHERE weights IS NOT NULL"), 0);
  // As a new process would: open the project anew and run the same command.
  b.reset();
  b = Project::open(pathB);
  TrainReport rb = trainModel(*b, o, quiet);
  EXPECT_TRUE(rb.resumed);
  EXPECT_EQ(rb.resumedFromEpoch, 1);
  EXPECT_EQ(rb.epochsRun, 3);
  const StateDict wa = parseSafetensors(weightsOf(a->db(), ra.modelId), "uninterrupted");
  const StateDict wb = parseSafetensors(weightsOf(b->db(), rb.modelId), "resumed");
  const double diff = maxAbsDiff(wa, wb);
  std::printf("resumed vs uninterrupted: max |weight difference| = %g\n", diff);
  EXPECT_LE(diff, 1e-6);
  EXPECT_DOUBLE_EQ(ra.valAccuracyAfter, rb.valAccuracyAfter);
  for (size_t e = 0; e < ra.curve.size(); ++e)
    EXPECT_DOUBLE_EQ(ra.curve[e]["val_triplet_accuracy"].asDouble(), rb.curve[e]["val_triplet_accuracy"].asDouble()) << e;
  // The run is finished: nothing unfinished is left.
  EXPECT_EQ(b->db().queryInt("SELECT count(*) FROM train_runs WHERE state = 'unfinished'"), 0);
  const ModelBlob blob = loadModelBlob(a->db(), ra.modelId);
  EXPECT_EQ(blob.params["training"]["options"]["precision"].asString(), precision);
  return wa;
}

TEST_F(TrainTest, ResumeAfterCancelEqualsUninterruptedRun) {
  const StateDict fp32 = resumeEqualsUninterrupted(dir, "fp32");
  if (!cpuHasBf16()) {
    std::printf("bf16 training: this CPU has no bf16 instructions; only fp32 checked\n");
    return;
  }
  const StateDict bf16 = resumeEqualsUninterrupted(dir, "bf16");
  const double diff = maxAbsDiff(fp32, bf16);
  std::printf("bf16 vs fp32 training, same seed: max |weight difference| = %g\n", diff);
  EXPECT_GT(diff, 0.0) << "the bf16 run gave the fp32 weights: autocast did not run";
}

}  // namespace
}  // namespace reef
