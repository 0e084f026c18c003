#include "core/video/frame_source.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio/registry.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <system_error>

#include "core/util/error.h"

namespace fs = std::filesystem;

namespace reef {

namespace {

constexpr int kMinFrameSide = 128;
constexpr double kMaxFps = 1000.0;

bool validRate(double fps) { return std::isfinite(fps) && fps > 0.0 && fps <= kMaxFps; }

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

}  // namespace

const char* sourceKindName(SourceKind kind) {
  switch (kind) {
    case SourceKind::Video: return "video";
    case SourceKind::ImageFolder: return "image_folder";
  }
  return "unknown";
}

const OptionTable<FrameSourceOptions>& FrameSourceOptions::table() {
  using O = FrameSourceOptions;
  static const OptionTable<O> t =
      OptionTable<O>()
          .real("target_fps", &O::targetFps, "sampling rate in frames per second", 0, kMaxFps, true, false)
          .cliFlag("fps")
          .metavar("F")
          .real("downscale", &O::downscale, "downscale factor before detection in (0,1]; 0 = automatic (long side <= 1280)",
                0, 1, false, false)
          .cliFlag("scale")
          .metavar("S")
          .integer("auto_max_side", &O::autoMaxSide, "long side in pixels that automatic downscaling allows", kMinFrameSide,
                   kOptionUnbounded)
          .cliFlag("")
          .integer("max_frames", &O::maxFrames, "at most this many sampled frames per source (0 = all)", 0,
                   std::numeric_limits<std::int64_t>::max())
          .metavar("M")
          .real("folder_fps", &O::folderFps, "nominal frame rate of an image folder", 0, kMaxFps, true, false)
          .cliFlag("")
          .real("fps_override", &O::fpsOverride, "replaces the frame rate a video reports (0 = the file's)", 0, kMaxFps,
                false, false)
          .notStored()
          .cliFlag("");
  return t;
}

void FrameSourceOptions::check() const { table().check(*this); }

bool isImageFileName(const std::string& name) {
  const std::string ext = lower(fs::path(name).extension().string());
  return ext == ".jpg" || ext == ".jpeg" || ext == ".png" || ext == ".tif" || ext == ".tiff" ||
         ext == ".bmp";
}

std::vector<std::string> listImageNames(const std::string& dir) {
  std::error_code ec;
  fs::directory_iterator it(dir, ec);
  REEF_CHECK(!ec, dir, ": cannot list the folder (", ec.message(), ")");
  std::vector<std::string> names;
  for (const fs::directory_entry& entry : it) {
    std::error_code fileEc;
    if (!entry.is_regular_file(fileEc)) continue;  // follows links; a sub-folder "x.png/" is no frame
    std::string name = entry.path().filename().string();
    if (isImageFileName(name)) names.push_back(std::move(name));
  }
  std::sort(names.begin(), names.end(), naturalLess);
  return names;
}

bool naturalLess(const std::string& a, const std::string& b) {
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    const unsigned char ca = static_cast<unsigned char>(a[i]);
    const unsigned char cb = static_cast<unsigned char>(b[j]);
    if (std::isdigit(ca) && std::isdigit(cb)) {
      std::size_t ei = i, ej = j;
      while (ei < a.size() && std::isdigit(static_cast<unsigned char>(a[ei]))) ++ei;
      while (ej < b.size() && std::isdigit(static_cast<unsigned char>(b[ej]))) ++ej;
      // Compare by value without overflow: strip leading zeros, then length, then digits.
      std::size_t si = i, sj = j;
      while (si + 1 < ei && a[si] == '0') ++si;
      while (sj + 1 < ej && b[sj] == '0') ++sj;
      const std::size_t li = ei - si, lj = ej - sj;
      if (li != lj) return li < lj;
      const int c = a.compare(si, li, b, sj, lj);
      if (c != 0) return c < 0;
      // Same value: fewer leading zeros first ("1" < "01"), decided only at the end (tie-break).
      i = ei;
      j = ej;
      continue;
    }
    const int la = std::tolower(ca), lb = std::tolower(cb);
    if (la != lb) return la < lb;
    ++i;
    ++j;
  }
  if ((a.size() - i) != (b.size() - j)) return (a.size() - i) < (b.size() - j);
  return a < b;
}

