// The dive pack (round trip, refusals) and the runtime that runs from it alone (process, replay over
// a video and an image folder, overlay video, a video that ends early).
#include "core/search/pack.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include <fstream>
#include <random>
#include <sstream>

#include "core/embed/classic.h"
#include "core/embed/resnet18.h"
#include "core/embed/sha256.h"
#include "core/search/exemplars.h"
#include "core/search/runtime.h"
#include "core/util/error.h"
#include "core/util/fileio.h"
#include "core/util/job.h"
#include "search_test_util.h"

namespace reef {
namespace {

// A frame of even texture (so region sums differ only where the odd patch is).
cv::Mat plainFrame(cv::Size size, int seed) {
  cv::Mat f(size, CV_8UC3);
  cv::RNG rng(static_cast<std::uint64_t>(seed));
  rng.fill(f, cv::RNG::NORMAL, cv::Scalar(90, 110, 70), cv::Scalar(12, 12, 12));
  return f;
}

DivePack oddPack() {
  ClassicBackend backend(ClassicOptions{1});
  DivePack p;
  p.search = "odd";
  BackendOptions bo;
  p.model = blobFromBackendOptions(bo);
  p.steer.holdSeconds = 2.0;
  p.exemplars = describeExemplars(backend, {{test::oddPatch(), 1.0, false, "odd"}});
  return p;
}

DivePack classicPack(std::shared_ptr<DescriptorBackend>* backendOut = nullptr) {
  auto backend = std::make_shared<ClassicBackend>(ClassicOptions{1});
  cv::Mat world = test::seabed({0, 0}, {640, 480});
  DivePack p;
  p.search = "brain";
  BackendOptions bo;
  bo.backend = "classic";
  p.model = blobFromBackendOptions(bo);
  p.engine.fit = FitMode::Letterbox;
  p.engine.negativeGain = 0.7;
  p.steer.holdSeconds = 2.0;
  p.exemplars = describeExemplars(*backend, {{test::oddPatch(), 1.0, false, "odd"},
                                             {exemplarImage(world, cv::Rect(10, 10, 128, 128)), 0.5, false, "w1"},
                                             {exemplarImage(world, cv::Rect(300, 200, 128, 128)), 0.4, true, "neg"}});
  p.provenance.set("project", "test.reef");
  if (backendOut) *backendOut = backend;
  return p;
}

std::string rechecksum(std::string bytes) {
  Sha256 sha;
  sha.update(bytes.data(), bytes.size() - 32);
  auto d = sha.digest();
  bytes.replace(bytes.size() - 32, 32, reinterpret_cast<const char*>(d.data()), 32);
  return bytes;
}

void expectError(const std::function<void()>& f, const std::string& part) {
  try {
    f();
    FAIL() << "expected reef::Error containing '" << part << "'";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
  }
}

TEST(DivePack, RoundTripGivesIdenticalHeatmaps) {
  std::shared_ptr<DescriptorBackend> backend;
  DivePack p = classicPack(&backend);
  const std::string bytes = serializePack(p);
  DivePack q = parsePack(bytes);
  EXPECT_EQ(q.search, "brain");
  EXPECT_EQ(q.model.name, p.model.name);
  EXPECT_EQ(q.engine.fit, FitMode::Letterbox);
  EXPECT_DOUBLE_EQ(q.engine.negativeGain, 0.7);
  EXPECT_EQ(q.engine.centre, Centre::Frame);
  EXPECT_DOUBLE_EQ(q.steer.holdSeconds, 2.0);
  ASSERT_EQ(q.exemplars.size(), 3u);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(q.exemplars[k].data, p.exemplars[k].data);
    EXPECT_EQ(q.exemplars[k].weight, p.exemplars[k].weight);
    EXPECT_EQ(q.exemplars[k].negative, p.exemplars[k].negative);
    EXPECT_EQ(q.exemplars[k].label, p.exemplars[k].label);
  }
  EXPECT_EQ(q.provenance["project"].asString(), "test.reef");
  // Serialising again gives the same bytes.
  EXPECT_EQ(serializePack(q), bytes);
  // The runtime from the pack alone gives the heatmap of the engine the pack was made from.
  SearchEngine original(backend, p.exemplars, p.engine);
  DiveRuntime rt(q);
  cv::Mat frame = test::seabed({-500, 900}, {640, 360});
  test::oddPatch().copyTo(frame(cv::Rect(400, 100, 128, 128)));
  EXPECT_EQ(cv::norm(rt.heatmap(frame).map, original.heatmap(frame).map, cv::NORM_INF), 0.0);
  // And through a file.
  const std::string path = test::tempDir("pack") + "/brain.pack";
  writePackFile(p, path);
  auto loaded = DiveRuntime::load(path);
  EXPECT_EQ(cv::norm(loaded->heatmap(frame).map, original.heatmap(frame).map, cv::NORM_INF), 0.0);
}

TEST(DivePack, APackWithoutCentringReadsAsTheRawCosine) {
  DivePack p = classicPack();
  const std::string bytes = serializePack(p);
  // A header as written before centring existed: the key renamed (same length, so the offsets hold).
  const std::string key = "\"centre\":\"frame\"";
  const std::size_t at = bytes.find(key);
  ASSERT_NE(at, std::string::npos);
  EXPECT_EQ(bytes[8], 2);  // centred packs are version 2: older runtimes refuse them
  std::string old = bytes;
  old.replace(at, key.size(), "\"centrX\":\"frame\"");
  old[8] = 1;
  DivePack q = parsePack(rechecksum(old));
  EXPECT_EQ(q.engine.centre, Centre::None);
  // Written again without centring, it stays a version-1 pack.
  EXPECT_EQ(serializePack(q)[8], 1);
  // A version-2 pack without the key, or a version-1 pack that centres, is damaged.
  old[8] = 2;
  expectError([&] { parsePack(rechecksum(old)); }, "does not match its engine centring");
  std::string v1 = bytes;
  v1[8] = 1;
  expectError([&] { parsePack(rechecksum(v1)); }, "does not match its engine centring");
  std::string bad = bytes;
  bad.replace(at, key.size(), "\"centre\":\"fancy\"");
  expectError([&] { parsePack(rechecksum(bad)); }, "unknown centring 'fancy'");
}

TEST(DivePack, ResNet18RandomRoundTrip) {
  if (!torchAvailable()) GTEST_SKIP() << "this build has no LibTorch";
  BackendOptions bo;
  bo.backend = "resnet18";
  bo.weights = "random";
  bo.threads = 1;
  bo.randomSeed = 5;
  std::shared_ptr<DescriptorBackend> backend = createBackend(bo);
  DivePack p;
  p.model = blobFromBackendOptions(bo);
  p.exemplars = describeExemplars(*backend, {{test::oddPatch(), 1.0, false, "odd"}});
  DivePack q = parsePack(serializePack(p));
  RuntimeOptions ro;
  ro.threads = 1;
  DiveRuntime rt(q, ro);
  SearchEngine original(backend, p.exemplars, p.engine);
  cv::Mat frame = test::seabed({0, 0}, {512, 512});
  EXPECT_LT(cv::norm(rt.heatmap(frame).map, original.heatmap(frame).map, cv::NORM_INF), 1e-5);
}

TEST(DivePack, RefusesNewerVersionBadChecksumTruncationAndGarbage) {
  const std::string bytes = serializePack(classicPack());
  // A newer version (checksum made valid, so the version is what is refused).
  std::string newer = bytes;
  newer[8] = static_cast<char>(kPackVersion + 1);
  expectError([&] { parsePack(rechecksum(newer), "x.pack"); }, "newer ReefSearch");
  // One flipped byte inside the exemplar data.
  std::string flipped = bytes;
  flipped[bytes.size() - 100] ^= 0x20;
  expectError([&] { parsePack(flipped, "x.pack"); }, "checksum mismatch");
  // Truncated anywhere.
  for (std::size_t n : {std::size_t(0), std::size_t(4), std::size_t(8), std::size_t(15), std::size_t(16),
                        std::size_t(40), bytes.size() / 3, bytes.size() / 2, bytes.size() - 33, bytes.size() - 1}) {
    EXPECT_THROW(parsePack(bytes.substr(0, n), "x.pack"), Error) << n;
  }
  expectError([&] { parsePack(bytes.substr(0, bytes.size() / 2), "x.pack"); }, "truncated");
  // Extra bytes.
  EXPECT_THROW(parsePack(bytes + "extra", "x.pack"), Error);
  // Not a pack at all.
  expectError([&] { parsePack("PK\x03\x04 some zip file", "x.pack"); }, "not a ReefSearch dive pack");
  std::mt19937 rng(3);
  for (int trial = 0; trial < 50; ++trial) {
    std::string g = bytes;
    // Random damage after the magic, with a valid checksum: the parser must still refuse cleanly or parse.
    for (int k = 0; k < 4; ++k) g[16 + rng() % (g.size() - 48)] = static_cast<char>(rng());
    try {
      parsePack(rechecksum(g), "x.pack");
    } catch (const Error&) {
    }
  }
  // A damaged header with a valid checksum (a buggy writer): refused, naming the pack.
  std::string badJson = bytes;
  badJson[24] = 'X';  // the header JSON's opening brace
  expectError([&] { parsePack(rechecksum(badJson), "x.pack"); }, "x.pack");
  // A file path is named in the message.
  const std::string dir = test::tempDir("pack_bad");
  writeFileAtomic(dir + "/bad.pack", flipped);
  expectError([&] { readPackFile(dir + "/bad.pack"); }, "bad.pack");
}

TEST(DiveRuntime, ProcessFollowsTheHold) {
  DivePack p = oddPack();  // hold 2 s
  DiveRuntime rt(p);
  cv::Mat frame = plainFrame({480, 320}, 1);
  test::oddPatch().copyTo(frame(cv::Rect(340, 100, 128, 128)));  // the odd patch on the right
  RuntimeOutput a = rt.process(frame, 0.0);
  EXPECT_TRUE(a.decision.evaluated);
  EXPECT_EQ(a.decision.decision, Roll::Right);
  EXPECT_EQ(a.heatmap.size(), frame.size());
  EXPECT_GT(a.timings.descriptorMs, 0);
  RuntimeOutput b = rt.process(frame, 1.0);  // held
  EXPECT_FALSE(b.decision.evaluated);
  EXPECT_TRUE(b.heatmap.empty());
  EXPECT_EQ(b.decision.decision, Roll::Right);
  RuntimeOutput c = rt.process(frame, 2.0);
  EXPECT_TRUE(c.decision.evaluated);
  EXPECT_THROW(rt.process(frame, 1.5), Error);
  EXPECT_THROW(rt.process(cv::Mat(), 3.0), Error);
}

std::string writeVideo(const std::string& path, int frames, double fps) {
  cv::VideoWriter w(path, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps, cv::Size(320, 240), true);
  EXPECT_TRUE(w.isOpened());
  for (int i = 0; i < frames; ++i) {
    cv::Mat f = plainFrame({320, 240}, i);
    // The odd patch sweeps from left to right.
    cv::Mat patch;
    cv::resize(test::oddPatch(), patch, {96, 96});
    patch.copyTo(f(cv::Rect(std::min(224, i * 224 / std::max(1, frames - 1)), 70, 96, 96)));
    w.write(f);
  }
  return path;
}

class CountingContext : public JobContext {
 public:
  void report(std::int64_t, std::int64_t, const std::string&) override {}
  void note(const std::string& text) override { notes += text + "\n"; }
  std::string notes;
};

TEST(DiveRuntime, ReplayWritesCsvAndOverlayAndSaysWhenAVideoEndsEarly) {
  const std::string dir = test::tempDir("replay");
  const std::string video = writeVideo(dir + "/sweep.avi", 40, 10.0);
  DivePack p = oddPack();
  p.steer.holdSeconds = 1.0;
  DiveRuntime rt(p);
  ReplayOptions o;
  o.csvPath = dir + "/decisions.csv";
  o.overlayPath = dir + "/overlay.avi";
  CountingContext ctx;
  ReplayReport rep = replay(rt, video, o, ctx);
  EXPECT_EQ(rep.frames, 40);
  EXPECT_FALSE(rep.truncated);
  EXPECT_GT(rep.evaluated, 3);
  EXPECT_LT(rep.evaluated, 40);  // holds skip frames
  EXPECT_GT(rep.left, 0);        // the patch starts on the left ...
  EXPECT_GT(rep.right, 0);       // ... and ends on the right
  std::istringstream csv(readFile(o.csvPath));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, steerCsvHeader());
  std::vector<std::string> lines;
  while (std::getline(csv, line)) lines.push_back(line);
  EXPECT_EQ(lines.size(), 40u);
  // replay() decodes and fits on a reader thread while the runtime describes: its decisions are
  // exactly those of feeding the frames one by one through process().
  {
    DiveRuntime sequential(p);
    cv::VideoCapture in(video);
    cv::Mat frame;
    for (int i = 0; in.read(frame); ++i) {
      const RuntimeOutput out = sequential.process(frame, i / 10.0);
      ASSERT_LT(static_cast<std::size_t>(i), lines.size());
      EXPECT_EQ(lines[static_cast<std::size_t>(i)], steerCsvLine(i, out.decision)) << "frame " << i;
    }
  }
  cv::VideoCapture cap(o.overlayPath);
  ASSERT_TRUE(cap.isOpened());
  EXPECT_EQ(static_cast<int>(cap.get(cv::CAP_PROP_FRAME_COUNT)), 40);
  // .mp4: either the encoder exists, or the message says to use .avi.
  try {
    cv::VideoWriter w = openOverlayWriter(dir + "/o.mp4", 10, {320, 240});
    EXPECT_TRUE(w.isOpened());
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(".avi"), std::string::npos) << e.what();
  }
  expectError([&] { openOverlayWriter(dir + "/o.mkv", 10, {320, 240}); }, ".avi");

  // Half the video file: decisions for what is there, and a note.
  const std::string bytes = readFile(video);
  writeFileAtomic(dir + "/half.avi", bytes.substr(0, bytes.size() / 2));
  DiveRuntime rt2(p);
  ReplayOptions o2;
  o2.csvPath = dir + "/half.csv";
  CountingContext ctx2;
  ReplayReport half = replay(rt2, dir + "/half.avi", o2, ctx2);
  EXPECT_TRUE(half.truncated);
  EXPECT_GT(half.frames, 0);
  EXPECT_LT(half.frames, 40);
  EXPECT_NE(ctx2.notes.find("ended early"), std::string::npos) << ctx2.notes;
  EXPECT_TRUE(half.toJson()["truncated"].asBool());
}

TEST(DiveRuntime, ReplayOverAnImageFolderAndABrokenImage) {
  const std::string dir = test::tempDir("replay_folder");
  for (int i = 0; i < 5; ++i) cv::imwrite(dir + "/f" + std::to_string(i) + ".png", test::seabed({i * 50, 0}, {256, 192}));
  DivePack p = classicPack();
  DiveRuntime rt(p);
  SilentJobContext ctx;
  ReplayOptions o;
  ReplayReport rep = replay(rt, dir, o, ctx);
  EXPECT_EQ(rep.frames, 5);
  std::ofstream(dir + "/f5.png") << "not an image";
  DiveRuntime rt2(p);
  expectError([&] { replay(rt2, dir, o, ctx); }, "f5.png");
  expectError([&] { replay(rt2, dir + "/nothing-here.avi", o, ctx); }, "nothing-here.avi");
}

}  // namespace
}  // namespace reef
