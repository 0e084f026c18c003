// measure_track: the measurements behind the tracking defaults (maxDistance, ransacThreshold,
// downscale, preferContinuation), on real footage.
//
// For each source: (1) raw match statistics between consecutive sampled frames, straight from OpenCV:
// cross-checked ORB matches binned by Hamming distance with the share that are inliers of a RANSAC
// homography (3 px), and the inlier share as a function of the RANSAC threshold; (2) trackSource
// sweeps over one option at a time from the defaults: sequences, patches, mean length, seconds.
//
// usage: measure_track [source ...]   (default: the real sets under $REEF_SHARED_DATA)

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "core/track/tracker.h"
#include "core/util/job.h"
#include "core/video/frame_source.h"

namespace fs = std::filesystem;

namespace {

void matchStats(const std::string& path, double downscale) {
  reef::FrameSourceOptions so;
  so.downscale = downscale;
  reef::FrameSource src(path, so);
  cv::Ptr<cv::ORB> orb = cv::ORB::create();
  cv::BFMatcher matcher(cv::NORM_HAMMING, true);
  reef::Frame f;
  cv::Mat gray, desc, prevDesc;
  std::vector<cv::KeyPoint> kps, prevKps;
  const int bins = 12;  // width 8: 0-7, 8-15, ..., 88+
  std::vector<long long> total(bins, 0), inl(bins, 0);
  const std::vector<double> thresholds = {1, 2, 3, 5, 8, 16};
  std::vector<long long> inlByThr(thresholds.size(), 0);
  long long matchesTotal = 0, pairs = 0, keypoints = 0;
  // Residual bands w.r.t. the 3-px homography: how many matches, and how many look like real
  // correspondences by descriptor (Hamming distance < 40; wrong cross-checked matches sit at 56-80).
  const std::vector<double> bands = {1, 2, 3, 5, 8, 16, 1e9};
  std::vector<long long> bandCount(bands.size(), 0), bandClose(bands.size(), 0);
  while (src.read(f)) {
    cv::cvtColor(f.image, gray, cv::COLOR_BGR2GRAY);
    kps.clear();
    orb->detectAndCompute(gray, cv::noArray(), kps, desc);
    keypoints += kps.size();
    if (!prevDesc.empty() && !desc.empty()) {
      std::vector<cv::DMatch> m;
      matcher.match(prevDesc, desc, m);
      if (m.size() >= 8) {
        std::vector<cv::Point2f> a, b;
        for (const auto& d : m) {
          a.push_back(prevKps[d.queryIdx].pt);
          b.push_back(kps[d.trainIdx].pt);
        }
        ++pairs;
        matchesTotal += m.size();
        for (std::size_t t = 0; t < thresholds.size(); ++t) {
          cv::Mat mask;
          cv::Mat h = cv::findHomography(a, b, cv::RANSAC, thresholds[t], mask, 2000, 0.995);
          if (h.empty()) continue;
          // As the tracker does: inliers of the refined model over all matches.
          std::vector<cv::Point2f> refined;
          cv::perspectiveTransform(a, refined, h);
          for (std::size_t i = 0; i < m.size(); ++i) mask.at<uchar>(static_cast<int>(i)) = cv::norm(refined[i] - b[i]) <= thresholds[t];
          inlByThr[t] += cv::countNonZero(mask);
          if (thresholds[t] == 3) {
            std::vector<cv::Point2f> proj;
            cv::perspectiveTransform(a, proj, h);
            for (std::size_t i = 0; i < m.size(); ++i) {
              const double r = cv::norm(proj[i] - b[i]);
              std::size_t k = 0;
              while (r >= bands[k]) ++k;
              ++bandCount[k];
              if (m[i].distance < 40) ++bandClose[k];
            }
            for (std::size_t i = 0; i < m.size(); ++i) {
              const int bin = std::min(bins - 1, static_cast<int>(m[i].distance) / 8);
              ++total[bin];
              if (mask.at<uchar>(static_cast<int>(i))) ++inl[bin];
            }
          }
        }
      }
    }
    std::swap(prevDesc, desc);
    std::swap(prevKps, kps);
  }
  std::printf("  [raw, downscale %.3f -> %dx%d] %lld frames, %.0f keypoints/frame, %lld pairs, %.0f cross-checked "
              "matches/pair\n",
              src.scale(), src.frameSize().width, src.frameSize().height, static_cast<long long>(src.framesSampled()),
              double(keypoints) / std::max<long long>(1, src.framesSampled()), pairs,
              double(matchesTotal) / std::max<long long>(1, pairs));
  std::printf("  distance bin : matches (share)  RANSAC-3px inlier share\n");
  long long cum = 0;
  for (int b = 0; b < bins; ++b) {
    cum += total[b];
    std::printf("    %3d-%-3s : %6lld (%4.1f%%, cum %5.1f%%)  inliers %5.1f%%\n", b * 8,
                b == bins - 1 ? "" : std::to_string(b * 8 + 7).c_str(), total[b],
                100.0 * total[b] / std::max<long long>(1, matchesTotal), 100.0 * cum / std::max<long long>(1, matchesTotal),
                total[b] ? 100.0 * inl[b] / total[b] : 0.0);
  }
  std::printf("  RANSAC threshold (px) : inlier share of cross-checked matches\n   ");
  for (std::size_t t = 0; t < thresholds.size(); ++t)
    std::printf("  %.0f: %.1f%%", thresholds[t], 100.0 * inlByThr[t] / std::max<long long>(1, matchesTotal));
  std::printf("\n  residual to the 3-px homography : matches, share with Hamming < 40\n   ");
  double lo = 0;
  for (std::size_t k = 0; k < bands.size(); ++k) {
    std::printf("  [%g,%s): %lld, %.0f%%", lo, bands[k] > 1e8 ? "inf" : std::to_string(int(bands[k])).c_str(),
                bandCount[k], bandCount[k] ? 100.0 * bandClose[k] / bandCount[k] : 0.0);
    lo = bands[k];
  }
  std::printf("\n");
}

void sweep(const std::string& path, const char* label, const reef::FrameSourceOptions& so, const reef::TrackOptions& to) {
  reef::FrameSource src(path, so);
  reef::SilentJobContext ctx;
  long long tracked = 0, lengthSum = 0;
  const reef::TrackStats s = reef::trackSource(
      src, to,
      [&](reef::PatchSequence&& q) {
        if (q.kind == reef::PatchSequence::Kind::Tracked) {
          ++tracked;
          lengthSum += q.patches.size();
        }
      },
      ctx);
  std::printf("    %-28s seq %5lld  tracked patches %6lld  mean len %5.2f  >=10: %4lld  random %5lld  %.2f s\n", label,
              static_cast<long long>(s.sequences), lengthSum, tracked ? double(lengthSum) / tracked : 0.0,
              [&] {
                long long n = 0;
                for (const auto& [len, c] : s.lengthHistogram)
                  if (len >= 10) n += c;
                return n;
              }(),
              static_cast<long long>(s.randomSequences), s.seconds);
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> sources;
  bool sweeps = true;
  for (int i = 1; i < argc; ++i) {
    if (std::string(argv[i]) == "--no-sweeps") {
      sweeps = false;
      continue;
    }
    sources.push_back(argv[i]);
  }
  if (sources.empty()) {
    const char* env = std::getenv("REEF_SHARED_DATA");
    const fs::path data = env ? fs::path(env) : fs::path(REEF_SOURCE_DIR) / ".." / "shared" / "data";
    for (const char* rel : {"seathru_d3/sequence", "brackish/crab_test.mp4", "brackish/fish_test1.mp4", "subvo/images"})
      if (fs::exists(data / rel)) sources.push_back((data / rel).string());
  }
  for (const std::string& path : sources) {
    std::printf("\n== %s\n", path.c_str());
    reef::FrameSource probe(path);
    const bool big = std::max(probe.info().width, probe.info().height) > 1000;
    for (double d : big ? std::vector<double>{1.0, 0.6667, 0.5} : std::vector<double>{1.0, 0.5}) matchStats(path, d);

    if (!sweeps) continue;
    reef::FrameSourceOptions so;
    reef::TrackOptions def;
    def.randomPerFrame = 0;
    std::printf("  trackSource sweeps (defaults, one change at a time; random patches off):\n");
    sweep(path, "defaults", so, def);
    for (int md : {32, 48, 64, 80, 256}) {
      reef::TrackOptions t = def;
      t.maxDistance = md;
      sweep(path, ("maxDistance " + std::to_string(md)).c_str(), so, t);
    }
    for (double thr : {1.0, 2.0, 3.0, 5.0, 8.0}) {
      reef::TrackOptions t = def;
      t.ransacThreshold = thr;
      sweep(path, ("ransacThreshold " + std::to_string(thr).substr(0, 3)).c_str(), so, t);
    }
    {
      reef::TrackOptions t = def;
      t.ransac = false;
      sweep(path, "ransac off", so, t);
      t = def;
      t.preferContinuation = false;
      sweep(path, "preferContinuation off", so, t);
    }
    for (double d : big ? std::vector<double>{1.0, 0.6667, 0.5} : std::vector<double>{1.0, 0.5}) {
      reef::FrameSourceOptions s2 = so;
      s2.downscale = d;
      sweep(path, ("downscale " + std::to_string(d).substr(0, 5)).c_str(), s2, def);
    }
  }
  return 0;
}