FrameSource::FrameSource(const std::string& path, const FrameSourceOptions& options) : m_options(options) {
  try {
    m_options.check();
  } catch (const Error& e) {
    REEF_FAIL("cannot open ", path, ": ", e.what());
  }
  m_info.path = path;
  REEF_CHECK(!path.empty(), "no source path given");
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  REEF_CHECK(!ec && fs::exists(status), "no such file or folder: ", path);
  if (fs::is_directory(status)) {
    m_info.kind = SourceKind::ImageFolder;
    openFolder();
  } else {
    REEF_CHECK(fs::is_regular_file(status), path, ": not a regular file or folder");
    REEF_CHECK(!isImageFileName(path), path,
               ": is a single image; give the folder that holds the image sequence instead");
    m_info.kind = SourceKind::Video;
    openVideo();
  }

  const int w = m_info.width, h = m_info.height;
  if (m_options.downscale > 0.0) {
    m_scale = m_options.downscale;
  } else {
    // 1/k for the smallest whole k that brings the long side to <= autoMaxSide: whole factors
    // take cv::resize's fast INTER_AREA path (1 ms for 1080p -> 540p, against 10 ms for -> 720p).
    const int longSide = std::max(w, h);
    const int k = (longSide + m_options.autoMaxSide - 1) / m_options.autoMaxSide;
    m_scale = 1.0 / std::max(1, k);
  }
  m_frameSize = cv::Size(std::max(1, cvRound(w * m_scale)), std::max(1, cvRound(h * m_scale)));
  REEF_CHECK(m_frameSize.width >= kMinFrameSide && m_frameSize.height >= kMinFrameSide, path,
             ": frames are ", w, "x", h, (m_scale < 1.0 ? " (" : ""),
             (m_scale < 1.0 ? std::to_string(m_frameSize.width) + "x" + std::to_string(m_frameSize.height) +
                                  " after downscaling)"
                            : std::string()),
             ", smaller than the ", kMinFrameSide, "x", kMinFrameSide, " minimum");

  const double ratio = m_info.fps / m_options.targetFps;
  m_skip = std::max(1, static_cast<int>(std::lround(ratio)));
}

FrameSource::~FrameSource() = default;

void FrameSource::openVideo() {
  const std::string& path = m_info.path;
  {
    std::ifstream probe(path, std::ios::binary);
    char byte = 0;
    REEF_CHECK(probe.good(), "cannot read ", path, " (permission denied or I/O error)");
    REEF_CHECK(probe.read(&byte, 1).good(), path, ": empty file, not a video");
  }
  REEF_CHECK(openVideoFile(m_capture, path), path, ": not a video, or a format OpenCV/FFmpeg cannot open");

  double fps = m_options.fpsOverride > 0.0 ? m_options.fpsOverride : m_capture.get(cv::CAP_PROP_FPS);
  REEF_CHECK(validRate(fps), path, ": the video reports an invalid frame rate (", fps,
             " fps; must be in (0, 1000]); set fpsOverride if the header is wrong");
  m_info.fps = fps;
  const double claimed = m_capture.get(cv::CAP_PROP_FRAME_COUNT);
  m_claimedFrames = (std::isfinite(claimed) && claimed > 0.0) ? static_cast<std::int64_t>(std::llround(claimed)) : 0;
  m_info.frameCount = m_claimedFrames;

  REEF_CHECK(m_capture.read(m_first) && !m_first.empty(), path,
             ": no decodable frame (corrupt or truncated video)");
  REEF_CHECK(m_first.type() == CV_8UC3, path, ": unexpected decoded pixel type ", m_first.type());
  m_position = 1;
  m_info.width = m_first.cols;
  m_info.height = m_first.rows;
}

void FrameSource::openFolder() {
  const std::string& path = m_info.path;
  m_files = listImageNames(path);
  REEF_CHECK(!m_files.empty(), path, ": folder has no images (jpg, jpeg, png, tif, tiff, bmp)");
  for (std::string& name : m_files) name = (fs::path(path) / name).string();

  m_info.fps = m_options.folderFps;
  m_claimedFrames = static_cast<std::int64_t>(m_files.size());
  m_info.frameCount = m_claimedFrames;
  m_first = cv::imread(m_files.front(), cv::IMREAD_COLOR);
  REEF_CHECK(!m_first.empty(), "cannot read image ", m_files.front(), " (unreadable or not an image)");
  m_info.width = m_first.cols;
  m_info.height = m_first.rows;
  m_position = 0;  // folders: m_position is the next image to hand out
}

std::int64_t FrameSource::expectedSamples() const {
  const std::int64_t n = m_info.frameCount;
  std::int64_t samples = n > 0 ? (n + m_skip - 1) / m_skip : 0;
  if (m_options.maxFrames > 0) samples = n > 0 ? std::min(samples, m_options.maxFrames) : m_options.maxFrames;
  return samples;
}

void FrameSource::reachEnd() {
  m_ended = true;
  if (m_info.kind != SourceKind::Video) return;
  // m_position frames exist. A header estimate may be a frame or two off; call it truncation only
  // when clearly fewer frames were present than claimed.
  const std::int64_t present = m_position;
  if (m_claimedFrames > 0 && present < m_claimedFrames &&
      m_claimedFrames - present > std::max<std::int64_t>(2, m_claimedFrames / 100)) {
    m_truncated = true;
  }
  m_info.frameCount = present;
}

bool FrameSource::grabVideo() { return m_capture.grab(); }

bool FrameSource::decodeVideo(cv::Mat& out) { return m_capture.read(out) && !out.empty(); }

