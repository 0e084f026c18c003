#pragma once
// Frame sources: a video file (through cv::VideoCapture / FFmpeg) or a folder of still images,
// read forward once, sampled to a target frame rate and optionally downscaled before detection.
//
// Sampling: skip = max(1, round(source fps / target fps)); the source frames 0, skip, 2*skip, ...
// are decoded and handed out, the frames in between are only grab()bed (videos: demuxed and decoded
// but not converted to BGR, which is the expensive part we can avoid) or not touched at all (image
// folders). An image folder has no frame rate of its own: it gets a nominal one
// (FrameSourceOptions::folderFps, default 10), so with the default target of 10 fps every image of a
// folder is used.
//
// Every failure a user can cause (missing path, a file that is not a video, a video with no decodable
// frame, a folder without images, frames too small, an absurd frame rate) is a reef::Error whose
// message names the file. A video whose frames stop before the frame count in its header (truncated
// download, cut recording) is not an error: reading ends early, truncated() becomes true and
// info().frameCount is corrected to the frames actually present.

#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "core/util/options.h"

namespace reef {

enum class SourceKind { Video, ImageFolder };
// "video" / "image_folder" (stable: stored in projects).
const char* sourceKindName(SourceKind kind);

// What the project stores about a source. Sizes and fps are those of the source itself, before
// sampling and downscaling.
struct SourceInfo {
  std::string path;                    // as given to FrameSource (not canonicalised)
  SourceKind kind = SourceKind::Video;
  int width = 0;                       // source frame size in pixels
  int height = 0;
  double fps = 0.0;                    // native fps (image folder: FrameSourceOptions::folderFps)
  // Videos: the header's estimate until the end is reached, then the number of frames actually
  // present. Image folders: the number of image files.
  std::int64_t frameCount = 0;
};

struct FrameSourceOptions {
  // Sampled frame rate in frames per second; 0 < targetFps <= 1000. A target above the source rate
  // means every frame (skip 1).
  double targetFps = 10.0;
  // Factor applied to each sampled frame before detection (0.5 halves width and height), in
  // (0, 1]; resampled with INTER_AREA. 0 = automatic: 1/k for the smallest whole k such that the
  // long side / k <= autoMaxSide. With the default 1280: 1920x1080 -> 1/2 (960x540, what the
  // paper's authors used), 1280x720 and smaller -> 1, 3840x2160 -> 1/3. Whole divisors are ~9x
  // cheaper to resample than e.g. 2/3. Measured on the Brackish clips, the Sea-thru stills (960
  // wide) and SUBVO (1280x720): see core/track/README.md. The downscaled frame must still be
  // >= 128 x 128.
  double downscale = 0.0;
  int autoMaxSide = 1280;  // long side in pixels that automatic downscaling allows (>= 128)
  // At most this many sampled frames are handed out (0 = no limit).
  std::int64_t maxFrames = 0;
  // Nominal frame rate of an image folder (one image = one frame), 0 < folderFps <= 1000.
  double folderFps = 10.0;
  // When > 0, replaces the frame rate a video reports (for files with a broken header).
  double fpsOverride = 0.0;

  // Each field bound once (core/util/options.h): key, help, range, check.
  static const OptionTable<FrameSourceOptions>& table();
  // The first bad field, as an OptionError whose message starts with its key.
  void check() const;
};

// One sampled frame.
struct Frame {
  std::int64_t index = -1;  // index of the frame in the source (0-based, before sampling)
  cv::Mat image;            // CV_8UC3 BGR, already downscaled
  double scale = 1.0;       // image pixels per source pixel (the effective downscale factor)
};

// Reads one source forward. Not thread-safe; use one instance per thread. Opening checks the path,
// decodes the first frame (so a file without a decodable frame fails here, not later) and fixes the
// sampling and scale.
class FrameSource {
 public:
  // Throws reef::Error (message names `path`) for every bad input listed in the file comment.
  explicit FrameSource(const std::string& path, const FrameSourceOptions& options = {});
  ~FrameSource();
  FrameSource(const FrameSource&) = delete;
  FrameSource& operator=(const FrameSource&) = delete;

