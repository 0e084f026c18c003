// Model blobs (core/embed/model_blob.h) and the project's model service: every model rebuilds
// from bytes with the same descriptors.

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <random>

#include "core/embed/classic.h"
#include "core/embed/model_blob.h"
#include "core/embed/resnet18.h"
#include "core/embed/weights.h"
#include "core/project/embed_service.h"
#include "core/project/model_service.h"
#include "core/project/project.h"
#include "core/util/fileio.h"
#include "tests/common/error_of.h"
#include "tests/core/train/train_fixture.h"

namespace reef {
namespace {

std::vector<cv::Mat> images(int n, int size) {
  std::vector<cv::Mat> v;
  cv::RNG rng(42);
  for (int i = 0; i < n; ++i) {
    cv::Mat m(size, size, CV_8UC3);
    rng.fill(m, cv::RNG::UNIFORM, 0, 255);
    cv::GaussianBlur(m, m, cv::Size(0, 0), 2.0);
    v.push_back(m);
  }
  return v;
}

double maxDiff(const DescriptorBatch& a, const DescriptorBatch& b) {
  EXPECT_EQ(a.data.size(), b.data.size());
  double m = 0;
  for (size_t i = 0; i < a.data.size() && i < b.data.size(); ++i) m = std::max(m, std::fabs(double(a.data[i]) - b.data[i]));
  return m;
}

TEST(ModelBlob, ResNet18BlobGivesTheDescriptorsOfItsFile) {
  if (!torchAvailable()) GTEST_SKIP() << "built without LibTorch";
  const std::string dir = testing::makeTempDir("blob");
  const std::string file = dir + "/w.safetensors";
  writeSafetensors(file, resnet18RandomInit(11));
  BackendOptions o;
  o.backend = "resnet18";
  o.weights = file;
  o.threads = 2;
  const auto imgs = images(3, 128);
  auto direct = createBackend(o);
  const ModelBlob blob = blobFromBackendOptions(o);
  EXPECT_EQ(blob.backend, "resnet18");
  EXPECT_EQ(blob.name, direct->modelName());
  const ModelBlob parsed = parseModelBlob(serializeModelBlob(blob));
  EXPECT_EQ(parsed.weights, blob.weights);
  EXPECT_EQ(parsed.params.dump(), blob.params.dump());
  auto rebuilt = createBackendFromBlob(parsed, o);
  EXPECT_EQ(maxDiff(direct->describe(imgs), rebuilt->describe(imgs)), 0.0);
  EXPECT_EQ(rebuilt->params()["weights_sha256"].asString(), direct->params()["weights_sha256"].asString());
  // Random init from the seed in params.
  BackendOptions r = o;
  r.weights = "random";
  r.randomSeed = 4;
  const ModelBlob rb = blobFromBackendOptions(r);
  EXPECT_TRUE(rb.weights.empty());
  EXPECT_EQ(rb.name, "resnet18-random-seed4");
  EXPECT_EQ(maxDiff(createBackend(r)->describe(imgs), createBackendFromBlob(parseModelBlob(serializeModelBlob(rb)), r)->describe(imgs)), 0.0);
}

TEST(ModelBlob, ClassicPlainAndWithProjection) {
  const auto imgs = images(2, 128);
  BackendOptions o;
  o.threads = 1;
  const ModelBlob plain = blobFromBackendOptions(o);
  ClassicBackend classic({1});
  const DescriptorBatch base = classic.describe(imgs);
  EXPECT_EQ(maxDiff(base, createBackendFromBlob(plain, o)->describe(imgs)), 0.0);
  // A 5 x 48 projection with bias, against the arithmetic done here.
  const int out = 5;
  std::vector<float> w(out * kClassicChannels), b(out);
  std::mt19937 rng(1);
  for (auto& v : w) v = std::uniform_real_distribution<float>(-1, 1)(rng);
  for (auto& v : b) v = std::uniform_real_distribution<float>(-1, 1)(rng);
  StateDict head;
  head.set("projection", WeightTensor{{out, kClassicChannels}, w, "F32"});
  head.set("bias", WeightTensor{{out}, b, "F32"});
  ModelBlob blob;
  blob.name = "weak-head-1";
  blob.backend = "classic";
  blob.weights = serializeSafetensors(head);
  auto backend = createBackendFromBlob(parseModelBlob(serializeModelBlob(blob)), o);
  EXPECT_EQ(backend->channels(), out);
  EXPECT_EQ(backend->modelName(), "weak-head-1");
  const DescriptorBatch d = backend->describe(imgs);
  ASSERT_EQ(d.channels, out);
  const size_t cells = static_cast<size_t>(base.rows) * base.cols;
  double m = 0;
  for (int i = 0; i < d.n; ++i)
    for (int c = 0; c < out; ++c)
      for (size_t k = 0; k < cells; ++k) {
        double want = b[c];
        for (int j = 0; j < kClassicChannels; ++j) want += double(w[c * kClassicChannels + j]) * base.image(i)[j * cells + k];
        m = std::max(m, std::fabs(want - d.image(i)[c * cells + k]));
      }
  EXPECT_LT(m, 1e-5);
  EXPECT_NE(backend->params()["weights_sha256"].asString(), "");
  // A projection of the wrong shape.
  StateDict bad;
  bad.set("projection", WeightTensor{{out, 47}, std::vector<float>(out * 47, 0.f), "F32"});
  blob.weights = serializeSafetensors(bad);
  EXPECT_NE(errorOf([&] { createBackendFromBlob(blob, o); }).find("'projection' must be [Cout, 48]"), std::string::npos);
}

TEST(ModelBlob, ClassicStandardisedMlpHead) {
  // The head core/train builds: standardise, 48 -> 7 -> ReLU -> 3 (narrower than its input: the
  // per-cell buffers must be sized anew for every cell), against the arithmetic done here.
  BackendOptions o;
  o.threads = 1;
  const auto imgs = images(2, 96);
  ClassicBackend classic({1});
  const DescriptorBatch base = classic.describe(imgs);
  std::mt19937 rng(5);
  auto uni = [&](float lo, float hi) { return std::uniform_real_distribution<float>(lo, hi)(rng); };
  std::vector<float> mean(kClassicChannels), inv(kClassicChannels), w0(7 * kClassicChannels), b0(7), w1(3 * 7), b1(3);
  for (auto& v : mean) v = uni(-0.2f, 0.5f);
  for (auto& v : inv) v = uni(0.5f, 4.0f);
  for (auto* t : {&w0, &b0, &w1, &b1})
    for (auto& v : *t) v = uni(-1, 1);
  StateDict head;
  head.set("input_mean", WeightTensor{{kClassicChannels}, mean, "F32"});
  head.set("input_inv_std", WeightTensor{{kClassicChannels}, inv, "F32"});
  head.set("layer0.weight", WeightTensor{{7, kClassicChannels}, w0, "F32"});
  head.set("layer0.bias", WeightTensor{{7}, b0, "F32"});
  head.set("layer1.weight", WeightTensor{{3, 7}, w1, "F32"});
  head.set("layer1.bias", WeightTensor{{3}, b1, "F32"});
  ModelBlob blob;
  blob.name = "mlp";
  blob.backend = "classic";
  blob.weights = serializeSafetensors(head);
  auto backend = createBackendFromBlob(parseModelBlob(serializeModelBlob(blob)), o);
  ASSERT_EQ(backend->channels(), 3);
  const DescriptorBatch d = backend->describe(imgs);
  const size_t cells = static_cast<size_t>(base.rows) * base.cols;
  double m = 0;
  for (int i = 0; i < d.n; ++i)
    for (size_t k = 0; k < cells; ++k) {
      double h[7];
      for (int u = 0; u < 7; ++u) {
        double a = b0[static_cast<size_t>(u)];
        for (int j = 0; j < kClassicChannels; ++j)
          a += double(w0[static_cast<size_t>(u * kClassicChannels + j)]) *
               (base.image(i)[j * cells + k] - mean[static_cast<size_t>(j)]) * inv[static_cast<size_t>(j)];
        h[u] = a > 0 ? a : 0;
      }
      for (int c = 0; c < 3; ++c) {
        double a = b1[static_cast<size_t>(c)];
        for (int u = 0; u < 7; ++u) a += double(w1[static_cast<size_t>(c * 7 + u)]) * h[u];
        m = std::max(m, std::fabs(a - d.image(i)[c * cells + k]));
      }
    }
  EXPECT_LT(m, 1e-4);
  // Bad heads: a layer of the wrong width, a non-positive inverse std, a stray tensor.
  StateDict wrong = head;
  wrong.set("layer1.weight", WeightTensor{{3, 6}, std::vector<float>(18, 0.f), "F32"});
  blob.weights = serializeSafetensors(wrong);
  EXPECT_NE(errorOf([&] { createBackendFromBlob(blob, o); }).find("layer1.weight"), std::string::npos);
  StateDict zero = head;
  zero.set("input_inv_std", WeightTensor{{kClassicChannels}, std::vector<float>(kClassicChannels, 0.f), "F32"});
  blob.weights = serializeSafetensors(zero);
  EXPECT_NE(errorOf([&] { createBackendFromBlob(blob, o); }).find("positive"), std::string::npos);
  StateDict stray = head;
  stray.set("layer1.extra", WeightTensor{{1}, {0.f}, "F32"});
  blob.weights = serializeSafetensors(stray);
  EXPECT_NE(errorOf([&] { createBackendFromBlob(blob, o); }).find("unexpected tensor"), std::string::npos);
  // The centre weighting travels with the weights: the backend reports it (its describe() stays
  // per cell; patch consumers weight the cells), it round-trips, and a bad value is refused.
  EXPECT_EQ(backend->centreSigma(), 0.0);
  StateDict weighted = head;
  weighted.set("centre_sigma", WeightTensor{{1}, {0.375f}, "F32"});
  blob.weights = serializeSafetensors(weighted);
  auto wb = createBackendFromBlob(blob, o);
  EXPECT_FLOAT_EQ(static_cast<float>(wb->centreSigma()), 0.375f);
  const DescriptorBatch dw = wb->describe(imgs);
  EXPECT_EQ(dw.data, d.data) << "describe() itself is not weighted";
  const ClassicHead parsed = parseClassicHead(weighted, "head");
  EXPECT_FLOAT_EQ(static_cast<float>(parseClassicHead(parsed.toStateDict(), "again").centreSigma), 0.375f);
  EXPECT_NE(parsed.describeShape().find("centre-weighted"), std::string::npos);
  for (float bad : {-0.1f, 11.0f, std::nanf("")}) {
    StateDict b = head;
    b.set("centre_sigma", WeightTensor{{1}, {bad}, "F32"});
    blob.weights = serializeSafetensors(b);
    EXPECT_NE(errorOf([&] { createBackendFromBlob(blob, o); }).find("centre_sigma"), std::string::npos) << bad;
  }
}

TEST(ModelBlob, ParseRefusesGarbage) {
  ModelBlob b;
  b.name = "classic-v1";
  b.backend = "classic";
  const std::string good = serializeModelBlob(b);
  EXPECT_EQ(parseModelBlob(good).name, "classic-v1");
  EXPECT_NE(errorOf([&] { parseModelBlob("short"); }).find("too short"), std::string::npos);
  std::string s = good;
  s[0] = 'X';
  EXPECT_NE(errorOf([&] { parseModelBlob(s); }).find("bad magic"), std::string::npos);
  s = good;
  s[8] = '\xff';
  s[15] = '\x7f';
  EXPECT_NE(errorOf([&] { parseModelBlob(s); }).find("header length"), std::string::npos);
  EXPECT_NE(errorOf([&] { parseModelBlob(good + "x"); }).find("weights length"), std::string::npos);
  EXPECT_NE(errorOf([&] { parseModelBlob(good.substr(0, good.size() - 1)); }), "(no error)");
  ModelBlob u = b;
  u.backend = "vgg";
  EXPECT_NE(errorOf([&] { parseModelBlob(serializeModelBlob(u)); }).find("unknown backend 'vgg'"), std::string::npos);
  ModelBlob w = b;
  w.weights = "not safetensors at all";
  EXPECT_NE(errorOf([&] { parseModelBlob(serializeModelBlob(w), "pack model"); }).find("pack model"), std::string::npos);
  // Every truncation and every single-byte corruption either parses or throws reef::Error.
  for (size_t n = 0; n < good.size(); ++n) {
    try {
      parseModelBlob(good.substr(0, n));
      ADD_FAILURE() << "a truncated blob parsed at " << n;
    } catch (const Error&) {
    }
    std::string c = good;
    c[n] = static_cast<char>(c[n] ^ 0x5a);
    try {
      parseModelBlob(c);
    } catch (const Error&) {
    }
  }
}

TEST(ModelService, ResolvesAndRebuildsReferenceModels) {
  const std::string dir = testing::makeTempDir("model-service");
  auto p = Project::open(testing::labelledReefCopy(dir));
  Database& db = p->db();
  const std::int64_t classic = findModel(db, "classic-v1");
  ASSERT_GT(classic, 0);
  EXPECT_EQ(resolveModel(db, ""), classic) << "the current clustering's model";
  EXPECT_EQ(resolveModel(db, "classic-v1"), classic);
  const std::string m = errorOf([&] { resolveModel(db, "nope"); });
  EXPECT_NE(m.find("classic-v1 (classic)"), std::string::npos) << m;
  BackendOptions rt;
  rt.threads = 1;
  const auto imgs = images(2, 128);
  EXPECT_EQ(maxDiff(ClassicBackend({1}).describe(imgs), openModelBackend(db, classic, rt)->describe(imgs)), 0.0);
  if (!torchAvailable()) return;
  // A resnet18 reference model made from a weights file: rebuilt from the file, checked against it.
  const std::string file = dir + "/w.safetensors";
  writeSafetensors(file, resnet18RandomInit(2));
  EmbedOptions eo;
  eo.backend.backend = "resnet18";
  eo.backend.weights = file;
  eo.backend.threads = 2;
  auto direct = createBackend(eo.backend);
  const std::int64_t id = ensureEmbeddingModel(db, *direct, eo);
  EXPECT_EQ(maxDiff(direct->describe(imgs), openModelBackend(db, id, eo.backend)->describe(imgs)), 0.0);
  writeSafetensors(file, resnet18RandomInit(3));
  const std::string changed = errorOf([&] { loadModelBlob(db, id); });
  EXPECT_NE(changed.find("has changed"), std::string::npos) << changed;
  std::remove(file.c_str());
  const std::string missing = errorOf([&] { loadModelBlob(db, id); });
  EXPECT_NE(missing.find("which is missing"), std::string::npos) << missing;
  // A random-init reference model.
  EmbedOptions ro;
  ro.backend.backend = "resnet18";
  ro.backend.weights = "random";
  ro.backend.randomSeed = 9;
  auto rnd = createBackend(ro.backend);
  const std::int64_t rid = ensureEmbeddingModel(db, *rnd, ro);
  EXPECT_EQ(maxDiff(rnd->describe(imgs), openModelBackend(db, rid, ro.backend)->describe(imgs)), 0.0);
}

}  // namespace
}  // namespace reef
