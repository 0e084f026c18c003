#include "core/track/tracker.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <numeric>
#include <string>
#include <utility>

#include "core/util/error.h"

namespace reef {

const OptionTable<TrackOptions>& TrackOptions::table() {
  using O = TrackOptions;
  static const OptionTable<O> t =
      OptionTable<O>()
          .integer("orb_features", &O::orbFeatures, "ORB keypoints per frame", 10, 100000)
          .cliFlag("features")
          .real("orb_scale_factor", &O::orbScaleFactor, "ORB pyramid decimation ratio", 1, 2, true, false)
          .cliFlag("")
          .integer("orb_levels", &O::orbLevels, "ORB pyramid levels", 1, 16)
          .cliFlag("")
          .integer("orb_fast_threshold", &O::orbFastThreshold, "ORB FAST threshold", 1, 255)
          .cliFlag("")
          .integer("max_matches", &O::maxMatches, "best matches kept per frame", 1, 10000)
          .cliFlag("best")
          .metavar("K")
          .integer("max_distance", &O::maxDistance, "largest Hamming distance of a match (of 256 bits)", 0, 256)
          .metavar("D")
          .flag("ransac", &O::ransac, "keep only matches consistent with the frame-to-frame motion (RANSAC)")
          .cliFlag("")  // the CLI's --no-ransac
          .real("ransac_threshold", &O::ransacThreshold, "RANSAC reprojection threshold in pixels", 0, 100, true, false)
          .cliFlag("")
          .flag("prefer_continuation", &O::preferContinuation, "prefer continuing a sequence over starting one")
          .cliFlag("")
          .integer("patch_size", &O::patchSize, "side of the square patch in detection-frame pixels", 8, 1024)
          .cliFlag("")
          .real("nms_iou", &O::nmsIou, "boxes overlapping more than this are suppressed", 0, 1, false, false)
          .cliFlag("")
          .integer("min_length", &O::minLength, "sequences with fewer patches are dropped", 2, kOptionUnbounded)
          .cliFlag("")
          .integer("max_length", &O::maxLength, "sequences are emitted when they reach this length", 2, kOptionUnbounded)
          .cliFlag("")
          .also([](const O& o) -> std::string {
            return o.maxLength >= o.minLength ? "" : "must be >= min_length (" + std::to_string(o.minLength) + ")";
          })
          .integer("random_per_frame", &O::randomPerFrame, "random patches per sampled frame where keypoints are sparse", 0,
                   1000)
          .metavar("R")
          .integer("random_candidates", &O::randomCandidates, "candidate boxes drawn per frame", 0, 100000)
          .cliFlag("")
          .also([](const O& o) -> std::string {
            return o.randomCandidates >= o.randomPerFrame
                       ? ""
                       : "must be >= random_per_frame (" + std::to_string(o.randomPerFrame) + ")";
          })
          .integer("random_max_keypoints", &O::randomMaxKeypoints,
                   "candidates with more keypoints are refused (-1 = no limit)", -1, kOptionUnbounded)
          .notStored()
          .cliFlag("")
          .uint64("seed", &O::seed, "random patch placement")
          .cliFlag("");
  return t;
}

void TrackOptions::check() const { table().check(*this); }

double boxIou(const cv::Rect& a, const cv::Rect& b) {
  const double inter = (a & b).area();
  if (inter <= 0.0) return 0.0;
  const double uni = double(a.area()) + double(b.area()) - inter;
  return uni > 0.0 ? inter / uni : 0.0;
}

namespace {

constexpr int kGridCell = 8;          // random patches: keypoint count grid, in pixels
constexpr int kMinRansacMatches = 8;  // fewer cross-checked matches: no trustworthy motion, no tracking

struct OpenSequence {
  PatchSequence seq;
  int lastKeypoint = -1;  // index of its last centre in the previous frame's keypoints
  cv::Point2f lastCentre;
};

struct Candidate {
  int match = -1;
  int sequence = -1;  // open sequence it extends, -1 = new
  cv::Rect box;       // in frame t
  cv::Rect prevBox;   // in frame t-1 (new sequences only)
};

class Tracker {
 public:
  Tracker(FrameSource& source, const TrackOptions& options, const PatchSink& sink, JobContext& ctx)
      : m_source(source), m_options(options), m_sink(sink), m_ctx(ctx) {
    m_orb = cv::ORB::create(options.orbFeatures, options.orbScaleFactor, options.orbLevels, 31, 0, 2,
                            cv::ORB::HARRIS_SCORE, 31, options.orbFastThreshold);
    m_matcher = cv::BFMatcher::create(cv::NORM_HAMMING, true);
    m_half = options.patchSize / 2;
    const std::string name = std::filesystem::path(source.info().path).filename().string();
    m_progressText = "tracking " + (name.empty() ? source.info().path : name);
  }

