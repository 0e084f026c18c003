#pragma once
// ORB patch-sequence tracking (the paper's "keypoint matching and patch extraction"), plus random
// patches for texture-less areas. Pure engine code: the results go to a sink callback, the caller
// stores them.
//
// Per sampled frame t (see FrameSource for sampling and downscaling; all pixel figures below are in
// the downscaled detection frame unless said otherwise):
//  1. ORB keypoints and descriptors on the grey frame.
//  2. Brute-force Hamming matching with cross-check between frame t-1 (query) and frame t (train).
//  3. Motion consistency (beyond the paper): a RANSAC homography (cv::findHomography) over all
//     cross-checked matches; only the inliers of the refined model (reprojection error <=
//     ransacThreshold) survive. Fewer than 8 matches: no trustworthy motion, no tracking in this
//     frame pair. Off with ransac = false.
//  4. Matches with Hamming distance <= maxDistance, best first, become candidate 128x128 boxes
//     centred on the keypoint in frame t (rounded to whole pixels); boxes cut by the frame border
//     are skipped; a box overlapping an already accepted one by IoU > nmsIou is suppressed; at most
//     maxMatches (K = 20) boxes per frame are accepted.
//  5. A match whose query keypoint is the last patch centre of an open sequence (i.e. that
//     sequence's last centre equals the match's keypoint position in frame t-1) extends that
//     sequence; any other accepted match starts a new sequence with two patches, one around its
//     keypoint in t-1 and one in t. With preferContinuation (default) extensions are ranked before
//     new matches in step 4, so a track is not broken only because other matches scored better in
//     this frame; without it the K best matches are taken by distance alone, as in the paper.
//  6. An open sequence not extended in frame t is finished: emitted when it has >= minLength
//     patches, dropped otherwise. A sequence reaching maxLength patches is emitted at once; its
//     keypoint may start a new sequence in the next frame.
//  7. Random patches: up to randomPerFrame boxes where keypoints are sparse. randomCandidates
//     boxes are drawn at random positions (on an 8-px grid), ranked by the number of keypoints of
//     frame t inside them (fewest first, random tie-break), and accepted greedily when they overlap
//     neither the tracked boxes of frame t nor each other by IoU > nmsIou and contain at most
//     randomMaxKeypoints keypoints. Each random box is emitted at once as its own sequence of kind
//     Random with ONE patch (no homography-following: texture-less areas are exactly where the
//     motion estimate is least trustworthy, and one sample per box keeps storage predictable).

#include <opencv2/core.hpp>

#include <cstdint>
#include <functional>
#include <map>
#include <vector>

#include "core/util/job.h"
#include "core/video/frame_source.h"

namespace reef {

struct TrackOptions {
  // ORB detector/descriptor (OpenCV defaults).
  int orbFeatures = 500;          // max keypoints per frame
  float orbScaleFactor = 1.2f;    // pyramid decimation ratio (> 1)
  int orbLevels = 8;              // pyramid levels
  int orbFastThreshold = 20;      // FAST threshold

  // Matching.
  int maxMatches = 20;            // K: at most this many tracked boxes per frame
  // Largest Hamming distance (of 256 bits) a match may have. Measured (core/track/README.md): with
  // RANSAC on, 64, 80 and 256 give the same output on the video sets while 48 drops verified
  // matches; above 64 most cross-checked matches are RANSAC outliers.
  int maxDistance = 64;
  bool ransac = true;             // motion-consistency filter (homography RANSAC) on/off
  // RANSAC reprojection threshold in detection-frame pixels. Measured (README): Brackish inliers
  // saturate at 3 px; 1-2 px break tracks on real parallax, 5-8 px admit doubtful matches.
  double ransacThreshold = 3.0;
  bool preferContinuation = true; // see step 5 above

  // Patches.
  int patchSize = 128;            // side of the square patch in detection-frame pixels
  double nmsIou = 0.4;            // boxes overlapping more than this are suppressed
  int minLength = 2;              // sequences with fewer patches are dropped (>= 2)
  int maxLength = 30;             // sequences are emitted when they reach this length

  // Random patches (kind Random, one patch each).
  int randomPerFrame = 10;        // R: at most this many per sampled frame (0 = none)
  int randomCandidates = 200;     // candidate boxes drawn per frame (>= randomPerFrame)
  int randomMaxKeypoints = -1;    // candidates with more keypoints are refused (-1 = no limit)
  std::uint64_t seed = 1;         // random patch placement (deterministic per seed and frame)

  // Each field bound once (core/util/options.h): key, help, range, check.
  static const OptionTable<TrackOptions>& table();
  // The first bad field, as an OptionError whose message starts with its key.
  void check() const;
};

// One patch of a sequence.
struct PatchObservation {
  int frameIndex = -1;  // source frame index (before sampling)
  cv::Rect box;         // in ORIGINAL source frame pixels (detection box divided by the scale)
  cv::Mat image;        // patchSize x patchSize CV_8UC3 BGR, cut from the (downscaled) frame; owns its pixels
};

struct PatchSequence {
  enum class Kind { Tracked, Random } kind = Kind::Tracked;
  std::vector<PatchObservation> patches;  // in frame order
};

struct TrackStats {
  std::int64_t framesRead = 0;       // source frames consumed (decoded or skipped)
  std::int64_t framesSampled = 0;    // frames tracked
  std::int64_t sequences = 0;        // Tracked sequences emitted
  std::int64_t randomSequences = 0;  // Random sequences emitted
  std::int64_t patches = 0;          // patches emitted, Tracked and Random
  std::map<int, std::int64_t> lengthHistogram;  // Tracked sequence length -> count
  double seconds = 0.0;              // wall time of trackSource
};

using PatchSink = std::function<void(PatchSequence&&)>;

// Tracks `source` from its current position to its end. Streaming: each sequence goes to `sink` as
// soon as it is finished (no more than maxMatches open sequences are held), open sequences are
// flushed at the end. Sink calls come from the calling thread, in the order sequences finish; an
// exception from the sink propagates. Reports ctx.report(framesRead, frameCount, "tracking <file>")
// and calls ctx.checkCancelled() once per sampled frame: on cancel, reef::Cancelled propagates and the
// open sequences are discarded (sequences already emitted stay emitted). A truncated video is noted
// through ctx.note(). Throws reef::Error for bad options or unreadable frames.
TrackStats trackSource(FrameSource& source, const TrackOptions& options, const PatchSink& sink, JobContext& ctx);

// Intersection over union of two boxes (0 when either is empty).
double boxIou(const cv::Rect& a, const cv::Rect& b);

}  // namespace reef
