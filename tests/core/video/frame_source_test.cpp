// FrameSource: image-folder order, sampling arithmetic, downscaling, limits, and every bad input.

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "core/util/error.h"
#include "core/video/frame_source.h"

namespace fs = std::filesystem;
using reef::Frame;
using reef::FrameSource;
using reef::FrameSourceOptions;

namespace {

// Grey level that encodes frame index i (survives MJPG on a flat frame within a few levels).
int levelOf(int i) { return 20 + (i * 7) % 220; }

// Mean grey level of the centre of a frame.
double centreLevel(const cv::Mat& bgr) {
  const cv::Rect r(bgr.cols / 4, bgr.rows / 4, bgr.cols / 2, bgr.rows / 2);
  return cv::mean(bgr(r))[0];
}

class FrameSourceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::random_device rd;
    m_dir = fs::temp_directory_path() / ("reef_video_test_" + std::to_string(rd()) + std::to_string(::getpid()));
    fs::create_directories(m_dir);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(m_dir, ec);
  }

  // Writes an MJPG AVI whose frame i is flat with grey level levelOf(i).
  std::string writeVideo(const std::string& name, int frames, double fps, cv::Size size) {
    const std::string path = (m_dir / name).string();
    cv::VideoWriter writer(path, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps, size, true);
    EXPECT_TRUE(writer.isOpened()) << "cannot write " << path;
    for (int i = 0; i < frames; ++i) {
      cv::Mat f(size, CV_8UC3, cv::Scalar::all(levelOf(i)));
      writer.write(f);
    }
    writer.release();
    return path;
  }

  std::string writeBytes(const std::string& name, const std::string& bytes) {
    const std::string path = (m_dir / name).string();
    std::ofstream out(path, std::ios::binary);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    return path;
  }

  static std::string readBytes(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }

  fs::path m_dir;
};

// Expects `fn` to throw reef::Error whose message contains `needle` (normally the file name).
template <typename Fn>
void expectErrorNaming(Fn fn, const std::string& needle) {
  try {
    fn();
    ADD_FAILURE() << "no reef::Error thrown (expected one naming " << needle << ")";
  } catch (const reef::Error& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << "message: " << e.what();
  }
}

}  // namespace

TEST(NaturalSort, DigitRunsCompareByValue) {
  EXPECT_TRUE(reef::naturalLess("img2", "img10"));
  EXPECT_FALSE(reef::naturalLess("img10", "img2"));
  EXPECT_TRUE(reef::naturalLess("img9.png", "img10.png"));
  EXPECT_TRUE(reef::naturalLess("a1b2", "a1b10"));
  EXPECT_TRUE(reef::naturalLess("IMG1", "img2"));  // case-insensitive text
  EXPECT_TRUE(reef::naturalLess("frame_00_01_09", "frame_00_01_10"));
  EXPECT_TRUE(reef::naturalLess("x99999999999999999999", "x100000000000000000000"));  // no overflow
  EXPECT_FALSE(reef::naturalLess("same", "same"));
  // Total order: equal values with different zero padding are still ordered, consistently.
  EXPECT_NE(reef::naturalLess("f01", "f1"), reef::naturalLess("f1", "f01"));

  std::vector<std::string> names = {"img10.png", "img2.png", "img1.png", "IMG3.png", "img20.png", "img100.png"};
  std::sort(names.begin(), names.end(), reef::naturalLess);
  const std::vector<std::string> expected = {"img1.png", "img2.png", "IMG3.png", "img10.png", "img20.png", "img100.png"};
  EXPECT_EQ(names, expected);
}

TEST(ImageFileNames, Extensions) {
  EXPECT_TRUE(reef::isImageFileName("a.jpg"));
  EXPECT_TRUE(reef::isImageFileName("a.JPEG"));
  EXPECT_TRUE(reef::isImageFileName("dir/a.TiF"));
  EXPECT_TRUE(reef::isImageFileName("a.bmp"));
  EXPECT_TRUE(reef::isImageFileName("a.png"));
  EXPECT_FALSE(reef::isImageFileName("a.txt"));
  EXPECT_FALSE(reef::isImageFileName("a.mp4"));
  EXPECT_FALSE(reef::isImageFileName("png"));
}