  TrackStats run() {
    const auto start = std::chrono::steady_clock::now();
    const std::int64_t sampledBefore = m_source.framesSampled();
    const std::int64_t readBefore = m_source.framesRead();
    m_ctx.report(m_source.framesRead(), m_source.info().frameCount, m_progressText);
    while (true) {
      m_ctx.checkCancelled();
      if (!m_source.read(m_cur)) break;
      processFrame();
      std::swap(m_prev, m_cur);
      std::swap(m_prevKeypoints, m_keypoints);
      std::swap(m_prevDescriptors, m_descriptors);
      m_hasPrev = true;
      m_ctx.report(m_source.framesRead(), m_source.info().frameCount, m_progressText);
    }
    for (OpenSequence& open : m_open) finishSequence(open);
    m_open.clear();
    // The final read() consumed the rest of the source: report the true end (100 %).
    m_ctx.report(m_source.framesRead(), m_source.info().frameCount, m_progressText);
    if (m_source.truncated()) {
      m_ctx.note(m_source.info().path + ": the video ended after " + std::to_string(m_source.info().frameCount) +
                 " of the " + std::to_string(m_source.claimedFrameCount()) +
                 " frames its header claims (truncated file?)");
    }
    m_stats.framesRead = m_source.framesRead() - readBefore;
    m_stats.framesSampled = m_source.framesSampled() - sampledBefore;
    m_stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return m_stats;
  }

 private:
  bool inside(const cv::Rect& box, const cv::Mat& image) const {
    return box.x >= 0 && box.y >= 0 && box.x + box.width <= image.cols && box.y + box.height <= image.rows;
  }

  cv::Rect boxAround(cv::Point2f p) const {
    return cv::Rect(cvRound(p.x) - m_half, cvRound(p.y) - m_half, m_options.patchSize, m_options.patchSize);
  }

  PatchObservation observe(const Frame& frame, const cv::Rect& box) const {
    PatchObservation obs;
    obs.frameIndex = static_cast<int>(frame.index);
    const double inv = 1.0 / frame.scale;
    if (frame.scale == 1.0) {
      obs.box = box;
    } else {
      const int x0 = cvRound(box.x * inv), y0 = cvRound(box.y * inv);
      const int x1 = cvRound((box.x + box.width) * inv), y1 = cvRound((box.y + box.height) * inv);
      obs.box = cv::Rect(x0, y0, x1 - x0, y1 - y0);
    }
    obs.image = frame.image(box).clone();
    return obs;
  }

  void emit(PatchSequence&& seq) {
    if (seq.kind == PatchSequence::Kind::Tracked) {
      ++m_stats.sequences;
      ++m_stats.lengthHistogram[static_cast<int>(seq.patches.size())];
    } else {
      ++m_stats.randomSequences;
    }
    m_stats.patches += static_cast<std::int64_t>(seq.patches.size());
    m_sink(std::move(seq));
  }

  void finishSequence(OpenSequence& open) {
    if (static_cast<int>(open.seq.patches.size()) >= m_options.minLength) emit(std::move(open.seq));
  }

  void processFrame() {
    cv::cvtColor(m_cur.image, m_gray, cv::COLOR_BGR2GRAY);
    m_keypoints.clear();
    m_orb->detectAndCompute(m_gray, cv::noArray(), m_keypoints, m_descriptors);

    m_frameBoxes.clear();
    std::vector<OpenSequence> next;
    if (m_hasPrev) trackFrame(next);
    // Sequences not extended in this frame are finished.
    for (OpenSequence& open : m_open) {
      if (open.lastKeypoint >= 0) finishSequence(open);
    }
    m_open = std::move(next);
    if (m_options.randomPerFrame > 0) randomPatches();
  }

