// trackSource on the synthetic reef (core/synth): the video written by writeSynthDataset (MJPG, so
// with compression noise), checked against the ground-truth camera motion and class masks.

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "core/synth/synth.h"
#include "core/track/tracker.h"
#include "core/util/job.h"
#include "core/video/frame_source.h"

namespace fs = std::filesystem;
using reef::PatchSequence;

namespace {

cv::Point2d centre(const cv::Rect& r) { return cv::Point2d(r.x + r.width / 2.0, r.y + r.height / 2.0); }

struct Figures {
  long long sequences = 0, steps = 0, within = 0, consistentSequences = 0, patches = 0, majorityPatches = 0;
  double meanError = 0, worstClassShare = 1.0;
  std::map<int, std::int64_t> histogram;
};

// tolerance: in source pixels.
Figures runOn(const reef::SynthOptions& so, const reef::FrameSourceOptions& fo, double tolerance,
              const std::string& label) {
  std::random_device rd;
  const fs::path dir = fs::temp_directory_path() / ("reef_track_synth_" + std::to_string(rd()));
  reef::SilentJobContext ctx;
  reef::writeSynthDataset(so, dir.string(), ctx);
  const reef::SynthReef reef(so);

  std::vector<cv::Mat> masks(so.frames);
  auto mask = [&](int i) -> const cv::Mat& {
    if (masks[i].empty()) {
      char name[32];
      std::snprintf(name, sizeof name, "%06d.png", i);
      masks[i] = cv::imread((dir / "masks" / name).string(), cv::IMREAD_UNCHANGED);
    }
    return masks[i];
  };

  Figures f;
  double errSum = 0;
  reef::FrameSource source((dir / "reef.avi").string(), fo);
  reef::TrackOptions options;
  const reef::TrackStats stats = reef::trackSource(
      source, options,
      [&](PatchSequence&& s) {
        if (s.kind != PatchSequence::Kind::Tracked) return;
        ++f.sequences;
        for (std::size_t k = 1; k < s.patches.size(); ++k) {
          const auto& p = s.patches[k - 1];
          const auto& q = s.patches[k];
          const cv::Point2d expected = reef.transfer(p.frameIndex, q.frameIndex, centre(p.box));
          const double err = cv::norm(expected - centre(q.box));
          ++f.steps;
          errSum += err;
          if (err <= tolerance) ++f.within;
        }
        std::map<int, int> classes;
        for (const auto& p : s.patches) {
          const cv::Mat& m = mask(p.frameIndex);
          const cv::Point c(cvRound(centre(p.box).x), cvRound(centre(p.box).y));
          ++classes[m.at<uchar>(std::clamp(c.y, 0, m.rows - 1), std::clamp(c.x, 0, m.cols - 1))];
        }
        int best = 0;
        for (const auto& [cls, n] : classes) best = std::max(best, n);
        const double share = double(best) / s.patches.size();
        f.patches += static_cast<long long>(s.patches.size());
        f.majorityPatches += best;
        f.worstClassShare = std::min(f.worstClassShare, share);
        if (share >= 0.9) ++f.consistentSequences;
      },
      ctx);
  f.meanError = f.steps ? errSum / f.steps : 0;
  f.histogram = stats.lengthHistogram;
  std::printf("[synthetic reef, %s] %lld frames sampled, %lld sequences, %lld random, %lld patches; "
              "%lld/%lld steps (%.1f%%) within %.0f px, mean error %.2f px; %lld/%lld sequences (%.1f%%) on one class "
              "for >= 90%% of their patches (worst %.0f%%), %.1f%% of tracked patches on their sequence's class\n",
              label.c_str(), static_cast<long long>(stats.framesSampled), f.sequences,
              static_cast<long long>(stats.randomSequences), static_cast<long long>(stats.patches), f.within, f.steps,
              f.steps ? 100.0 * f.within / f.steps : 0.0, tolerance, f.meanError, f.consistentSequences, f.sequences,
              f.sequences ? 100.0 * f.consistentSequences / f.sequences : 0.0, 100 * f.worstClassShare,
              f.patches ? 100.0 * f.majorityPatches / f.patches : 0.0);
  std::printf("  length histogram:");
  for (const auto& [len, n] : f.histogram) std::printf(" %d:%lld", len, static_cast<long long>(n));
  std::printf("\n");
  std::error_code ec;
  fs::remove_all(dir, ec);
  return f;
}

}  // namespace

TEST(TrackerSynthReef, TracksFollowTheCameraAndStayOnOneClass) {
  reef::SynthOptions so;
  so.frames = 80;
  const Figures f = runOn(so, reef::FrameSourceOptions{}, 4.0, "640x480, default options");
  ASSERT_GT(f.sequences, 20);
  ASSERT_GT(f.steps, 200);
  EXPECT_GE(double(f.within) / f.steps, 0.9);
  EXPECT_EQ(f.consistentSequences, f.sequences) << "some sequence left its class (worst share " << f.worstClassShare << ")";
}

TEST(TrackerSynthReef, DownscaledAndSampled) {
  // A 1280x720, 30 fps reef: sampled to 10 fps (skip 3) and downscaled automatically (long side
  // 1280 = autoMaxSide: kept) or explicitly by 0.5. Tolerance 4 px of the detection frame, i.e.
  // 8 source pixels.
  reef::SynthOptions so;
  so.frames = 90;
  so.width = 1280;
  so.height = 720;
  so.fps = 30.0;
  so.speed = 2.0;
  reef::FrameSourceOptions fo;
  fo.downscale = 0.5;
  const Figures f = runOn(so, fo, 8.0, "1280x720 at 30 fps, skip 3, downscale 0.5");
  ASSERT_GT(f.steps, 50);
  EXPECT_GE(double(f.within) / f.steps, 0.9);
  EXPECT_GE(double(f.consistentSequences) / f.sequences, 0.9);
}
