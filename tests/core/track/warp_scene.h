#pragma once
// Test scene for the tracker: a random texture canvas seen through a moving camera (a homography
// per frame: translation, rotation, zoom), optionally with a flat "sand" region and an independently
// moving textured sprite ("fish"). The true motion of every pixel is known, so the tests can check
// where tracked patches must be. Written as lossless PNGs into a folder for FrameSource.

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <random>
#include <string>
#include <vector>

namespace reef::test {

struct WarpSceneOptions {
  int frames = 30;
  cv::Size frameSize{480, 360};
  double speedX = 4.0, speedY = 2.0;  // canvas px per frame
  double rotationDeg = 0.4;           // per frame
  double zoomPerFrame = 0.003;        // relative scale change per frame
  bool flatLeft = false;              // the left part of the canvas is flat (texture-less)
  bool sprite = false;                // an independently moving textured disk
  unsigned seed = 3;
};

class WarpScene {
 public:
  explicit WarpScene(const WarpSceneOptions& o) : m_o(o) {
    std::mt19937 rng(o.seed);
    const int cw = o.frameSize.width * 3, ch = o.frameSize.height * 3;
    m_canvas = texture(cv::Size(cw, ch), rng, 2500);
    m_flatMask = cv::Mat::zeros(ch, cw, CV_8UC1);
    if (o.flatLeft) {
      // Everything left of this line is smooth sand (gentle gradient plus faint noise: no corners).
      const int x1 = cw / 2 - o.frameSize.width / 6;
      cv::Mat sand(ch, x1, CV_8UC3);
      for (int y = 0; y < ch; ++y)
        for (int x = 0; x < x1; ++x)
          sand.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uchar>(120 + 20 * std::sin(x * 0.01)), 170,
                                               static_cast<uchar>(190 + 10 * std::cos(y * 0.013)));
      cv::Mat noise(sand.size(), CV_8UC3);
      cv::randn(noise, cv::Scalar::all(0), cv::Scalar::all(2));
      sand += noise;
      sand.copyTo(m_canvas(cv::Rect(0, 0, x1, ch)));
      m_flatMask(cv::Rect(0, 0, x1, ch)).setTo(255);
    }
    m_spriteTexture = texture(cv::Size(2 * kSpriteRadius, 2 * kSpriteRadius), rng, 2500);
    m_start = cv::Point2d(cw / 2.0, ch / 2.0);
  }

  static constexpr int kSpriteRadius = 45;

  int frames() const { return m_o.frames; }
  cv::Size frameSize() const { return m_o.frameSize; }

  // Canvas -> frame i.
  cv::Matx33d canvasToFrame(int i) const {
    const cv::Point2d c = m_start + cv::Point2d(m_o.speedX * i, m_o.speedY * i);
    const double a = m_o.rotationDeg * i * CV_PI / 180.0;
    const double s = 1.0 + m_o.zoomPerFrame * i;
    const cv::Matx33d toOrigin(1, 0, -c.x, 0, 1, -c.y, 0, 0, 1);
    const cv::Matx33d rs(s * std::cos(a), -s * std::sin(a), 0, s * std::sin(a), s * std::cos(a), 0, 0, 0, 1);
    const cv::Matx33d toFrame(1, 0, m_o.frameSize.width / 2.0, 0, 1, m_o.frameSize.height / 2.0, 0, 0, 1);
    return toFrame * rs * toOrigin;
  }

  // Where the seabed point at pixel p of frame `from` appears in frame `to`.
  cv::Point2d transfer(int from, int to, cv::Point2d p) const {
    const cv::Matx33d h = canvasToFrame(to) * canvasToFrame(from).inv();
    const cv::Vec3d q = h * cv::Vec3d(p.x, p.y, 1.0);
    return cv::Point2d(q[0] / q[2], q[1] / q[2]);
  }

  // Sprite centre in frame i: integer translation of 7 px per frame to the right, while the seabed
  // drifts left (about -speedX px per frame), so its motion differs from the seabed's by ~11 px.
  cv::Point spriteCentre(int i) const { return cv::Point(kSpriteRadius + 10 + 7 * i, m_o.frameSize.height / 2); }

  bool onSprite(int i, cv::Point2d p, double margin = 0.0) const {
    if (!m_o.sprite) return false;
    const cv::Point c = spriteCentre(i);
    return std::hypot(p.x - c.x, p.y - c.y) < kSpriteRadius + margin;
  }

  cv::Mat frame(int i) const {
    cv::Mat out;
    cv::warpPerspective(m_canvas, out, cv::Mat(canvasToFrame(i)), m_o.frameSize, cv::INTER_LINEAR,
                        cv::BORDER_REFLECT);
    if (m_o.sprite) {
      const cv::Point c = spriteCentre(i);
      cv::Mat mask = cv::Mat::zeros(m_spriteTexture.size(), CV_8UC1);
      cv::circle(mask, cv::Point(kSpriteRadius, kSpriteRadius), kSpriteRadius, cv::Scalar(255), -1);
      const cv::Rect dst(c.x - kSpriteRadius, c.y - kSpriteRadius, 2 * kSpriteRadius, 2 * kSpriteRadius);
      const cv::Rect clipped = dst & cv::Rect(0, 0, out.cols, out.rows);
      if (clipped.area() > 0) {
        const cv::Rect src(clipped.x - dst.x, clipped.y - dst.y, clipped.width, clipped.height);
        m_spriteTexture(src).copyTo(out(clipped), mask(src));
      }
    }
    return out;
  }

  // 255 where frame i shows the flat region.
  cv::Mat flatMask(int i) const {
    cv::Mat out;
    cv::warpPerspective(m_flatMask, out, cv::Mat(canvasToFrame(i)), m_o.frameSize, cv::INTER_NEAREST,
                        cv::BORDER_REFLECT);
    return out;
  }

  // Writes frame_0.png ... into `dir` (which must exist).
  void writeFolder(const std::string& dir) const {
    for (int i = 0; i < m_o.frames; ++i) cv::imwrite(dir + "/frame_" + std::to_string(i) + ".png", frame(i));
  }

 private:
  static cv::Mat texture(cv::Size size, std::mt19937& rng, int shapes) {
    cv::Mat t(size, CV_8UC3, cv::Scalar(90, 110, 100));
    std::uniform_int_distribution<int> px(0, size.width - 1), py(0, size.height - 1), col(0, 255);
    std::uniform_int_distribution<int> rad(3, 28), kind(0, 2);
    const int count = static_cast<int>(static_cast<long long>(shapes) * size.area() / (1440LL * 1080LL));
    for (int k = 0; k < std::max(count, 1); ++k) {
      const cv::Point p(px(rng), py(rng));
      const cv::Scalar c(col(rng), col(rng), col(rng));
      const int r = rad(rng);
      switch (kind(rng)) {
        case 0: cv::circle(t, p, r, c, -1, cv::LINE_AA); break;
        case 1: cv::rectangle(t, cv::Rect(p.x, p.y, r * 2, r), c, -1); break;
        default: cv::line(t, p, p + cv::Point(r * 2, r - 10), c, 2 + r / 8, cv::LINE_AA); break;
      }
    }
    cv::GaussianBlur(t, t, cv::Size(3, 3), 0.8);
    return t;
  }

  WarpSceneOptions m_o;
  cv::Mat m_canvas, m_flatMask, m_spriteTexture;
  cv::Point2d m_start;
};

}  // namespace reef::test
