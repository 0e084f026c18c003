// trackSource on a scene with known motion (tests/core/track/warp_scene.h): accuracy of the tracks,
// the motion filter, random patches, streaming, options and statistics.

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "core/track/tracker.h"
#include "core/util/error.h"
#include "core/util/job.h"
#include "core/video/frame_source.h"
#include "tests/core/track/warp_scene.h"

namespace fs = std::filesystem;
using reef::PatchSequence;
using reef::TrackOptions;
using reef::test::WarpScene;
using reef::test::WarpSceneOptions;

namespace {

cv::Point2d centre(const cv::Rect& r) { return cv::Point2d(r.x + r.width / 2.0, r.y + r.height / 2.0); }

struct TempDir {
  TempDir() {
    std::random_device rd;
    path = fs::temp_directory_path() / ("reef_track_test_" + std::to_string(rd()));
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  fs::path path;
};

struct Result {
  std::vector<PatchSequence> sequences;
  reef::TrackStats stats;
};

Result track(const std::string& dir, const TrackOptions& options, const reef::FrameSourceOptions& so = {}) {
  reef::FrameSource source(dir, so);
  reef::SilentJobContext ctx;
  Result r;
  r.stats = reef::trackSource(source, options, [&](PatchSequence&& s) { r.sequences.push_back(std::move(s)); }, ctx);
  return r;
}

struct Accuracy {
  long long steps = 0;    // patches after the first of a tracked sequence
  long long within = 0;   // ... within `tolerance` px of the true motion of the previous centre
  double meanError = 0;
  double share() const { return steps ? double(within) / steps : 0.0; }
};

Accuracy accuracy(const std::vector<PatchSequence>& seqs, const WarpScene& scene, double tolerance,
                  bool skipSprite = false) {
  Accuracy a;
  double sum = 0;
  for (const PatchSequence& s : seqs) {
    if (s.kind != PatchSequence::Kind::Tracked) continue;
    for (std::size_t k = 1; k < s.patches.size(); ++k) {
      const auto& p = s.patches[k - 1];
      const auto& q = s.patches[k];
      if (skipSprite && (scene.onSprite(p.frameIndex, centre(p.box), 10) || scene.onSprite(q.frameIndex, centre(q.box), 10)))
        continue;
      const cv::Point2d expected = scene.transfer(p.frameIndex, q.frameIndex, centre(p.box));
      const double err = cv::norm(expected - centre(q.box));
      ++a.steps;
      sum += err;
      if (err <= tolerance) ++a.within;
    }
  }
  a.meanError = a.steps ? sum / a.steps : 0.0;
  return a;
}

class TrackerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    s_plainDir = new TempDir;
    s_plain = new WarpScene(WarpSceneOptions{});
    s_plain->writeFolder(s_plainDir->path.string());
  }
  static void TearDownTestSuite() {
    delete s_plainDir;
    delete s_plain;
  }
  static TempDir* s_plainDir;
  static WarpScene* s_plain;
};
TempDir* TrackerTest::s_plainDir = nullptr;
WarpScene* TrackerTest::s_plain = nullptr;

}  // namespace

