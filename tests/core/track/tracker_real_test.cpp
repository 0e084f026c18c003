// trackSource on real underwater footage under $REEF_SHARED_DATA (set by reef_add_gtest): the
// Sea-thru D3 stills (image folder), the two Brackish 1080p clips, the SUBVO pool frames. Each set
// is skipped cleanly when absent. Asserts sane figures and prints sequences, patches and the length
// histogram per set.

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "core/track/tracker.h"
#include "core/util/job.h"
#include "core/video/frame_source.h"

namespace fs = std::filesystem;
using reef::PatchSequence;

namespace {

struct RealSet {
  const char* name;
  const char* relative;  // under $REEF_SHARED_DATA
  int minSequences;      // a floor well under what the defaults give (see core/track/README.md)
};

class RealFootage : public ::testing::TestWithParam<RealSet> {};

}  // namespace

TEST_P(RealFootage, TracksSaneSequences) {
  const RealSet set = GetParam();
  const char* env = std::getenv("REEF_SHARED_DATA");
  if (!env || !*env) GTEST_SKIP() << "REEF_SHARED_DATA not set";
  const fs::path path = fs::path(env) / set.relative;
  if (!fs::exists(path)) GTEST_SKIP() << path << " not present";

  reef::FrameSource source(path.string());
  const reef::SourceInfo info = source.info();
  const cv::Rect frameRect(0, 0, info.width, info.height);
  const int skip = source.skip();
  std::int64_t lastReported = -1;
  int notes = 0;
  reef::CallbackJobContext ctx([&](std::int64_t done, std::int64_t, const std::string&) { lastReported = done; },
                               [&](const std::string&) { ++notes; });
  long long tracked = 0, random = 0, bad = 0;
  const reef::TrackStats stats = reef::trackSource(
      source, reef::TrackOptions{},
      [&](PatchSequence&& s) {
        (s.kind == PatchSequence::Kind::Tracked ? tracked : random) += 1;
        if (s.kind == PatchSequence::Kind::Tracked) {
          if (s.patches.size() < 2 || s.patches.size() > 30) ++bad;
        } else if (s.patches.size() != 1) {
          ++bad;
        }
        for (std::size_t k = 0; k < s.patches.size(); ++k) {
          const auto& p = s.patches[k];
          if ((p.box & frameRect) != p.box || p.box.empty()) ++bad;
          if (p.image.rows != 128 || p.image.cols != 128 || p.image.type() != CV_8UC3) ++bad;
          if (p.frameIndex < 0 || p.frameIndex >= info.frameCount) ++bad;
          if (k > 0 && p.frameIndex != s.patches[k - 1].frameIndex + skip) ++bad;
        }
      },
      ctx);

  std::printf("[%s] %dx%d, %.2f fps, skip %d, downscale %.3f: %lld frames read, %lld sampled, %lld sequences, "
              "%lld random, %lld patches, %.2f s (%.1f sampled frames/s)\n  length histogram:",
              set.name, info.width, info.height, info.fps, skip, source.scale(),
              static_cast<long long>(stats.framesRead), static_cast<long long>(stats.framesSampled),
              static_cast<long long>(stats.sequences), static_cast<long long>(stats.randomSequences),
              static_cast<long long>(stats.patches), stats.seconds, stats.framesSampled / stats.seconds);
  long long sum = 0, count = 0;
  for (const auto& [len, n] : stats.lengthHistogram) {
    std::printf(" %d:%lld", len, static_cast<long long>(n));
    sum += static_cast<long long>(len) * n;
    count += n;
  }
  std::printf("\n  mean tracked length %.2f\n", count ? double(sum) / count : 0.0);

  EXPECT_EQ(bad, 0) << "sequences with bad lengths, boxes outside the frame or bad patch images";
  EXPECT_EQ(stats.sequences, tracked);
  EXPECT_EQ(stats.randomSequences, random);
  EXPECT_GE(stats.sequences, set.minSequences);
  EXPECT_GT(stats.randomSequences, 0);
  // The header's frame count is an estimate (the Brackish clips claim one frame more than they
  // have); at the end the source reports what was really there.
  EXPECT_EQ(stats.framesRead, source.info().frameCount);
  EXPECT_LE(std::llabs(source.info().frameCount - info.frameCount), 2);
  EXPECT_EQ(lastReported, stats.framesRead);
  EXPECT_EQ(notes, 0) << "unexpected truncation note";
  EXPECT_FALSE(source.truncated());
}

INSTANTIATE_TEST_SUITE_P(Sets, RealFootage,
                         ::testing::Values(RealSet{"seathru_sequence", "seathru_d3/sequence", 100},
                                           RealSet{"brackish_crab", "brackish/crab_test.mp4", 50},
                                           RealSet{"brackish_fish", "brackish/fish_test1.mp4", 50},
                                           RealSet{"subvo", "subvo/images", 100}),
                         [](const ::testing::TestParamInfo<RealSet>& i) { return std::string(i.param.name); });