  // Fills `next` with the sequences that continue into this frame; marks the extended ones of
  // m_open (lastKeypoint = -1) so the caller finishes only the others.
  void trackFrame(std::vector<OpenSequence>& next) {
    if (m_prevDescriptors.empty() || m_descriptors.empty()) return;
    m_matches.clear();
    m_matcher->match(m_prevDescriptors, m_descriptors, m_matches);
    if (m_matches.empty()) return;

    std::vector<char> keep(m_matches.size(), 1);
    if (m_options.ransac) {
      if (static_cast<int>(m_matches.size()) < kMinRansacMatches) return;
      m_from.resize(m_matches.size());
      m_to.resize(m_matches.size());
      for (std::size_t i = 0; i < m_matches.size(); ++i) {
        m_from[i] = m_prevKeypoints[m_matches[i].queryIdx].pt;
        m_to[i] = m_keypoints[m_matches[i].trainIdx].pt;
      }
      m_inliers.release();
      const cv::Mat h =
          cv::findHomography(m_from, m_to, cv::RANSAC, m_options.ransacThreshold, m_inliers, 2000, 0.995);
      if (h.empty()) return;
      // findHomography's mask is that of the best RANSAC sample, before its final refinement; it
      // stops early (confidence 0.995) and on the test scenes misses up to a fifth of the true
      // inliers. The inliers of the refined model, over all matches, are the better set.
      cv::perspectiveTransform(m_from, m_projected, h);
      const double thr2 = m_options.ransacThreshold * m_options.ransacThreshold;
      for (std::size_t i = 0; i < m_matches.size(); ++i) {
        const cv::Point2f d = m_projected[i] - m_to[i];
        keep[i] = (double(d.x) * d.x + double(d.y) * d.y) <= thr2;
      }
    }

    // Open sequences by the index of their last centre in the previous frame.
    m_seqByKeypoint.assign(m_prevKeypoints.size(), -1);
    for (std::size_t s = 0; s < m_open.size(); ++s) m_seqByKeypoint[m_open[s].lastKeypoint] = static_cast<int>(s);

    std::vector<int> order;
    order.reserve(m_matches.size());
    for (std::size_t i = 0; i < m_matches.size(); ++i) {
      if (keep[i] && m_matches[i].distance <= m_options.maxDistance) order.push_back(static_cast<int>(i));
    }
    auto byDistance = [&](int a, int b) {
      if (m_matches[a].distance != m_matches[b].distance) return m_matches[a].distance < m_matches[b].distance;
      return a < b;
    };
    if (m_options.preferContinuation) {
      std::sort(order.begin(), order.end(), [&](int a, int b) {
        const bool ea = m_seqByKeypoint[m_matches[a].queryIdx] >= 0;
        const bool eb = m_seqByKeypoint[m_matches[b].queryIdx] >= 0;
        if (ea != eb) return ea;
        return byDistance(a, b);
      });
    } else {
      std::sort(order.begin(), order.end(), byDistance);
      if (static_cast<int>(order.size()) > m_options.maxMatches) order.resize(m_options.maxMatches);
    }

    std::vector<Candidate> accepted;
    for (int i : order) {
      if (static_cast<int>(accepted.size()) >= m_options.maxMatches) break;
      const cv::DMatch& m = m_matches[i];
      Candidate c;
      c.match = i;
      c.sequence = m_seqByKeypoint[m.queryIdx];
      c.box = boxAround(m_keypoints[m.trainIdx].pt);
      if (!inside(c.box, m_cur.image)) continue;
      if (c.sequence < 0) {
        c.prevBox = boxAround(m_prevKeypoints[m.queryIdx].pt);
        if (!inside(c.prevBox, m_prev.image)) continue;
      }
      bool overlaps = false;
      for (const Candidate& a : accepted) {
        if (boxIou(a.box, c.box) > m_options.nmsIou) {
          overlaps = true;
          break;
        }
      }
      if (overlaps) continue;
      accepted.push_back(c);
    }

    for (const Candidate& c : accepted) {
      const cv::DMatch& m = m_matches[c.match];
      OpenSequence seq;
      if (c.sequence >= 0) {
        OpenSequence& open = m_open[c.sequence];
        seq.seq = std::move(open.seq);
        open.lastKeypoint = -1;  // continued: not finished
      } else {
        seq.seq.kind = PatchSequence::Kind::Tracked;
        seq.seq.patches.push_back(observe(m_prev, c.prevBox));
      }
      seq.seq.patches.push_back(observe(m_cur, c.box));
      seq.lastKeypoint = m.trainIdx;
      seq.lastCentre = m_keypoints[m.trainIdx].pt;
      m_frameBoxes.push_back(c.box);
      if (static_cast<int>(seq.seq.patches.size()) >= m_options.maxLength) {
        emit(std::move(seq.seq));
      } else {
        next.push_back(std::move(seq));
      }
    }
  }

