// Weight files: JSON reader, SHA-256, safetensors, .pth (zip and legacy) without PyTorch, resnet18
// checks, and robustness against truncated, corrupted and random input.

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "core/util/json.h"
#include "core/embed/resnet18.h"
#include "core/embed/sha256.h"
#include "core/embed/weights.h"
#include "core/util/error.h"
#include "core/util/fileio.h"
#include "reference.h"
#include "tests/common/error_of.h"

using namespace reef;
using reef::test::referenceDir;

namespace {

std::string refPath(const std::string& name) { return referenceDir() + "/" + name; }

}  // namespace

TEST(Sha256, KnownVectors) {
  EXPECT_EQ(sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256Hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  // Incremental feeding across block boundaries equals one-shot.
  std::string million(1000000, 'a');
  Sha256 h;
  for (size_t i = 0; i < million.size(); i += 997) h.update(million.data() + i, std::min<size_t>(997, million.size() - i));
  EXPECT_EQ(h.hex(), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Safetensors, RoundTripAndValidation) {
  StateDict sd;
  WeightTensor a;
  a.shape = {2, 3};
  a.data = {1, 2, 3, 4, 5, 6};
  sd.set("a", a);
  WeightTensor b;
  b.shape = {};
  b.data = {42};
  b.dtype = "I64";
  sd.set("b.num", b);
  std::string bytes = serializeSafetensors(sd, {{"format", "pt"}});
  StateDict back = parseSafetensors(bytes, "mem");
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back.find("a")->data, a.data);
  EXPECT_EQ(back.find("a")->shape, a.shape);
  EXPECT_EQ(back.find("b.num")->data[0], 42.0f);
  EXPECT_EQ(back.find("b.num")->dtype, "I64");
  std::string format;
  parseWeights(bytes, "mem", &format);
  EXPECT_EQ(format, "safetensors");
  // Every truncation fails cleanly.
  for (size_t cut = 0; cut < bytes.size(); cut += 3) EXPECT_THROW(parseWeights(bytes.substr(0, cut), "cut"), Error) << cut;
  // Random byte changes: parse or a clean error, never a crash.
  std::mt19937 rng(3);
  for (int i = 0; i < 3000; ++i) {
    std::string m = bytes;
    for (int k = 0; k < 3; ++k) m[rng() % m.size()] = static_cast<char>(rng());
    try {
      parseWeights(m, "fuzz");
    } catch (const Error&) {
    }
  }
}

TEST(WeightFiles, ForeignFilesAreRefused) {
  EXPECT_NE(errorOf([] { parseWeights("\x89PNG\r\n\x1a\n....", "x.png"); }).find("not a weight file"), std::string::npos);
  EXPECT_NE(errorOf([] { parseWeights("", "empty"); }).find("not a weight file"), std::string::npos);
  EXPECT_NE(errorOf([] { readWeightFile("/nonexistent/w.pth"); }).find("/nonexistent/w.pth"), std::string::npos);
  // A zip without data.pkl.
  std::string zip = std::string("PK\x05\x06", 4) + std::string(18, '\0');
  EXPECT_THROW(parseWeights(std::string("PK\x03\x04", 4) + zip, "z"), Error);
}

TEST(TorchFiles, SmallDictValues) {
  REEF_NEED_REFERENCE();
  NpyArray a = readNpy(refPath("small_a.npy"));
  NpyArray h = readNpy(refPath("small_h.npy"));
  for (const char* file : {"small.pth", "small_legacy.pth"}) {
    SCOPED_TRACE(file);
    WeightFile f = readWeightFile(refPath(file));
    EXPECT_EQ(f.format, std::string(file) == "small.pth" ? "pth-zip" : "pth-legacy");
    ASSERT_EQ(f.tensors.size(), 4u);
    const WeightTensor* ta = f.tensors.find("a");
    const WeightTensor* tt = f.tensors.find("at");
    ASSERT_TRUE(ta && tt);
    EXPECT_EQ(ta->shape, (std::vector<std::int64_t>{3, 4}));
    EXPECT_EQ(tt->shape, (std::vector<std::int64_t>{4, 3}));
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 4; ++j) {
        EXPECT_EQ(ta->data[static_cast<size_t>(i * 4 + j)], static_cast<float>(a.data[static_cast<size_t>(i * 4 + j)]));
        EXPECT_EQ(tt->data[static_cast<size_t>(j * 3 + i)], ta->data[static_cast<size_t>(i * 4 + j)]);  // strided view
      }
    const WeightTensor* tb = f.tensors.find("b");
    ASSERT_TRUE(tb);
    EXPECT_EQ(tb->dtype, "I64");
    EXPECT_EQ(tb->data, (std::vector<float>{0, 1, 2, 3, 4}));
    const WeightTensor* th = f.tensors.find("h");
    ASSERT_TRUE(th);
    EXPECT_EQ(th->dtype, "F16");
    for (size_t i = 0; i < 4; ++i) EXPECT_EQ(th->data[i], static_cast<float>(h.data[i]));
  }
  WeightFile c = readWeightFile(refPath("checkpoint.pth"));
  EXPECT_NE(c.tensors.find("w"), nullptr);
}