TEST(TrackOptionsTest, DefaultsAreValidAndBadFieldsAreNamed) {
  EXPECT_NO_THROW(TrackOptions{}.check());
  const TrackOptions d;
  EXPECT_EQ(d.orbFeatures, 500);
  EXPECT_FLOAT_EQ(d.orbScaleFactor, 1.2f);
  EXPECT_EQ(d.orbLevels, 8);
  EXPECT_EQ(d.orbFastThreshold, 20);
  EXPECT_EQ(d.maxMatches, 20);
  EXPECT_EQ(d.patchSize, 128);
  EXPECT_DOUBLE_EQ(d.nmsIou, 0.4);
  EXPECT_EQ(d.minLength, 2);
  EXPECT_EQ(d.maxLength, 30);
  EXPECT_EQ(d.randomPerFrame, 10);

  auto expectBad = [](auto mutate, const char* field) {
    TrackOptions o;
    mutate(o);
    try {
      o.check();
      ADD_FAILURE() << field << ": no error";
    } catch (const reef::OptionError& e) {  // the table's key (core/util/options.h)
      EXPECT_EQ(e.field(), field) << e.what();
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  expectBad([](TrackOptions& o) { o.orbFeatures = 0; }, "orb_features");
  expectBad([](TrackOptions& o) { o.orbScaleFactor = 1.0f; }, "orb_scale_factor");
  expectBad([](TrackOptions& o) { o.orbLevels = 0; }, "orb_levels");
  expectBad([](TrackOptions& o) { o.orbFastThreshold = 0; }, "orb_fast_threshold");
  expectBad([](TrackOptions& o) { o.maxMatches = 0; }, "max_matches");
  expectBad([](TrackOptions& o) { o.maxDistance = 300; }, "max_distance");
  expectBad([](TrackOptions& o) { o.ransacThreshold = 0; }, "ransac_threshold");
  expectBad([](TrackOptions& o) { o.patchSize = 4; }, "patch_size");
  expectBad([](TrackOptions& o) { o.nmsIou = 1.5; }, "nms_iou");
  expectBad([](TrackOptions& o) { o.minLength = 1; }, "min_length");
  expectBad([](TrackOptions& o) { o.maxLength = 1; }, "max_length");
  expectBad([](TrackOptions& o) { o.randomPerFrame = -1; }, "random_per_frame");
  expectBad([](TrackOptions& o) { o.randomCandidates = 5; }, "random_candidates");
  expectBad([](TrackOptions& o) { o.randomMaxKeypoints = -2; }, "random_max_keypoints");
}

TEST(BoxIou, Values) {
  EXPECT_DOUBLE_EQ(reef::boxIou(cv::Rect(0, 0, 10, 10), cv::Rect(0, 0, 10, 10)), 1.0);
  EXPECT_DOUBLE_EQ(reef::boxIou(cv::Rect(0, 0, 10, 10), cv::Rect(20, 0, 10, 10)), 0.0);
  EXPECT_NEAR(reef::boxIou(cv::Rect(0, 0, 10, 10), cv::Rect(5, 0, 10, 10)), 50.0 / 150.0, 1e-12);
  EXPECT_DOUBLE_EQ(reef::boxIou(cv::Rect(), cv::Rect(0, 0, 10, 10)), 0.0);
}

TEST_F(TrackerTest, TracksFollowTheTrueMotion) {
  TrackOptions o;
  o.randomPerFrame = 0;
  const Result r = track(s_plainDir->path.string(), o);
  ASSERT_GT(r.stats.sequences, 10);
  const Accuracy a = accuracy(r.sequences, *s_plain, 4.0);
  std::printf("[warp scene] %lld sequences, %lld steps, %.1f%% within 4 px, mean error %.2f px\n",
              static_cast<long long>(r.stats.sequences), a.steps, 100 * a.share(), a.meanError);
  ASSERT_GT(a.steps, 100);
  EXPECT_GE(a.share(), 0.9);
  EXPECT_EQ(r.stats.framesSampled, s_plain->frames());
  EXPECT_EQ(r.stats.framesRead, s_plain->frames());

  // Structure of every sequence.
  const cv::Rect frameRect(cv::Point(0, 0), s_plain->frameSize());
  long long longOnes = 0;
  for (const PatchSequence& s : r.sequences) {
    ASSERT_EQ(s.kind, PatchSequence::Kind::Tracked);
    ASSERT_GE(s.patches.size(), 2u);
    ASSERT_LE(s.patches.size(), 30u);
    if (s.patches.size() >= 5) ++longOnes;
    for (std::size_t k = 0; k < s.patches.size(); ++k) {
      const auto& p = s.patches[k];
      EXPECT_EQ(p.box.size(), cv::Size(128, 128));
      EXPECT_EQ((p.box & frameRect), p.box) << "box cut by the border";
      EXPECT_EQ(p.image.size(), cv::Size(128, 128));
      EXPECT_EQ(p.image.type(), CV_8UC3);
      if (k > 0) {
        EXPECT_EQ(p.frameIndex, s.patches[k - 1].frameIndex + 1);
      }
    }
  }
  EXPECT_GT(longOnes, 0) << "no sequence survives 5 frames";
}

TEST_F(TrackerTest, PatchesAreTheFramePixelsAndBoxesAreInSourcePixels) {
  TrackOptions o;
  o.randomPerFrame = 3;
  const Result r = track(s_plainDir->path.string(), o);
  int checked = 0;
  for (const PatchSequence& s : r.sequences) {
    for (const auto& p : s.patches) {
      if (checked++ % 7) continue;
      const cv::Mat f = cv::imread((s_plainDir->path / ("frame_" + std::to_string(p.frameIndex) + ".png")).string());
      ASSERT_FALSE(f.empty());
      EXPECT_EQ(cv::norm(f(p.box), p.image, cv::NORM_INF), 0.0) << "patch pixels differ from the frame";
    }
  }
  ASSERT_GT(checked, 20);

  // Downscaled by 0.5: boxes are 256 px in source pixels, the image is the 128 px cut of the
  // downscaled frame, and the tracks still follow the true motion (in source pixels).
  reef::FrameSourceOptions so;
  so.downscale = 0.5;
  TrackOptions o2;
  o2.randomPerFrame = 0;
  const Result h = track(s_plainDir->path.string(), o2, so);
  ASSERT_GT(h.stats.sequences, 3);
  for (const PatchSequence& s : h.sequences) {
    for (const auto& p : s.patches) {
      EXPECT_EQ(p.box.size(), cv::Size(256, 256));
      EXPECT_EQ(p.image.size(), cv::Size(128, 128));
      EXPECT_EQ(p.box.x % 2, 0);
    }
  }
  const auto& p = h.sequences.front().patches.front();
  const cv::Mat f = cv::imread((s_plainDir->path / ("frame_" + std::to_string(p.frameIndex) + ".png")).string());
  cv::Mat small;
  cv::resize(f, small, cv::Size(f.cols / 2, f.rows / 2), 0, 0, cv::INTER_AREA);
  const cv::Rect inSmall(p.box.x / 2, p.box.y / 2, 128, 128);
  EXPECT_EQ(cv::norm(small(inSmall), p.image, cv::NORM_INF), 0.0);
  const Accuracy a = accuracy(h.sequences, *s_plain, 4.0);
  std::printf("[warp scene, downscale 0.5] %lld steps, %.1f%% within 4 source px, mean error %.2f px\n", a.steps,
              100 * a.share(), a.meanError);
  EXPECT_GE(a.share(), 0.9);
}

TEST_F(TrackerTest, StatisticsMatchTheSink) {
  const Result r = track(s_plainDir->path.string(), TrackOptions{});
  long long tracked = 0, random = 0, patches = 0;
  std::map<int, std::int64_t> hist;
  for (const PatchSequence& s : r.sequences) {
    patches += static_cast<long long>(s.patches.size());
    if (s.kind == PatchSequence::Kind::Tracked) {
      ++tracked;
      ++hist[static_cast<int>(s.patches.size())];
    } else {
      ++random;
    }
  }
  EXPECT_EQ(r.stats.sequences, tracked);
  EXPECT_EQ(r.stats.randomSequences, random);
  EXPECT_EQ(r.stats.patches, patches);
  EXPECT_EQ(r.stats.lengthHistogram, hist);
  EXPECT_GT(random, 0);
  EXPECT_LE(random, 10LL * s_plain->frames());
  EXPECT_GT(r.stats.seconds, 0.0);
}

TEST_F(TrackerTest, StreamingAndMaxLength) {
  reef::FrameSource source(s_plainDir->path.string());
  std::int64_t lastReported = 0;
  reef::CallbackJobContext ctx([&](std::int64_t done, std::int64_t total, const std::string& text) {
    lastReported = done;
    EXPECT_EQ(total, 30);
    EXPECT_NE(text.find("tracking"), std::string::npos);
  });
  TrackOptions o;
  o.maxLength = 5;
  o.randomPerFrame = 0;
  std::vector<std::int64_t> emittedAt;
  int full = 0;
  const reef::TrackStats stats = reef::trackSource(
      source, o,
      [&](PatchSequence&& s) {
        emittedAt.push_back(lastReported);
        EXPECT_GE(s.patches.size(), 2u);
        EXPECT_LE(s.patches.size(), 5u);
        if (s.patches.size() == 5) {
          ++full;
          // Emitted as soon as it is full: its last patch is the frame being processed.
          EXPECT_EQ(s.patches.back().frameIndex, lastReported);
        }
      },
      ctx);
  ASSERT_FALSE(emittedAt.empty());
  EXPECT_GT(full, 0);
  EXPECT_LT(emittedAt.front(), 10) << "nothing was emitted before the end: not streaming";
  EXPECT_EQ(stats.sequences, static_cast<std::int64_t>(emittedAt.size()));
}

TEST_F(TrackerTest, MinLengthDropsShortSequences) {
  TrackOptions o;
  o.minLength = 4;
  o.randomPerFrame = 0;
  const Result r = track(s_plainDir->path.string(), o);
  ASSERT_GT(r.stats.sequences, 0);
  for (const PatchSequence& s : r.sequences) {
    EXPECT_GE(s.patches.size(), 4u);
  }
  EXPECT_EQ(r.stats.lengthHistogram.count(2), 0u);
  EXPECT_EQ(r.stats.lengthHistogram.count(3), 0u);
}

TEST_F(TrackerTest, PreferContinuationGivesLongerTracks) {
  TrackOptions on, off;
  on.randomPerFrame = off.randomPerFrame = 0;
  off.preferContinuation = false;
  const Result a = track(s_plainDir->path.string(), on);
  const Result b = track(s_plainDir->path.string(), off);
  auto meanLength = [](const Result& r) {
    long long n = 0, sum = 0;
    for (const auto& [len, c] : r.stats.lengthHistogram) {
      n += c;
      sum += len * c;
    }
    return n ? double(sum) / n : 0.0;
  };
  std::printf("[warp scene] mean length: preferContinuation on %.2f, off %.2f\n", meanLength(a), meanLength(b));
  EXPECT_GT(meanLength(a), meanLength(b));
}

TEST_F(TrackerTest, CancellationStopsTheJob) {
  reef::FrameSource source(s_plainDir->path.string());
  int reports = 0;
  reef::CallbackJobContext* self = nullptr;
  reef::CallbackJobContext ctx([&](std::int64_t, std::int64_t, const std::string&) {
    if (++reports == 5) self->cancel();
  });
  self = &ctx;
  EXPECT_THROW(reef::trackSource(source, TrackOptions{}, [](PatchSequence&&) {}, ctx), reef::Cancelled);
  EXPECT_LT(source.framesSampled(), 10);
}

TEST_F(TrackerTest, SinkExceptionsPropagate) {
  reef::FrameSource source(s_plainDir->path.string());
  reef::SilentJobContext ctx;
  EXPECT_THROW(reef::trackSource(source, TrackOptions{}, [](PatchSequence&&) { throw reef::Error("disk full"); }, ctx),
               reef::Error);
  reef::FrameSource source2(s_plainDir->path.string());
  TrackOptions bad;
  bad.maxLength = 0;
  EXPECT_THROW(reef::trackSource(source2, bad, [](PatchSequence&&) {}, ctx), reef::Error);
}

TEST(TrackerMotionFilter, RansacRejectsAnIndependentlyMovingObject) {
  // The sprite moves against the camera; its matches are exact copies (distance ~0) and so rank
  // first, but they disagree with the frame-to-frame homography of the seabed.
  WarpSceneOptions so;
  so.sprite = true;
  so.frames = 20;
  const WarpScene scene(so);
  TempDir dir;
  scene.writeFolder(dir.path.string());
  auto spriteSteps = [&](const Result& r) {
    long long n = 0;
    for (const PatchSequence& s : r.sequences)
      for (std::size_t k = 1; k < s.patches.size(); ++k)
        if (scene.onSprite(s.patches[k].frameIndex, centre(s.patches[k].box)) &&
            scene.onSprite(s.patches[k - 1].frameIndex, centre(s.patches[k - 1].box)))
          ++n;
    return n;
  };
  TrackOptions on, off;
  on.randomPerFrame = off.randomPerFrame = 0;
  off.ransac = false;
  const Result a = track(dir.path.string(), on);
  const Result b = track(dir.path.string(), off);
  const Accuracy accOn = accuracy(a.sequences, scene, 4.0);
  const Accuracy accOff = accuracy(b.sequences, scene, 4.0);
  std::printf("[sprite scene] steps on the sprite: RANSAC on %lld, off %lld; seabed-motion accuracy on %.1f%%, off %.1f%%\n",
              spriteSteps(a), spriteSteps(b), 100 * accOn.share(), 100 * accOff.share());
  EXPECT_GT(spriteSteps(b), 5) << "the scene does not exercise the filter";
  EXPECT_LE(spriteSteps(a), 1);
  EXPECT_GE(accOn.share(), 0.9);
  EXPECT_GT(accOn.share(), accOff.share());
}

TEST(TrackerRandomPatches, LandWhereKeypointsAreSparseAndDoNotOverlap) {
  WarpSceneOptions so;
  so.flatLeft = true;
  so.frames = 12;
  so.speedX = 1.0;
  const WarpScene scene(so);
  TempDir dir;
  scene.writeFolder(dir.path.string());
  TrackOptions o;
  o.randomPerFrame = 4;
  const Result r = track(dir.path.string(), o);
  std::map<int, std::vector<cv::Rect>> tracked, random;
  for (const PatchSequence& s : r.sequences) {
    for (const auto& p : s.patches) (s.kind == PatchSequence::Kind::Random ? random : tracked)[p.frameIndex].push_back(p.box);
    if (s.kind == PatchSequence::Kind::Random) {
      EXPECT_EQ(s.patches.size(), 1u);
    }
  }
  long long total = 0, flat = 0;
  double flatArea = 0;
  for (int i = 0; i < scene.frames(); ++i) {
    const cv::Mat mask = scene.flatMask(i);
    flatArea += cv::countNonZero(mask) / double(mask.total());
    const auto& boxes = random[i];
    EXPECT_LE(boxes.size(), 4u);
    for (std::size_t a = 0; a < boxes.size(); ++a) {
      ++total;
      const cv::Point c(boxes[a].x + 64, boxes[a].y + 64);
      if (mask.at<uchar>(c) != 0) ++flat;
      for (std::size_t b = a + 1; b < boxes.size(); ++b) EXPECT_LE(reef::boxIou(boxes[a], boxes[b]), 0.4);
      for (const cv::Rect& t : tracked[i]) EXPECT_LE(reef::boxIou(boxes[a], t), 0.4);
    }
  }
  flatArea /= scene.frames();
  std::printf("[random patches] %lld boxes, %.0f%% on the flat part (which is %.0f%% of the frame)\n", total,
              100.0 * flat / std::max(1LL, total), 100 * flatArea);
  EXPECT_GE(total, 3LL * scene.frames());
  EXPECT_GE(double(flat) / total, 0.8);
  EXPECT_LT(flatArea, 0.5);

  // Deterministic for a seed, different for another.
  const Result again = track(dir.path.string(), o);
  TrackOptions other = o;
  other.seed = 99;
  const Result moved = track(dir.path.string(), other);
  auto randomBoxes = [](const Result& x) {
    std::vector<cv::Rect> v;
    for (const PatchSequence& s : x.sequences)
      if (s.kind == PatchSequence::Kind::Random) v.push_back(s.patches[0].box);
    return v;
  };
  EXPECT_EQ(randomBoxes(r), randomBoxes(again));
  EXPECT_NE(randomBoxes(r), randomBoxes(moved));

  // A keypoint cap refuses textured candidates.
  TrackOptions capped = o;
  capped.randomMaxKeypoints = 0;
  const Result c = track(dir.path.string(), capped);
  EXPECT_GT(c.stats.randomSequences, 0);
  EXPECT_LE(c.stats.randomSequences, r.stats.randomSequences);
}