  void randomPatches() {
    const cv::Mat& image = m_cur.image;
    const int size = m_options.patchSize;
    if (image.cols < size || image.rows < size) return;
    const int cells = size / kGridCell;
    const int gw = image.cols / kGridCell + 1, gh = image.rows / kGridCell + 1;
    m_grid.create(gh, gw, CV_32S);
    m_grid.setTo(0);
    for (const cv::KeyPoint& k : m_keypoints) {
      const int gx = std::clamp(static_cast<int>(k.pt.x) / kGridCell, 0, gw - 1);
      const int gy = std::clamp(static_cast<int>(k.pt.y) / kGridCell, 0, gh - 1);
      ++m_grid.at<int>(gy, gx);
    }
    // Summed-area table (cv::integral does not take CV_32S input).
    m_integral.create(gh + 1, gw + 1, CV_32S);
    m_integral.row(0).setTo(0);
    for (int y = 0; y < gh; ++y) {
      const int* g = m_grid.ptr<int>(y);
      const int* above = m_integral.ptr<int>(y);
      int* out = m_integral.ptr<int>(y + 1);
      out[0] = 0;
      int rowSum = 0;
      for (int x = 0; x < gw; ++x) {
        rowSum += g[x];
        out[x + 1] = above[x + 1] + rowSum;
      }
    }
    const int maxGx = (image.cols - size) / kGridCell, maxGy = (image.rows - size) / kGridCell;

    cv::RNG rng(m_options.seed * 0x9E3779B97F4A7C15ULL + static_cast<std::uint64_t>(m_cur.index) + 1);
    struct Option {
      int count;
      int tie;
      cv::Rect box;
    };
    std::vector<Option> options;
    options.reserve(m_options.randomCandidates);
    for (int i = 0; i < m_options.randomCandidates; ++i) {
      const int gx = rng.uniform(0, maxGx + 1), gy = rng.uniform(0, maxGy + 1);
      const int x1 = std::min(gx + cells, gw), y1 = std::min(gy + cells, gh);
      const int count = m_integral.at<int>(y1, x1) - m_integral.at<int>(gy, x1) - m_integral.at<int>(y1, gx) +
                        m_integral.at<int>(gy, gx);
      if (m_options.randomMaxKeypoints >= 0 && count > m_options.randomMaxKeypoints) continue;
      options.push_back({count, static_cast<int>(rng.next() & 0x7fffffff),
                         cv::Rect(gx * kGridCell, gy * kGridCell, size, size)});
    }
    std::sort(options.begin(), options.end(), [](const Option& a, const Option& b) {
      if (a.count != b.count) return a.count < b.count;
      return a.tie < b.tie;
    });
    int taken = 0;
    const std::size_t tracked = m_frameBoxes.size();
    for (const Option& o : options) {
      if (taken >= m_options.randomPerFrame) break;
      bool overlaps = false;
      for (const cv::Rect& b : m_frameBoxes) {
        if (boxIou(b, o.box) > m_options.nmsIou) {
          overlaps = true;
          break;
        }
      }
      if (overlaps) continue;
      m_frameBoxes.push_back(o.box);
      PatchSequence seq;
      seq.kind = PatchSequence::Kind::Random;
      seq.patches.push_back(observe(m_cur, o.box));
      emit(std::move(seq));
      ++taken;
    }
    m_frameBoxes.resize(tracked);
  }

  FrameSource& m_source;
  const TrackOptions& m_options;
  const PatchSink& m_sink;
  JobContext& m_ctx;
  cv::Ptr<cv::ORB> m_orb;
  cv::Ptr<cv::BFMatcher> m_matcher;
  int m_half = 64;
  std::string m_progressText;
  TrackStats m_stats;

  Frame m_prev, m_cur;
  bool m_hasPrev = false;
  cv::Mat m_gray;
  std::vector<cv::KeyPoint> m_keypoints, m_prevKeypoints;
  cv::Mat m_descriptors, m_prevDescriptors;
  std::vector<cv::DMatch> m_matches;
  std::vector<cv::Point2f> m_from, m_to, m_projected;
  cv::Mat m_inliers;
  std::vector<int> m_seqByKeypoint;
  std::vector<OpenSequence> m_open;
  std::vector<cv::Rect> m_frameBoxes;  // tracked (then random) boxes of the current frame
  cv::Mat m_grid, m_integral;
};

}  // namespace

TrackStats trackSource(FrameSource& source, const TrackOptions& options, const PatchSink& sink, JobContext& ctx) {
  options.check();
  REEF_CHECK(static_cast<bool>(sink), "trackSource: no sink given");
  const cv::Size size = source.frameSize();
  REEF_CHECK(size.width >= options.patchSize && size.height >= options.patchSize, source.info().path,
             ": frames are ", size.width, "x", size.height, " after downscaling, smaller than the ",
             options.patchSize, " px patch");
  Tracker tracker(source, options, sink, ctx);
  return tracker.run();
}

}  // namespace reef