TEST(TorchFiles, TruncatedCorruptedAndFuzzed) {
  REEF_NEED_REFERENCE();
  for (const char* file : {"small.pth", "small_legacy.pth"}) {
    SCOPED_TRACE(file);
    const std::string bytes = readFile(refPath(file));
    for (size_t cut = 0; cut < bytes.size(); ++cut) EXPECT_THROW(parseWeights(bytes.substr(0, cut), "cut"), Error) << cut;
    std::mt19937 rng(11);
    int parsed = 0;
    for (int i = 0; i < 4000; ++i) {
      std::string m = bytes;
      int flips = 1 + static_cast<int>(rng() % 4);
      for (int k = 0; k < flips; ++k) m[rng() % m.size()] = static_cast<char>(rng());
      try {
        parseWeights(m, "fuzz");
        ++parsed;
      } catch (const Error&) {
      }
    }
    std::printf("%s: %d of 4000 mutations still parsed (the rest: clean errors)\n", file, parsed);
  }
  // A corrupted storage byte in the zip format is caught by the CRC.
  std::string bytes = readFile(refPath("small.pth"));
  auto pos = bytes.find("data/0");
  ASSERT_NE(pos, std::string::npos);
  std::string big = readFile(refPath("resnet18_random.pth"));
  big[big.size() / 2] ^= 0x40;
  EXPECT_NE(errorOf([&] { parseWeights(big, "flipped.pth"); }).find("CRC"), std::string::npos);
}

TEST(ResNet18Weights, AllFormatsAgreeAndCheck) {
  REEF_NEED_REFERENCE();
  WeightFile pth = readWeightFile(refPath("resnet18_random.pth"));
  WeightFile legacy = readWeightFile(refPath("resnet18_random_legacy.pth"));
  WeightFile st = readWeightFile(refPath("resnet18_random.safetensors"));
  EXPECT_EQ(pth.format, "pth-zip");
  EXPECT_EQ(legacy.format, "pth-legacy");
  EXPECT_EQ(st.format, "safetensors");
  EXPECT_EQ(pth.tensors.size(), 122u);  // 100 trunk + 20 num_batches_tracked + fc.weight + fc.bias
  for (const WeightFile* f : {&pth, &legacy, &st}) EXPECT_NO_THROW(checkResNet18Weights(f->tensors, f->path));
  EXPECT_EQ(resnet18WeightsSha256(pth.tensors), resnet18WeightsSha256(st.tensors));
  EXPECT_EQ(resnet18WeightsSha256(pth.tensors), resnet18WeightsSha256(legacy.tensors));
  EXPECT_NE(pth.sha256, st.sha256);
}

TEST(ResNet18Weights, WrongArchitectureAndBadValues) {
  REEF_NEED_REFERENCE();
  WeightFile r34 = readWeightFile(refPath("resnet34_random.pth"));
  std::string e = errorOf([&] { checkResNet18Weights(r34.tensors, "resnet34.pth"); });
  EXPECT_NE(e.find("resnet34"), std::string::npos) << e;
  EXPECT_NE(e.find("layer1.2."), std::string::npos) << e;

  WeightFile st = readWeightFile(refPath("resnet18_random.safetensors"));
  {
    StateDict bad = st.tensors;
    bad.find("layer3.0.conv1.weight")->data[17] = std::nanf("");
    e = errorOf([&] { checkResNet18Weights(bad, "nan.safetensors"); });
    EXPECT_NE(e.find("NaN"), std::string::npos) << e;
    EXPECT_NE(e.find("layer3.0.conv1.weight"), std::string::npos) << e;
  }
  {
    StateDict bad;
    for (const auto& n : st.tensors.names())
      if (n != "layer4.1.bn2.running_var") bad.set(n, *st.tensors.find(n));
    e = errorOf([&] { checkResNet18Weights(bad, "missing"); });
    EXPECT_NE(e.find("missing tensor 'layer4.1.bn2.running_var'"), std::string::npos) << e;
  }
  {
    StateDict bad = st.tensors;
    WeightTensor t = *bad.find("conv1.weight");
    t.shape = {64, 3, 3, 3};
    t.data.resize(64 * 27);
    bad.set("conv1.weight", t);
    e = errorOf([&] { checkResNet18Weights(bad, "shape"); });
    EXPECT_NE(e.find("[64, 3, 3, 3]"), std::string::npos) << e;
  }
  {
    StateDict bad = st.tensors;
    WeightTensor t;
    t.shape = {1};
    t.data = {0};
    bad.set("layer2.0.conv3.weight", t);
    e = errorOf([&] { checkResNet18Weights(bad, "r50"); });
    EXPECT_NE(e.find("resnet50"), std::string::npos) << e;
  }
}

TEST(ResNet18Weights, RandomInitIsDeterministicAndValid) {
  StateDict a = resnet18RandomInit(0), b = resnet18RandomInit(0), c = resnet18RandomInit(1);
  EXPECT_NO_THROW(checkResNet18Weights(a, "random"));
  EXPECT_EQ(resnet18WeightsSha256(a), resnet18WeightsSha256(b));
  EXPECT_NE(resnet18WeightsSha256(a), resnet18WeightsSha256(c));
  // kaiming_normal_(fan_out): conv1 std = sqrt(2 / (64 * 49)).
  const auto& w = a.find("conv1.weight")->data;
  double s = 0;
  for (float v : w) s += double(v) * v;
  EXPECT_NEAR(std::sqrt(s / w.size()), std::sqrt(2.0 / (64 * 49)), 0.002);
  EXPECT_EQ(resnet18Spec().size(), 100u);
}
