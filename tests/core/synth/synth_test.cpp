// Tests of core/synth: determinism, ground truth that agrees with the pixels, camera consistency,
// the data set on disk, cancellation and option checks.

#include <gtest/gtest.h>
#include <unistd.h>

#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "core/synth/synth.h"
#include "core/util/error.h"
#include "core/util/fileio.h"
#include "core/util/job.h"

namespace reef {
namespace {

namespace fs = std::filesystem;

SynthOptions smallOptions() {
  SynthOptions o;
  o.frames = 24;
  o.width = 320;
  o.height = 240;
  return o;
}

// The default video (640x480), built once, and every 4th of its first 100 frames rendered once.
class SynthVideo : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    SynthOptions o;
    o.frames = 100;
    // REEF_SYNTH_TEST_SEED runs these tests on another world (to probe robustness by hand).
    if (const char* seed = std::getenv("REEF_SYNTH_TEST_SEED")) o.seed = std::strtoull(seed, nullptr, 10);
    s_reef = std::make_unique<SynthReef>(o);
    s_frames.clear();
    for (int i = 0; i < o.frames; i += 4) s_frames.push_back(s_reef->frame(i));
  }
  static void TearDownTestSuite() {
    s_frames.clear();
    s_reef.reset();
  }
  static std::unique_ptr<SynthReef> s_reef;
  static std::vector<SynthFrame> s_frames;
};
std::unique_ptr<SynthReef> SynthVideo::s_reef;
std::vector<SynthFrame> SynthVideo::s_frames;