TEST_F(FrameSourceTest, ImageFolderNaturalOrder) {
  // Written in a scrambled order; the grey level tells which position each image must have.
  const std::vector<std::string> ordered = {"img1.png", "img2.png", "IMG3.jpg", "img10.png", "img11.bmp", "img100.tif"};
  const std::vector<int> writeOrder = {3, 0, 5, 1, 4, 2};
  for (int k : writeOrder) {
    cv::Mat f(200, 240, CV_8UC3, cv::Scalar::all(levelOf(k)));
    ASSERT_TRUE(cv::imwrite((m_dir / ordered[k]).string(), f));
  }
  writeBytes("notes.txt", "not an image");
  fs::create_directories(m_dir / "sub.png");  // a folder with an image-like name is not an image

  FrameSource src(m_dir.string());
  EXPECT_EQ(src.info().kind, reef::SourceKind::ImageFolder);
  EXPECT_STREQ(reef::sourceKindName(src.info().kind), "image_folder");
  EXPECT_EQ(src.info().frameCount, 6);
  EXPECT_EQ(src.info().width, 240);
  EXPECT_EQ(src.info().height, 200);
  EXPECT_DOUBLE_EQ(src.info().fps, 10.0);  // nominal folder rate
  EXPECT_EQ(src.skip(), 1);
  EXPECT_EQ(src.expectedSamples(), 6);
  Frame f;
  int n = 0;
  while (src.read(f)) {
    EXPECT_EQ(f.index, n);
    EXPECT_NEAR(centreLevel(f.image), levelOf(n), 3.0) << "image " << n << " out of natural order";
    ++n;
  }
  EXPECT_EQ(n, 6);
  EXPECT_FALSE(src.read(f));
  EXPECT_EQ(src.framesSampled(), 6);
}

TEST_F(FrameSourceTest, ImageFolderSamplingAndLimit) {
  for (int i = 0; i < 10; ++i) {
    cv::Mat f(160, 160, CV_8UC3, cv::Scalar::all(levelOf(i)));
    ASSERT_TRUE(cv::imwrite((m_dir / ("f" + std::to_string(i) + ".png")).string(), f));
  }
  FrameSourceOptions o;
  o.folderFps = 30.0;  // nominal 30 fps, sampled at 10: every third image
  FrameSource src(m_dir.string(), o);
  EXPECT_EQ(src.skip(), 3);
  EXPECT_EQ(src.expectedSamples(), 4);
  std::vector<std::int64_t> got;
  Frame f;
  while (src.read(f)) {
    got.push_back(f.index);
    EXPECT_NEAR(centreLevel(f.image), levelOf(static_cast<int>(f.index)), 3.0);
  }
  EXPECT_EQ(got, (std::vector<std::int64_t>{0, 3, 6, 9}));

  o.maxFrames = 2;
  FrameSource limited(m_dir.string(), o);
  EXPECT_EQ(limited.expectedSamples(), 2);
  int n = 0;
  while (limited.read(f)) ++n;
  EXPECT_EQ(n, 2);
}

TEST_F(FrameSourceTest, VideoSamplingSkipArithmetic) {
  const std::string path = writeVideo("clip.avi", 47, 30.0, cv::Size(320, 240));
  struct Case {
    double target;
    int skip;
  };
  // skip = max(1, round(30 / target))
  for (const Case c : {Case{10.0, 3}, Case{7.0, 4}, Case{12.0, 3}, Case{15.0, 2}, Case{30.0, 1}, Case{100.0, 1},
                       Case{1.0, 30}}) {
    FrameSourceOptions o;
    o.targetFps = c.target;
    FrameSource src(path, o);
    EXPECT_EQ(src.info().kind, reef::SourceKind::Video);
    EXPECT_NEAR(src.info().fps, 30.0, 1e-6);
    EXPECT_EQ(src.info().width, 320);
    EXPECT_EQ(src.info().height, 240);
    ASSERT_EQ(src.skip(), c.skip) << "target " << c.target;
    Frame f;
    std::int64_t expect = 0;
    int n = 0;
    while (src.read(f)) {
      EXPECT_EQ(f.index, expect) << "target " << c.target;
      EXPECT_NEAR(centreLevel(f.image), levelOf(static_cast<int>(f.index)), 4.0)
          << "frame " << f.index << " has the content of another frame";
      expect += c.skip;
      ++n;
    }
    EXPECT_EQ(n, (47 + c.skip - 1) / c.skip) << "target " << c.target;
    EXPECT_EQ(src.framesRead(), 47);  // consumed to the end
    EXPECT_EQ(src.info().frameCount, 47);
    EXPECT_FALSE(src.truncated());
  }
}