void FrameSource::loadImage(std::int64_t index, cv::Mat& out) {
  const std::string& file = m_files[static_cast<std::size_t>(index)];
  out = cv::imread(file, cv::IMREAD_COLOR);
  REEF_CHECK(!out.empty(), "cannot read image ", file, " (unreadable or not an image)");
  REEF_CHECK(out.cols == m_info.width && out.rows == m_info.height, "image ", file, " is ", out.cols, "x",
             out.rows, ", but the first image of ", m_info.path, " is ", m_info.width, "x", m_info.height);
}

void FrameSource::finish(const cv::Mat& raw, Frame& frame) {
  frame.scale = m_scale;
  if (m_scale == 1.0) {
    if (raw.data != frame.image.data) frame.image = raw;
    return;
  }
  cv::resize(raw, frame.image, m_frameSize, 0.0, 0.0, cv::INTER_AREA);
}

bool FrameSource::read(Frame& frame) {
  if (m_ended) return false;
  if (m_options.maxFrames > 0 && m_sampled >= m_options.maxFrames) {
    m_ended = true;  // stopped by the limit: the end of the source was not reached, keep the estimate
    return false;
  }
  if (m_info.kind == SourceKind::ImageFolder) {
    if (m_position >= static_cast<std::int64_t>(m_files.size())) {
      m_ended = true;
      return false;
    }
    const std::int64_t index = m_position;
    if (index == 0 && !m_first.empty()) {
      m_raw = m_first;
      m_first.release();
    } else {
      loadImage(index, m_raw);
    }
    finish(m_raw, frame);
    if (m_scale == 1.0) m_raw = cv::Mat();  // frame.image now owns the pixels
    frame.index = index;
    m_position = std::min<std::int64_t>(index + m_skip, static_cast<std::int64_t>(m_files.size()));
    ++m_sampled;
    return true;
  }

  // Video. m_position = frames consumed; the next sampled frame is m_sampled * m_skip.
  const std::int64_t target = m_sampled * m_skip;
  if (m_sampled == 0) {
    if (m_scale == 1.0) {
      frame.image = m_first;
    } else {
      finish(m_first, frame);
    }
    m_first.release();
    frame.scale = m_scale;
    frame.index = 0;
    ++m_sampled;
    return true;
  }
  while (m_position < target) {
    if (!grabVideo()) {
      reachEnd();
      return false;
    }
    ++m_position;
  }
  cv::Mat& buffer = (m_scale == 1.0) ? frame.image : m_raw;
  if (!decodeVideo(buffer)) {
    reachEnd();
    return false;
  }
  REEF_CHECK(buffer.cols == m_info.width && buffer.rows == m_info.height && buffer.type() == CV_8UC3, m_info.path,
             ": frame ", m_position, " is ", buffer.cols, "x", buffer.rows, ", but the video started at ", m_info.width,
             "x", m_info.height, " (resolution changes are not supported)");
  finish(buffer, frame);
  frame.index = m_position;
  ++m_position;
  ++m_sampled;
  return true;
}

bool openVideoFile(cv::VideoCapture& capture, const std::string& path) {
  const int api = cv::videoio_registry::hasBackend(cv::CAP_FFMPEG) ? cv::CAP_FFMPEG : cv::CAP_ANY;
  return capture.open(path, api) && capture.isOpened();
}

VideoFrameReader::VideoFrameReader(std::string path) : m_path(std::move(path)) {
  REEF_CHECK(openVideoFile(m_capture, m_path), m_path, ": cannot open the video");
}

void VideoFrameReader::reopen() {
  m_capture.release();
  REEF_CHECK(openVideoFile(m_capture, m_path), m_path, ": cannot reopen the video");
  m_next = 0;
}

bool VideoFrameReader::read(std::int64_t index, cv::Mat& out, std::int64_t* framesPresent) {
  REEF_CHECK(index >= 0, m_path, ": bad frame index ", index);
  if (index < m_next || index > m_next + 12) {
    m_capture.set(cv::CAP_PROP_POS_FRAMES, static_cast<double>(index));
    const auto at = static_cast<std::int64_t>(m_capture.get(cv::CAP_PROP_POS_FRAMES));
    if (at < 0 || at > index) {
      reopen();
    } else {
      m_next = at;
    }
  }
  auto ended = [&](std::int64_t at) {
    if (framesPresent) *framesPresent = at;
    m_next = std::numeric_limits<std::int64_t>::max() / 2;  // seek next time
    return false;
  };
  for (; m_next < index; ++m_next)
    if (!m_capture.grab()) return ended(m_next);
  if (!m_capture.grab()) return ended(index);
  m_next = index + 1;
  REEF_CHECK(m_capture.retrieve(out) && !out.empty(), m_path, ": cannot decode frame ", index);
  return true;
}

double VideoFrameReader::fps() const {
  const double f = m_capture.get(cv::CAP_PROP_FPS);
  return std::isfinite(f) && f > 0 ? f : 0.0;
}

std::int64_t VideoFrameReader::frameCountClaimed() const {
  const double n = m_capture.get(cv::CAP_PROP_FRAME_COUNT);
  return std::isfinite(n) && n > 0 ? static_cast<std::int64_t>(n) : 0;
}

}  // namespace reef