class TempDir {
 public:
  TempDir() {
    m_path = fs::temp_directory_path() /
             ("reef_synth_test_" + std::to_string(::getpid()) + "_" + std::to_string(s_counter++));
    fs::remove_all(m_path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(m_path, ec);
  }
  const fs::path& path() const { return m_path; }

 private:
  static inline int s_counter = 0;
  fs::path m_path;
};

double ncc(const cv::Mat& a, const cv::Mat& b) {
  cv::Scalar ma, sa, mb, sb;
  cv::meanStdDev(a, ma, sa);
  cv::meanStdDev(b, mb, sb);
  if (sa[0] < 1e-6 || sb[0] < 1e-6) return 0.0;
  cv::Mat da = a - ma[0], db = b - mb[0];
  return cv::mean(da.mul(db))[0] / (sa[0] * sb[0]);
}

cv::Mat grayFloat(const cv::Mat& bgr) {
  cv::Mat g, f;
  cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
  g.convertTo(f, CV_32F);
  return f;
}

// True when the (2r+1)^2 box around p lies in the image, holds one mask class and no particle.
bool cleanBox(const SynthFrame& f, cv::Point p, int r, int* cls) {
  cv::Rect box(p.x - r, p.y - r, 2 * r + 1, 2 * r + 1);
  if ((box & cv::Rect(0, 0, f.mask.cols, f.mask.rows)) != box) return false;
  double lo, hi;
  cv::minMaxLoc(f.mask(box), &lo, &hi);
  if (lo != hi) return false;
  if (cv::countNonZero(f.particleMask(box)) != 0) return false;
  if (cls) *cls = static_cast<int>(lo);
  return true;
}

// 255 where the (2r+1)^2 box around a pixel lies in the frame, in one class and off particles.
cv::Mat interiorMask(const SynthFrame& f, int r) {
  const cv::Mat kernel = cv::Mat::ones(2 * r + 1, 2 * r + 1, CV_8UC1);
  cv::Mat clean(f.mask.size(), CV_8UC1, cv::Scalar(0));
  for (int c = 0; c < kSynthClassCount; ++c) {
    cv::Mat e;
    cv::erode(f.mask == c, e, kernel, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, 0);
    clean |= e;
  }
  cv::Mat particles;
  cv::dilate(f.particleMask, particles, kernel);
  clean.setTo(0, particles);
  return clean;
}

TEST(SynthReefTest, SameOptionsGiveIdenticalFrames) {
  SynthOptions o = smallOptions();
  SynthReef a(o), b(o);
  for (int i : {0, 7, 23}) {
    SynthFrame fa = a.frame(i), fb = b.frame(i), fa2 = a.frame(i);
    EXPECT_EQ(cv::norm(fa.bgr, fb.bgr, cv::NORM_INF), 0.0) << "frame " << i;
    EXPECT_EQ(cv::norm(fa.bgr, fa2.bgr, cv::NORM_INF), 0.0) << "frame " << i;
    EXPECT_EQ(cv::norm(fa.mask, fb.mask, cv::NORM_INF), 0.0) << "frame " << i;
    EXPECT_EQ(cv::norm(fa.particleMask, fb.particleMask, cv::NORM_INF), 0.0);
    for (int k = 0; k < 9; ++k) EXPECT_EQ(fa.worldToFrame.val[k], fb.worldToFrame.val[k]);
    EXPECT_EQ(fa.bgr.type(), CV_8UC3);
    EXPECT_EQ(fa.mask.type(), CV_8UC1);
    EXPECT_EQ(fa.bgr.size(), cv::Size(o.width, o.height));
    EXPECT_EQ(fa.mask.size(), cv::Size(o.width, o.height));
  }
}

TEST(SynthReefTest, DifferentSeedsGiveDifferentVideos) {
  SynthOptions o = smallOptions();
  SynthOptions p = o;
  p.seed = 2;
  SynthReef a(o), b(p);
  SynthFrame fa = a.frame(3), fb = b.frame(3);
  cv::Mat diff;
  cv::absdiff(fa.bgr, fb.bgr, diff);
  EXPECT_GT(cv::mean(diff)[0] + cv::mean(diff)[1] + cv::mean(diff)[2], 30.0);
  EXPECT_GT(cv::countNonZero(fa.mask != fb.mask), fa.mask.total() / 5);
}

TEST(SynthReefTest, ShorterVideoIsPrefixOfLongerOne) {
  SynthOptions o = smallOptions();
  SynthOptions longer = o;
  longer.frames = 60;
  SynthReef a(o), b(longer);
  for (int i : {0, 10, 23}) {
    SynthFrame fa = a.frame(i), fb = b.frame(i);
    for (int k = 0; k < 9; ++k) EXPECT_EQ(fa.worldToFrame.val[k], fb.worldToFrame.val[k]);
    cv::Mat diff;
    cv::absdiff(fa.bgr, fb.bgr, diff);
    EXPECT_LT(cv::mean(diff)[0], 0.2) << "frame " << i;
    EXPECT_GT(cv::countNonZero(fa.mask == fb.mask), fa.mask.total() * 999 / 1000) << "frame " << i;
  }
}

TEST(SynthReefTest, FrameIndexIsChecked) {
  SynthReef r(smallOptions());
  EXPECT_THROW(r.frame(-1), Error);
  EXPECT_THROW(r.frame(24), Error);
  EXPECT_THROW(r.worldToFrame(24), Error);
  EXPECT_THROW(r.transfer(0, 24, {1, 1}), Error);
}

TEST_F(SynthVideo, MaskValuesAreClassIds) {
  for (const SynthFrame& f : s_frames) {
    double lo, hi;
    cv::minMaxLoc(f.mask, &lo, &hi);
    EXPECT_GE(lo, 0.0);
    EXPECT_LT(hi, kSynthClassCount);
  }
}

TEST_F(SynthVideo, EveryClassIsSeenInManyFrames) {
  std::array<int, kSynthClassCount> framesWith{};
  for (const SynthFrame& f : s_frames) {
    for (int c = 0; c < kSynthClassCount; ++c)
      if (cv::countNonZero(f.mask == c) > static_cast<int>(f.mask.total() / 50)) ++framesWith[c];
  }
  for (int c = 0; c < kSynthClassCount; ++c) {
    EXPECT_GE(framesWith[c], static_cast<int>(s_frames.size()) / 4)
        << synthClassName(c) << " covers >= 2% of only " << framesWith[c] << " of "
        << s_frames.size() << " frames";
  }
}

// Per class: mean colour and mean gradient magnitude over the masked pixels (no particles).
struct ClassStats {
  std::array<cv::Vec3d, kSynthClassCount> color{};
  std::array<double, kSynthClassCount> gradient{};
  std::array<double, kSynthClassCount> count{};
};

ClassStats classStats(const SynthFrame& f) {
  ClassStats s;
  cv::Mat gray = grayFloat(f.bgr), gx, gy, mag;
  cv::Sobel(gray, gx, CV_32F, 1, 0);
  cv::Sobel(gray, gy, CV_32F, 0, 1);
  cv::magnitude(gx, gy, mag);
  cv::Mat interior(f.mask.size(), CV_8UC1, cv::Scalar(0));
  for (int c = 0; c < kSynthClassCount; ++c) {
    // Erode so that blur across region borders does not mix the classes.
    cv::Mat m = f.mask == c, e;
    cv::erode(m, e, cv::Mat(), cv::Point(-1, -1), 3);
    e.setTo(0, f.particleMask);
    s.count[c] = cv::countNonZero(e);
    if (s.count[c] == 0) continue;
    cv::Scalar mean = cv::mean(f.bgr, e);
    s.color[c] = cv::Vec3d(mean[0], mean[1], mean[2]);
    s.gradient[c] = cv::mean(mag, e)[0];
  }
  return s;
}

TEST_F(SynthVideo, ClassesDifferInColourAndTexture) {
  std::array<cv::Vec3d, kSynthClassCount> color{};
  std::array<double, kSynthClassCount> gradient{}, count{};
  std::vector<ClassStats> perFrame;
  for (const SynthFrame& f : s_frames) {
    perFrame.push_back(classStats(f));
    for (int c = 0; c < kSynthClassCount; ++c) {
      color[c] += perFrame.back().color[c] * perFrame.back().count[c];
      gradient[c] += perFrame.back().gradient[c] * perFrame.back().count[c];
      count[c] += perFrame.back().count[c];
    }
  }
  for (int c = 0; c < kSynthClassCount; ++c) {
    ASSERT_GT(count[c], 0) << synthClassName(c);
    color[c] /= count[c];
    gradient[c] /= count[c];
  }
  for (int c = 0; c < kSynthClassCount; ++c)
    std::cout << "[ info     ] " << synthClassName(c) << ": mean BGR " << color[c]
              << ", mean gradient " << gradient[c] << "\n";
  // Every pair of classes differs clearly in mean colour.
  for (int a = 0; a < kSynthClassCount; ++a) {
    for (int b = a + 1; b < kSynthClassCount; ++b) {
      EXPECT_GT(cv::norm(color[a] - color[b]), 25.0)
          << synthClassName(a) << " vs " << synthClassName(b);
    }
  }
  // Sand and open water are smooth; corals and rubble are strongly textured.
  double smooth = std::max(gradient[0], gradient[5]);
  for (int c : {1, 2, 3, 4})
    EXPECT_GT(gradient[c], 2.5 * smooth) << synthClassName(c) << " is not textured enough";
  EXPECT_LT(gradient[5], gradient[0]) << "open water should be smoother than sand";
  // The statistics of a class are stable from frame to frame.
  for (const ClassStats& s : perFrame) {
    for (int c = 0; c < kSynthClassCount; ++c) {
      if (s.count[c] < 3000) continue;
      EXPECT_LT(cv::norm(s.color[c] - color[c]), 40.0) << synthClassName(c) << " " << s.color[c];
      int nearest = 0;
      for (int k = 1; k < kSynthClassCount; ++k)
        if (cv::norm(s.color[c] - color[k]) < cv::norm(s.color[c] - color[nearest])) nearest = k;
      EXPECT_EQ(nearest, c) << synthClassName(c) << " looks like " << synthClassName(nearest);
    }
  }
}

TEST_F(SynthVideo, OrbFindsKeypointsOnCoralsAndRubbleNotOnSandAndWater) {
  cv::Ptr<cv::ORB> orb = cv::ORB::create(1500);
  std::array<double, kSynthClassCount> points{}, area{};
  for (size_t i = 0; i < s_frames.size(); i += 2) {
    const SynthFrame& f = s_frames[i];
    std::vector<cv::KeyPoint> kps;
    orb->detect(f.bgr, kps);
    // Count only keypoints well inside one region and away from particles.
    cv::Mat clean = interiorMask(f, 8);
    for (const auto& kp : kps) {
      cv::Point p(cvRound(kp.pt.x), cvRound(kp.pt.y));
      if (clean.at<std::uint8_t>(p)) points[f.mask.at<std::uint8_t>(p)] += 1;
    }
    for (int c = 0; c < kSynthClassCount; ++c) {
      cv::Mat m = (f.mask == c) & clean;
      area[c] += cv::countNonZero(m);
    }
  }
  std::array<double, kSynthClassCount> density{};
  for (int c = 0; c < kSynthClassCount; ++c) {
    density[c] = 1e4 * points[c] / std::max(1.0, area[c]);
    std::cout << "[ info     ] ORB keypoints per 10^4 px on " << synthClassName(c) << ": "
              << density[c] << "\n";
  }
  for (int c : {1, 2, 3, 4}) {
    EXPECT_GT(density[c], 4.0 * density[0] + 1.0) << synthClassName(c) << " vs sand";
    EXPECT_GT(density[c], 4.0 * density[5] + 1.0) << synthClassName(c) << " vs open water";
  }
}

// A nearest-centroid classifier on simple colour/texture features of 32x32 patches, trained on
// half of the frames and tested on the other half, must separate the classes.
TEST_F(SynthVideo, ColourTextureFeaturesSeparateClasses) {
  auto features = [](const SynthFrame& f, cv::Point p) {
    cv::Rect box(p.x - 16, p.y - 16, 32, 32);
    cv::Mat patch = f.bgr(box), gray = grayFloat(patch), gx, gy, mag, hsv;
    cv::Sobel(gray, gx, CV_32F, 1, 0);
    cv::Sobel(gray, gy, CV_32F, 0, 1);
    cv::magnitude(gx, gy, mag);
    cv::Scalar mean, sd;
    cv::meanStdDev(patch, mean, sd);
    return cv::Vec<double, 5>(mean[0], mean[1], mean[2], 2.0 * cv::mean(mag)[0],
                              2.0 * (sd[0] + sd[1] + sd[2]) / 3.0);
  };
  std::array<cv::Vec<double, 5>, kSynthClassCount> centroid{};
  std::array<int, kSynthClassCount> n{};
  int tested = 0, correct = 0;
  std::array<std::array<int, kSynthClassCount>, kSynthClassCount> confusion{};
  for (int pass = 0; pass < 2; ++pass) {
    for (size_t i = pass; i < s_frames.size(); i += 2) {
      const SynthFrame& f = s_frames[i];
      for (int y = 20; y < f.mask.rows - 20; y += 24) {
        for (int x = 20; x < f.mask.cols - 20; x += 24) {
          int c;
          if (!cleanBox(f, {x, y}, 16, &c)) continue;
          cv::Vec<double, 5> v = features(f, {x, y});
          if (pass == 0) {
            centroid[c] += v;
            ++n[c];
            continue;
          }
          int best = 0;
          for (int k = 1; k < kSynthClassCount; ++k)
            if (cv::norm(v - centroid[k]) < cv::norm(v - centroid[best])) best = k;
          ++tested;
          correct += best == c;
          ++confusion[c][best];
        }
      }
    }
    if (pass == 0) {
      for (int c = 0; c < kSynthClassCount; ++c) {
        ASSERT_GT(n[c], 5) << synthClassName(c);
        centroid[c] *= 1.0 / n[c];
      }
    }
  }
  std::ostringstream table;
  for (int c = 0; c < kSynthClassCount; ++c) {
    table << synthClassName(c) << ":";
    for (int k = 0; k < kSynthClassCount; ++k) table << ' ' << confusion[c][k];
    table << '\n';
  }
  ASSERT_GT(tested, 200);
  EXPECT_GT(static_cast<double>(correct) / tested, 0.9)
      << correct << " of " << tested << "; confusion (row = truth):\n" << table.str();
}

TEST_F(SynthVideo, TransferKeepsClassAndAppearance) {
  const SynthReef& r = *s_reef;
  int checked = 0, textured = 0, similar = 0;
  std::vector<double> scores;
  for (int k : {0, 20, 40, 60, 80}) {
    SynthFrame a = r.frame(k), b = r.frame(k + 1);
    cv::Mat ga = grayFloat(a.bgr), gb = grayFloat(b.bgr);
    for (int y = 30; y < a.mask.rows - 30; y += 20) {
      for (int x = 30; x < a.mask.cols - 30; x += 20) {
        int c;
        if (!cleanBox(a, {x, y}, 3, &c)) continue;
        cv::Point2d p(x, y);
        cv::Point2d q = r.transfer(k, k + 1, p);
        cv::Point qi(cvRound(q.x), cvRound(q.y));
        if (qi.x < 30 || qi.y < 30 || qi.x >= b.mask.cols - 30 || qi.y >= b.mask.rows - 30)
          continue;
        cv::Point2d back = r.transfer(k + 1, k, q);
        EXPECT_NEAR(back.x, p.x, 1e-6);
        EXPECT_NEAR(back.y, p.y, 1e-6);
        // The same seabed point carries the same class in both masks and in the world.
        ++checked;
        EXPECT_EQ(b.mask.at<std::uint8_t>(qi), c) << "frame " << k << " at " << p;
        EXPECT_EQ(static_cast<int>(r.worldClass(r.frameToWorld(k, p))), c);
        // ... and looks the same (textured windows without particles).
        if (!cleanBox(a, {x, y}, 20, nullptr) || !cleanBox(b, qi, 20, nullptr)) continue;
        cv::Mat wa, wb;
        cv::getRectSubPix(ga, {32, 32}, cv::Point2f(p), wa);
        cv::getRectSubPix(gb, {32, 32}, cv::Point2f(q), wb);
        cv::Scalar m, sd;
        cv::meanStdDev(wa, m, sd);
        if (sd[0] < 6.0) continue;
        ++textured;
        double s = ncc(wa, wb);
        scores.push_back(s);
        similar += s > 0.6;
      }
    }
  }
  ASSERT_GT(checked, 300);
  ASSERT_GT(textured, 100);
  EXPECT_GE(similar, textured * 95 / 100) << similar << " of " << textured;
  std::sort(scores.begin(), scores.end());
  EXPECT_GT(scores[scores.size() / 2], 0.85);
}

TEST_F(SynthVideo, CameraMovesSmoothlyAtTheRequestedSpeed) {
  const SynthReef& r = *s_reef;
  const SynthOptions& o = r.options();
  const cv::Point2d centre(0.5 * (o.width - 1), 0.5 * (o.height - 1));
  std::vector<cv::Point2d> c;
  double minScale = 1e9, maxScale = 0, minAngle = 1e9, maxAngle = -1e9, maxTilt = 0;
  for (int k = 0; k < o.frames; ++k) {
    c.push_back(r.frameToWorld(k, centre));
    cv::Matx33d h = r.worldToFrame(k);
    double scale = std::sqrt(std::abs(h(0, 0) * h(1, 1) - h(0, 1) * h(1, 0)));
    minScale = std::min(minScale, scale);
    maxScale = std::max(maxScale, scale);
    double angle = std::atan2(h(1, 0), h(0, 0));
    minAngle = std::min(minAngle, angle);
    maxAngle = std::max(maxAngle, angle);
    maxTilt = std::max(maxTilt, std::abs(h(2, 0)) + std::abs(h(2, 1)));
  }
  double path = 0;
  for (size_t k = 1; k < c.size(); ++k) {
    double step = cv::norm(c[k] - c[k - 1]);
    path += step;
    EXPECT_LT(step, 2.0 * o.speed);
    if (k + 1 < c.size()) {
      EXPECT_LT(cv::norm(c[k + 1] - 2 * c[k] + c[k - 1]), 0.3 * o.speed);
    }
  }
  double mean = path / (c.size() - 1);
  EXPECT_GT(mean, 0.75 * o.speed);
  EXPECT_LT(mean, 1.25 * o.speed);
  EXPECT_GT(maxScale / minScale, 1.05) << "no zoom";
  EXPECT_GT(maxAngle - minAngle, 0.1) << "no rotation";
  EXPECT_GT(maxTilt, 1e-5) << "no tilt";
}

TEST(SynthReefTest, EffectsFollowTheOptions) {
  SynthOptions o = smallOptions();
  o.particles = false;
  SynthFrame plain = SynthReef(o).frame(4);
  EXPECT_EQ(cv::countNonZero(plain.particleMask), 0);
  o.particles = true;
  SynthFrame withParticles = SynthReef(o).frame(4);
  EXPECT_GT(cv::countNonZero(withParticles.particleMask), 50);
  EXPECT_EQ(cv::norm(plain.mask, withParticles.mask, cv::NORM_INF), 0.0) << "particles in the mask";

  o.particles = false;
  o.turbidity = 0.0;
  SynthFrame clear = SynthReef(o).frame(4);
  o.turbidity = 0.9;
  SynthFrame murky = SynthReef(o).frame(4);
  cv::Scalar m, clearSd, murkySd;
  cv::meanStdDev(grayFloat(clear.bgr), m, clearSd);
  cv::meanStdDev(grayFloat(murky.bgr), m, murkySd);
  EXPECT_LT(murkySd[0], 0.6 * clearSd[0]) << "turbidity should wash out the contrast";
}

class RecordingContext : public JobContext {
 public:
  void report(std::int64_t done, std::int64_t total, const std::string& text) override {
    reports.push_back({done, total});
    texts.push_back(text);
    if (cancelAt > 0 && done == cancelAt) cancel();
  }
  std::vector<std::pair<std::int64_t, std::int64_t>> reports;
  std::vector<std::string> texts;
  std::int64_t cancelAt = 0;
};

std::vector<std::vector<std::string>> readCsv(const fs::path& path) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(readFile(path.string()));
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream ls(line);
    std::string cell;
    while (std::getline(ls, cell, ',')) cells.push_back(cell);
    rows.push_back(cells);
  }
  return rows;
}