TEST_F(FrameSourceTest, VideoDownscaleAndMaxFrames) {
  const std::string path = writeVideo("big.avi", 12, 10.0, cv::Size(640, 480));
  {
    FrameSourceOptions o;
    o.downscale = 0.5;
    FrameSource src(path, o);
    EXPECT_DOUBLE_EQ(src.scale(), 0.5);
    EXPECT_EQ(src.frameSize(), cv::Size(320, 240));
    Frame f;
    ASSERT_TRUE(src.read(f));
    EXPECT_EQ(f.image.size(), cv::Size(320, 240));
    EXPECT_EQ(f.image.type(), CV_8UC3);
    EXPECT_DOUBLE_EQ(f.scale, 0.5);
    EXPECT_EQ(src.info().width, 640);  // the info keeps the source size
    ASSERT_TRUE(src.read(f));
    EXPECT_EQ(f.image.size(), cv::Size(320, 240));
    EXPECT_NEAR(centreLevel(f.image), levelOf(1), 4.0);
  }
  {
    FrameSource automatic(path);  // 640 <= autoMaxSide: full size
    EXPECT_DOUBLE_EQ(automatic.scale(), 1.0);
    FrameSourceOptions o;
    o.autoMaxSide = 320;
    FrameSource halved(path, o);
    EXPECT_DOUBLE_EQ(halved.scale(), 0.5);
    EXPECT_EQ(halved.frameSize(), cv::Size(320, 240));
    o.autoMaxSide = 300;  // 640 / 2 > 300: a third
    FrameSource third(path, o);
    EXPECT_DOUBLE_EQ(third.scale(), 1.0 / 3.0);
    EXPECT_EQ(third.frameSize(), cv::Size(213, 160));
    o.autoMaxSide = 639;
    EXPECT_DOUBLE_EQ(FrameSource(path, o).scale(), 0.5);
    o.autoMaxSide = 640;
    EXPECT_DOUBLE_EQ(FrameSource(path, o).scale(), 1.0);
  }
  {
    FrameSourceOptions o;
    o.maxFrames = 5;
    o.targetFps = 5.0;  // skip 2
    FrameSource src(path, o);
    EXPECT_EQ(src.expectedSamples(), 5);
    Frame f;
    std::vector<std::int64_t> got;
    while (src.read(f)) got.push_back(f.index);
    EXPECT_EQ(got, (std::vector<std::int64_t>{0, 2, 4, 6, 8}));
    EXPECT_EQ(src.framesSampled(), 5);
    EXPECT_FALSE(src.truncated());
  }
}

TEST_F(FrameSourceTest, MissingPath) {
  const std::string path = (m_dir / "no_such_clip.mp4").string();
  expectErrorNaming([&] { FrameSource s(path); }, "no_such_clip.mp4");
}

TEST_F(FrameSourceTest, CorruptFileOfRandomBytes) {
  std::mt19937 rng(7);
  std::string bytes(64 * 1024, '\0');
  for (char& c : bytes) c = static_cast<char>(rng() & 0xff);
  const std::string path = writeBytes("garbage.mp4", bytes);
  expectErrorNaming([&] { FrameSource s(path); }, "garbage.mp4");
  const std::string empty = writeBytes("empty.avi", "");
  expectErrorNaming([&] { FrameSource s(empty); }, "empty.avi");
}

TEST_F(FrameSourceTest, TruncatedVideo) {
  const std::string good = writeVideo("full.avi", 60, 10.0, cv::Size(320, 240));
  const std::string bytes = readBytes(good);
  ASSERT_GT(bytes.size(), 10000u);

  // Half the file: opens, reads the frames that are there, says it was truncated, never crashes.
  const std::string half = writeBytes("half.avi", bytes.substr(0, bytes.size() / 2));
  FrameSource src(half);
  EXPECT_EQ(src.claimedFrameCount(), 60);
  Frame f;
  int n = 0;
  std::int64_t last = -1;
  while (src.read(f)) {
    EXPECT_EQ(f.index, last + 1);
    last = f.index;
    ++n;
  }
  EXPECT_GT(n, 0);
  EXPECT_LT(n, 60);
  EXPECT_TRUE(src.truncated());
  EXPECT_EQ(src.info().frameCount, src.framesRead());
  EXPECT_LT(src.info().frameCount, 60);

  // Only the header: no decodable frame is an error naming the file.
  const std::string stub = writeBytes("stub.avi", bytes.substr(0, 4096));
  expectErrorNaming([&] { FrameSource s(stub); }, "stub.avi");
}

TEST_F(FrameSourceTest, EmptyFolderAndFolderWithoutImages) {
  fs::create_directories(m_dir / "empty_dir");
  expectErrorNaming([&] { FrameSource s((m_dir / "empty_dir").string()); }, "empty_dir");
  fs::create_directories(m_dir / "texts");
  writeBytes("texts/a.txt", "x");
  writeBytes("texts/b.csv", "y");
  expectErrorNaming([&] { FrameSource s((m_dir / "texts").string()); }, "texts");
}