  const SourceInfo& info() const { return m_info; }
  const FrameSourceOptions& options() const { return m_options; }
  // Source frames per sampled frame (>= 1).
  int skip() const { return m_skip; }
  // Effective downscale factor (image pixels per source pixel), in (0, 1].
  double scale() const { return m_scale; }
  // Size of the frames read() hands out.
  cv::Size frameSize() const { return m_frameSize; }
  // Frames read() will hand out in total, from info().frameCount, skip and maxFrames (an estimate
  // for videos until the end is reached).
  std::int64_t expectedSamples() const;

  // Gives the next sampled frame. Returns false at the end of the source (or after maxFrames).
  // May reuse the buffer of frame.image: keep a clone, or swap Frame objects, to hold on to a
  // frame. Throws reef::Error when an image of a folder cannot be read or has another size than
  // the first one.
  bool read(Frame& frame);

  // Source frames consumed so far (decoded or skipped), i.e. the position in the source; 0 before
  // the first read() (the frame decoded while opening is not counted until it is handed out).
  std::int64_t framesRead() const { return m_sampled == 0 && !m_ended ? 0 : m_position; }
  // Frames handed out by read() so far.
  std::int64_t framesSampled() const { return m_sampled; }
  // True once a video ended before the frame count its header claimed (see header comment).
  bool truncated() const { return m_truncated; }
  // Frame count the video header claimed when opened (image folder: the number of images).
  std::int64_t claimedFrameCount() const { return m_claimedFrames; }

 private:
  void openVideo();
  void openFolder();
  void reachEnd();
  bool grabVideo();
  bool decodeVideo(cv::Mat& out);
  void loadImage(std::int64_t index, cv::Mat& out);
  void finish(const cv::Mat& raw, Frame& frame);

  FrameSourceOptions m_options;
  SourceInfo m_info;
  int m_skip = 1;
  double m_scale = 1.0;
  cv::Size m_frameSize;
  std::int64_t m_position = 0;  // next source frame index
  std::int64_t m_sampled = 0;
  std::int64_t m_claimedFrames = 0;
  bool m_truncated = false;
  bool m_ended = false;
  cv::VideoCapture m_capture;
  cv::Mat m_first;  // first frame, decoded while opening, handed out by the first read()
  cv::Mat m_raw;    // decode buffer
  std::vector<std::string> m_files;  // image folder: sorted image paths
};

// Natural ("human") order of file names: digit runs compare by value ("img2" < "img10"), the rest
// compares case-insensitively, ties broken by the plain byte order so the order is total.
bool naturalLess(const std::string& a, const std::string& b);

// True when the file name has an image extension FrameSource reads from folders
// (jpg, jpeg, png, tif, tiff, bmp; any case).
bool isImageFileName(const std::string& name);

// The image files of a folder (regular files with an image extension, not sub-folders) by name, in
// natural order: an image-folder source's frames, frame i being the i-th. The one listing that
// tracking (FrameSource), the shown frames, imports and exports all use. Throws reef::Error naming
// the folder when it cannot be listed.
std::vector<std::string> listImageNames(const std::string& dir);

// Opens a video file with FFmpeg when this OpenCV has it (else any backend). Every video open goes
// through here: letting OpenCV try all backends probes cameras (gphoto2/libusb), which is slow and
// leaks inside those libraries. False when the file cannot be opened.
bool openVideoFile(cv::VideoCapture& capture, const std::string& path);

// Random access to one video's frames (the source frame of a patch, the preview's scrubbing and
// playback): one open capture; the next frame is read on, a gap of up to 12 frames is grabbed over
// (a grab demuxes and decodes; beyond that a seek is cheaper), and otherwise it seeks, trusting the
// seek only when the container reports the position asked for (exact for intra-only codecs such as
// MJPG, usually for others), else it reopens the video and reads forward from the start.
class VideoFrameReader {
 public:
  explicit VideoFrameReader(std::string path);  // reef::Error "<path>: cannot open the video"
  // Frame `index` as BGR into `out`. False when the video ends first; then *framesPresent (when
  // given) is the number of frames it was seen to hold. reef::Error for a negative index, or a
  // frame that is there but does not decode.
  bool read(std::int64_t index, cv::Mat& out, std::int64_t* framesPresent = nullptr);
  double fps() const;                 // what the container says (0: unknown)
  std::int64_t frameCountClaimed() const;  // what its header says (0: unknown)

 private:
  void reopen();
  std::string m_path;
  cv::VideoCapture m_capture;
  std::int64_t m_next = 0;  // the frame the capture reads next
};

}  // namespace reef