TEST(SynthDatasetTest, RoundTrip) {
  TempDir tmp;
  SynthOptions o = smallOptions();
  o.frames = 12;
  RecordingContext ctx;
  const fs::path dir = tmp.path() / "nested" / "set";
  writeSynthDataset(o, dir.string(), ctx);

  ASSERT_EQ(ctx.reports.size(), 12u);
  for (int i = 0; i < 12; ++i) {
    EXPECT_EQ(ctx.reports[i].first, i + 1);
    EXPECT_EQ(ctx.reports[i].second, 12);
    EXPECT_EQ(ctx.texts[i], "rendering");
  }

  SynthReef reef(o);
  cv::VideoCapture cap((dir / "reef.avi").string());
  ASSERT_TRUE(cap.isOpened());
  int count = 0;
  cv::Mat img;
  while (cap.read(img)) {
    ASSERT_EQ(img.size(), cv::Size(o.width, o.height));
    if (count == 5) {
      SynthFrame f = reef.frame(5);
      EXPECT_GT(cv::PSNR(img, f.bgr), 28.0) << "decoded frame does not match the render";
    }
    ++count;
  }
  EXPECT_EQ(count, 12);

  int masks = 0;
  for (const auto& e : fs::directory_iterator(dir / "masks")) masks += e.is_regular_file();
  EXPECT_EQ(masks, 12);
  for (int i : {0, 11}) {
    char name[32];
    std::snprintf(name, sizeof name, "%06d.png", i);
    cv::Mat m = cv::imread((dir / "masks" / name).string(), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(m.type(), CV_8UC1);
    EXPECT_EQ(cv::norm(m, reef.frame(i).mask, cv::NORM_INF), 0.0) << name;
  }

  auto camera = readCsv(dir / "camera.csv");
  ASSERT_EQ(camera.size(), 13u);
  EXPECT_EQ(camera[0].size(), 10u);
  EXPECT_EQ(camera[0][0], "frame");
  EXPECT_EQ(camera[0][9], "h22");
  for (int i = 0; i < 12; ++i) {
    ASSERT_EQ(camera[i + 1].size(), 10u);
    EXPECT_EQ(std::stoi(camera[i + 1][0]), i);
    cv::Matx33d h = reef.worldToFrame(i);
    for (int k = 0; k < 9; ++k) EXPECT_EQ(std::stod(camera[i + 1][k + 1]), h.val[k]);
  }

  auto classes = readCsv(dir / "classes.csv");
  ASSERT_EQ(classes.size(), 1u + kSynthClassCount);
  EXPECT_EQ(classes[0], (std::vector<std::string>{"id", "name", "b", "g", "r"}));
  for (int c = 0; c < kSynthClassCount; ++c) {
    ASSERT_EQ(classes[c + 1].size(), 5u);
    EXPECT_EQ(classes[c + 1][0], std::to_string(c));
    EXPECT_EQ(classes[c + 1][1], synthClassName(c));
    EXPECT_EQ(std::stoi(classes[c + 1][2]), static_cast<int>(synthClassColor(c)[0]));
  }

  std::string json = readFile((dir / "options.json").string());
  EXPECT_NE(json.find("\"frames\": 12"), std::string::npos) << json;
  EXPECT_NE(json.find("\"width\": 320"), std::string::npos) << json;
  EXPECT_NE(json.find("\"seed\": 1"), std::string::npos) << json;
  EXPECT_NE(json.find("\"blur\": 0.6,"), std::string::npos) << json;
  EXPECT_NE(json.find("\"open_water\""), std::string::npos) << json;
}

TEST(SynthDatasetTest, RewritingWithFewerFramesDropsStaleMasks) {
  TempDir tmp;
  SynthOptions o = smallOptions();
  o.frames = 6;
  SilentJobContext ctx;
  writeSynthDataset(o, tmp.path().string(), ctx);
  o.frames = 3;
  writeSynthDataset(o, tmp.path().string(), ctx);
  int masks = 0;
  for (const auto& e : fs::directory_iterator(tmp.path() / "masks")) masks += e.is_regular_file();
  EXPECT_EQ(masks, 3);
}

TEST(SynthDatasetTest, CancelRemovesPartialOutput) {
  TempDir tmp;
  SynthOptions o = smallOptions();
  o.frames = 10;
  {
    RecordingContext ctx;
    ctx.cancelAt = 4;
    const fs::path dir = tmp.path() / "fresh";
    EXPECT_THROW(writeSynthDataset(o, dir.string(), ctx), Cancelled);
    EXPECT_EQ(ctx.reports.size(), 4u);
    EXPECT_FALSE(fs::exists(dir)) << "a folder the call created must be removed";
    EXPECT_TRUE(fs::exists(tmp.path()));
  }
  {
    // In a folder that existed, only what the call wrote goes.
    const fs::path dir = tmp.path() / "existing";
    fs::create_directories(dir);
    std::ofstream(dir / "keep.txt") << "mine";
    RecordingContext ctx;
    ctx.cancelAt = 2;
    EXPECT_THROW(writeSynthDataset(o, dir.string(), ctx), Cancelled);
    std::vector<std::string> left;
    for (const auto& e : fs::directory_iterator(dir)) left.push_back(e.path().filename().string());
    EXPECT_EQ(left, std::vector<std::string>{"keep.txt"});
  }
  {
    // Cancelled before the first frame.
    RecordingContext ctx;
    ctx.cancel();
    const fs::path dir = tmp.path() / "early";
    EXPECT_THROW(writeSynthDataset(o, dir.string(), ctx), Cancelled);
    EXPECT_FALSE(fs::exists(dir));
  }
}

TEST(SynthDatasetTest, UnwritableFolderNamesThePath) {
  TempDir tmp;
  fs::create_directories(tmp.path());
  const fs::path file = tmp.path() / "a_file";
  std::ofstream(file) << "x";
  SilentJobContext ctx;
  const std::string dir = (file / "set").string();
  try {
    writeSynthDataset(smallOptions(), dir, ctx);
    FAIL() << "expected reef::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(dir), std::string::npos) << e.what();
  }
  try {
    writeSynthDataset(smallOptions(), file.string(), ctx);
    FAIL() << "expected reef::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(file.string()), std::string::npos) << e.what();
  }
}

TEST(SynthOptionsTest, CheckNamesTheBadField) {
  EXPECT_NO_THROW(SynthOptions().check());
  struct Case {
    const char* field;
    void (*edit)(SynthOptions&);
  };
  const Case cases[] = {
      {"frames", [](SynthOptions& o) { o.frames = 1; }},
      {"frames", [](SynthOptions& o) { o.frames = -5; }},
      {"width", [](SynthOptions& o) { o.width = 127; }},
      {"width", [](SynthOptions& o) { o.width = 5000; }},
      {"height", [](SynthOptions& o) { o.height = 64; }},
      {"height", [](SynthOptions& o) { o.height = 4097; }},
      {"fps", [](SynthOptions& o) { o.fps = 0.0; }},
      {"fps", [](SynthOptions& o) { o.fps = 241.0; }},
      {"fps", [](SynthOptions& o) { o.fps = std::nan(""); }},
      {"speed", [](SynthOptions& o) { o.speed = -1.0; }},
      {"speed", [](SynthOptions& o) { o.speed = INFINITY; }},
      {"turbidity", [](SynthOptions& o) { o.turbidity = 1.5; }},
      {"turbidity", [](SynthOptions& o) { o.turbidity = -0.1; }},
      {"blur", [](SynthOptions& o) { o.blur = -0.5; }},
      {"blur", [](SynthOptions& o) { o.blur = 100.0; }},
  };
  for (const Case& c : cases) {
    SynthOptions o;
    c.edit(o);
    try {
      o.check();
      ADD_FAILURE() << c.field << ": bad value accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(c.field), std::string::npos) << e.what();
    }
    EXPECT_THROW(SynthReef{o}, Error) << c.field;
    SilentJobContext ctx;
    EXPECT_THROW(writeSynthDataset(o, "/nonexistent/never", ctx), Error) << c.field;
  }
  SynthOptions edge;
  edge.frames = 2;
  edge.width = edge.height = 128;
  edge.fps = 240.0;
  edge.speed = 0.0;
  edge.turbidity = 1.0;
  edge.blur = 0.0;
  EXPECT_NO_THROW(edge.check());
}

TEST(SynthClassesTest, NamesAndColours) {
  const char* expected[] = {"sand",        "branching_coral", "brain_coral",
                            "table_coral", "rubble",          "open_water"};
  for (int c = 0; c < kSynthClassCount; ++c) {
    EXPECT_STREQ(synthClassName(c), expected[c]);
    for (int d = c + 1; d < kSynthClassCount; ++d)
      EXPECT_GT(cv::norm(synthClassColor(c) - synthClassColor(d)), 60.0);
  }
  EXPECT_EQ(static_cast<int>(SynthClass::OpenWater), 5);
  EXPECT_THROW(synthClassName(6), Error);
  EXPECT_THROW(synthClassName(-1), Error);
  EXPECT_THROW(synthClassColor(kSynthClassCount), Error);
}

}  // namespace
}  // namespace reef