TEST_F(FrameSourceTest, BadImagesInFolder) {
  fs::create_directories(m_dir / "seq");
  cv::Mat f(200, 200, CV_8UC3, cv::Scalar::all(100));
  ASSERT_TRUE(cv::imwrite((m_dir / "seq/a1.png").string(), f));
  writeBytes("seq/a2.png", "this is not a png");
  cv::Mat other(300, 200, CV_8UC3, cv::Scalar::all(100));
  ASSERT_TRUE(cv::imwrite((m_dir / "seq/a3.png").string(), other));
  FrameSource src((m_dir / "seq").string());
  Frame frame;
  ASSERT_TRUE(src.read(frame));
  expectErrorNaming([&] { src.read(frame); }, "a2.png");

  fs::remove(m_dir / "seq/a2.png");
  FrameSource src2((m_dir / "seq").string());
  ASSERT_TRUE(src2.read(frame));
  expectErrorNaming([&] { src2.read(frame); }, "a3.png");

  // A broken first image fails at open.
  fs::create_directories(m_dir / "broken");
  writeBytes("broken/b1.jpg", "junk");
  expectErrorNaming([&] { FrameSource s((m_dir / "broken").string()); }, "b1.jpg");
}

TEST_F(FrameSourceTest, SingleImageIsNotAVideo) {
  cv::Mat f(200, 200, CV_8UC3, cv::Scalar::all(100));
  const std::string path = (m_dir / "still.png").string();
  ASSERT_TRUE(cv::imwrite(path, f));
  expectErrorNaming([&] { FrameSource s(path); }, "still.png");
}

TEST_F(FrameSourceTest, FramesTooSmall) {
  const std::string tiny = writeVideo("tiny.avi", 5, 10.0, cv::Size(64, 64));
  expectErrorNaming([&] { FrameSource s(tiny); }, "tiny.avi");
  // Large enough, but not after downscaling.
  const std::string small = writeVideo("small.avi", 5, 10.0, cv::Size(200, 200));
  EXPECT_NO_THROW(FrameSource s(small));
  FrameSourceOptions o;
  o.downscale = 0.5;
  expectErrorNaming([&] { FrameSource s(small, o); }, "small.avi");
  // Image folder with tiny images.
  fs::create_directories(m_dir / "thumbs");
  ASSERT_TRUE(cv::imwrite((m_dir / "thumbs/t1.png").string(), cv::Mat(100, 300, CV_8UC3, cv::Scalar::all(1))));
  expectErrorNaming([&] { FrameSource s((m_dir / "thumbs").string()); }, "thumbs");
}

TEST_F(FrameSourceTest, AbsurdRates) {
  const std::string path = writeVideo("rates.avi", 5, 10.0, cv::Size(200, 200));
  for (double target : {0.0, -5.0, 5000.0, std::nan("")}) {
    FrameSourceOptions o;
    o.targetFps = target;
    EXPECT_THROW(o.check(), reef::Error);
    expectErrorNaming([&] { FrameSource s(path, o); }, "rates.avi");
  }
  for (double fps : {-1.0, 2000.0}) {
    FrameSourceOptions o;
    o.fpsOverride = fps;
    expectErrorNaming([&] { FrameSource s(path, o); }, "fps_override");
  }
  {
    FrameSourceOptions o;
    o.folderFps = 0.0;
    EXPECT_THROW(o.check(), reef::Error);
    o = FrameSourceOptions{};
    o.downscale = 1.5;
    EXPECT_THROW(o.check(), reef::Error);
    o = FrameSourceOptions{};
    o.maxFrames = -1;
    EXPECT_THROW(o.check(), reef::Error);
  }
  // A video whose header claims an absurd rate: patch the AVI stream header (strh dwRate, with
  // dwScale 1) of a valid 10 fps file to 5000 fps. Refused, naming the file, unless overridden.
  std::string bytes = readBytes(path);
  const std::size_t strh = bytes.find("strh");
  ASSERT_NE(strh, std::string::npos);
  std::uint32_t scale = 0;
  std::memcpy(&scale, bytes.data() + strh + 28, 4);
  ASSERT_EQ(scale, 1u) << "unexpected AVI layout from VideoWriter";
  const std::uint32_t rate = 5000;
  std::memcpy(&bytes[strh + 32], &rate, 4);
  const std::string fast = writeBytes("fast.avi", bytes);
  expectErrorNaming([&] { FrameSource s(fast); }, "fast.avi");
  expectErrorNaming([&] { FrameSource s(fast); }, "5000");
  FrameSourceOptions o;
  o.fpsOverride = 25.0;
  FrameSource s(fast, o);
  EXPECT_DOUBLE_EQ(s.info().fps, 25.0);
  EXPECT_EQ(s.skip(), 3);
}
