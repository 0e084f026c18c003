#include "core/synth/synth.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

#include "core/synth/synth_world.h"
#include "core/util/error.h"

namespace reef {

using synth_detail::hash2;
using synth_detail::mix64;
using synth_detail::SplitMix;
using synth_detail::unit;

namespace {

constexpr double kTwoPi = 6.283185307179586;
constexpr double kPullRadius = 1400.0;  // the camera path turns back beyond this world radius
constexpr int kWorldMargin = 24;        // world px kept around every frame's footprint
const cv::Vec3f kWaterColor(160.f, 132.f, 70.f);  // haze colour (BGR)
const cv::Vec3f kChannelGain(1.0f, 0.98f, 0.94f);  // red is absorbed first under water

const char* const kNames[kSynthClassCount] = {"sand",       "branching_coral", "brain_coral",
                                              "table_coral", "rubble",          "open_water"};
const cv::Scalar kColors[kSynthClassCount] = {
    {120, 220, 245}, {200, 60, 220}, {30, 140, 255}, {60, 200, 60}, {150, 150, 150}, {200, 110, 20}};

struct Wave {
  double amp = 0, period = 1, phase = 0;
  double at(double t) const { return amp * std::sin(kTwoPi * t / period + phase); }
};

Wave makeWave(SplitMix& rng, double amp, double pLo, double pHi) {
  Wave w;
  w.amp = amp;
  w.period = rng.uniform(pLo, pHi);
  w.phase = rng.uniform(0.0, kTwoPi);
  return w;
}

cv::Point2d apply(const cv::Matx33d& h, cv::Point2d p) {
  cv::Vec3d v = h * cv::Vec3d(p.x, p.y, 1.0);
  return {v[0] / v[2], v[1] / v[2]};
}

// Camera motion parameters, all derived from the seed.
struct CameraPath {
  double heading0, yaw0;
  Wave heading1, heading2, speed, yaw1, yaw2, zoom1, zoom2, tiltX, tiltY;
  Wave gain1, gain2;
  Wave caustic[3];
  double causticKx[3], causticKy[3];

  explicit CameraPath(std::uint64_t seed) {
    SplitMix rng(hash2(seed, 1000, 0, 0));
    heading0 = rng.uniform(0.0, kTwoPi);
    heading1 = makeWave(rng, rng.uniform(0.5, 0.9), 140, 260);
    heading2 = makeWave(rng, rng.uniform(0.2, 0.4), 50, 90);
    speed = makeWave(rng, 0.25, 60, 120);
    yaw0 = rng.uniform(0.0, kTwoPi);
    yaw1 = makeWave(rng, 0.35, 120, 220);
    yaw2 = makeWave(rng, 0.1, 40, 70);
    zoom1 = makeWave(rng, 0.14, 150, 260);
    zoom2 = makeWave(rng, 0.06, 45, 80);
    tiltX = makeWave(rng, rng.uniform(0.05, 0.1), 90, 170);
    tiltY = makeWave(rng, rng.uniform(0.05, 0.1), 90, 170);
    gain1 = makeWave(rng, 0.06, 15, 30);
    gain2 = makeWave(rng, 0.03, 5, 9);
    for (int k = 0; k < 3; ++k) {
      caustic[k] = makeWave(rng, 1.0, 20, 40);  // period in frames
      double lambda = rng.uniform(90.0, 160.0), dir = rng.uniform(0.0, kTwoPi);
      causticKx[k] = kTwoPi / lambda * std::cos(dir);
      causticKy[k] = kTwoPi / lambda * std::sin(dir);
    }
  }
};

}  // namespace

const char* synthClassName(int id) {
  REEF_CHECK(id >= 0 && id < kSynthClassCount, "synth: no class with id ", id);
  return kNames[id];
}

cv::Scalar synthClassColor(int id) {
  REEF_CHECK(id >= 0 && id < kSynthClassCount, "synth: no class with id ", id);
  return kColors[id];
}

const OptionTable<SynthOptions>& SynthOptions::table() {
  using O = SynthOptions;
  static const OptionTable<O> t =
      OptionTable<O>()
          .uint64("seed", &O::seed, "random seed; the same seed gives the same video")
          .metavar("S")
          .integer("frames", &O::frames, "number of frames", 2, 100000)
          .integer("width", &O::width, "frame width in pixels", 128, 4096)
          .cliFlag("")  // the CLI's --size WxH
          .integer("height", &O::height, "frame height in pixels", 128, 4096)
          .cliFlag("")
          .real("fps", &O::fps, "frame rate of the video", 0, 240, true, false)
          .metavar("F")
          .real("speed", &O::speed, "mean camera translation in world px per frame", 0, 100, false, false)
          .flag("particles", &O::particles, "suspended particles (not part of the masks)")
          .cliFlag("")
          .flag("flicker", &O::flicker, "caustic / exposure flicker")
          .cliFlag("")
          .real("turbidity", &O::turbidity, "haze: 0 = clear water, 1 = opaque", 0, 1, false, false)
          .real("blur", &O::blur, "Gaussian blur sigma in px (0 = none)", 0, 20, false, false);
  return t;
}

void SynthOptions::check() const { table().check(*this); }

Json SynthOptions::toJson() const { return table().toJson(*this); }

SynthReef::SynthReef(const SynthOptions& options) : m_options(options) {
  m_options.check();
  const int n = m_options.frames;
  const double cx = 0.5 * (m_options.width - 1), cy = 0.5 * (m_options.height - 1);
  const double halfDiag = 0.5 * std::hypot(m_options.width, m_options.height);
  CameraPath path(m_options.seed);

  m_worldToFrame.resize(n);
  m_tilt.resize(n);
  m_zoom.resize(n);
  cv::Point2d c(0.0, 0.0);  // world point under the frame centre
  for (int k = 0; k < n; ++k) {
    double t = k;
    double yaw = path.yaw0 + path.yaw1.at(t) + path.yaw2.at(t);
    double zoom = std::exp(path.zoom1.at(t) + path.zoom2.at(t));
    double a = path.tiltX.at(t) / halfDiag, b = path.tiltY.at(t) / halfDiag;
    double co = std::cos(yaw), si = std::sin(yaw);
    cv::Matx33d toCentre(1, 0, -c.x, 0, 1, -c.y, 0, 0, 1);
    cv::Matx33d rotZoom(zoom * co, zoom * si, 0, -zoom * si, zoom * co, 0, 0, 0, 1);
    cv::Matx33d tilt(1, 0, 0, 0, 1, 0, a, b, 1);
    cv::Matx33d toPixel(1, 0, cx, 0, 1, cy, 0, 0, 1);
    m_worldToFrame[k] = toPixel * tilt * rotZoom * toCentre;
    m_tilt[k] = cv::Vec2d(a, b);
    m_zoom[k] = zoom;

    // Advance the centre by one frame (midpoint rule): smooth heading, speed around options.speed,
    // turning back toward the origin beyond kPullRadius so the world stays bounded.
    double tm = t + 0.5;
    double heading = path.heading0 + path.heading1.at(tm) + path.heading2.at(tm);
    cv::Point2d dir(std::cos(heading), std::sin(heading));
    double r = cv::norm(c);
    if (r > kPullRadius) {
      double beta = std::min(1.0, (r - kPullRadius) / 200.0);
      dir = (1.0 - beta) * dir - beta * (c / r);
      double len = cv::norm(dir);
      dir = len > 1e-9 ? dir / len : -c / r;
    }
    c += m_options.speed * (1.0 + path.speed.at(tm)) * dir;
  }

  // The world: the union of all footprints plus a margin.
  double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18;
  const double w = m_options.width, h = m_options.height;
  const cv::Point2d corners[4] = {{-1, -1}, {w, -1}, {w, h}, {-1, h}};
  for (int k = 0; k < n; ++k) {
    cv::Matx33d inv = m_worldToFrame[k].inv();
    for (const auto& p : corners) {
      cv::Point2d q = apply(inv, p);
      x0 = std::min(x0, q.x);
      y0 = std::min(y0, q.y);
      x1 = std::max(x1, q.x);
      y1 = std::max(y1, q.y);
    }
  }
  cv::Point origin(static_cast<int>(std::floor(x0)) - kWorldMargin,
                   static_cast<int>(std::floor(y0)) - kWorldMargin);
  cv::Size size(static_cast<int>(std::ceil(x1)) + kWorldMargin - origin.x + 1,
                static_cast<int>(std::ceil(y1)) + kWorldMargin - origin.y + 1);
  m_worldOrigin = cv::Point2d(origin.x, origin.y);
  synth_detail::renderWorld(m_options.seed, origin, size, m_worldClass, m_worldTexture);

  // Suspended particles: drifting specks in frame coordinates.
  if (m_options.particles) {
    SplitMix rng(hash2(m_options.seed, 2000, 0, 0));
    int count = std::max(8, m_options.width * m_options.height / 2600);
    m_particles.reserve(count);
    for (int i = 0; i < count; ++i) {
      Particle p;
      p.x0 = rng.uniform();
      p.y0 = rng.uniform();
      p.vx = rng.uniform(-0.9, 0.9);
      p.vy = rng.uniform(-0.6, 0.9);
      p.wobbleAmp = rng.uniform(1.0, 4.0);
      p.wobblePeriod = rng.uniform(25.0, 70.0);
      p.wobblePhase = rng.uniform(0.0, kTwoPi);
      p.radius = rng.uniform(0.7, 2.6);
      p.alpha = rng.uniform(0.3, 0.75);
      m_particles.push_back(p);
    }
  }
}

void SynthReef::checkIndex(int index, const char* what) const {
  REEF_CHECK(index >= 0 && index < m_options.frames, "synth: ", what, " index ", index,
             " out of range [0, ", m_options.frames, ")");
}

cv::Matx33d SynthReef::worldToFrame(int index) const {
  checkIndex(index, "frame");
  return m_worldToFrame[index];
}

cv::Point2d SynthReef::frameToWorld(int index, cv::Point2d p) const {
  return apply(worldToFrame(index).inv(), p);
}

cv::Point2d SynthReef::transfer(int from, int to, cv::Point2d p) const {
  checkIndex(from, "transfer source");
  checkIndex(to, "transfer target");
  if (from == to) return p;
  return apply(m_worldToFrame[to] * m_worldToFrame[from].inv(), p);
}

SynthClass SynthReef::worldClass(cv::Point2d world) const {
  return static_cast<SynthClass>(synth_detail::classAt(m_options.seed, world.x, world.y));
}

SynthFrame SynthReef::frame(int index) const {
  checkIndex(index, "frame");
  const int w = m_options.width, h = m_options.height;
  SynthFrame out;
  out.worldToFrame = m_worldToFrame[index];
  // Texture pixel (x, y) is the world point origin + (x, y).
  cv::Matx33d texToFrame =
      out.worldToFrame * cv::Matx33d(1, 0, m_worldOrigin.x, 0, 1, m_worldOrigin.y, 0, 0, 1);
  cv::Mat scene;
  cv::warpPerspective(m_worldTexture, scene, texToFrame, cv::Size(w, h), cv::INTER_LINEAR,
                      cv::BORDER_REFLECT);
  cv::warpPerspective(m_worldClass, out.mask, texToFrame, cv::Size(w, h), cv::INTER_NEAREST,
                      cv::BORDER_REFLECT);
  if (m_options.blur > 0.05) cv::GaussianBlur(scene, scene, cv::Size(0, 0), m_options.blur);

  // Smooth per-pixel light factor and haze on a coarse grid, upsampled.
  CameraPath path(m_options.seed);
  const double t = index;
  const int lw = (w + 7) / 8, lh = (h + 7) / 8;
  cv::Mat lowLight(lh, lw, CV_32F), lowHaze(lh, lw, CV_32F);
  const double cx = 0.5 * (w - 1), cy = 0.5 * (h - 1);
  const double r2max = cx * cx + cy * cy;
  const double gain = m_options.flicker ? 1.0 + path.gain1.at(t) + path.gain2.at(t) : 1.0;
  const cv::Vec2d tilt = m_tilt[index];
  const double altitude = 1.0 / std::sqrt(m_zoom[index]);
  for (int j = 0; j < lh; ++j) {
    double v = (j + 0.5) * h / lh - 0.5;
    for (int i = 0; i < lw; ++i) {
      double u = (i + 0.5) * w / lw - 0.5;
      double du = u - cx, dv = v - cy;
      double light = gain * (1.0 - 0.15 * (du * du + dv * dv) / r2max);
      if (m_options.flicker) {
        double c = 0.0;
        for (int k = 0; k < 3; ++k)
          c += std::sin(path.causticKx[k] * u + path.causticKy[k] * v +
                        kTwoPi * t / path.caustic[k].period + path.caustic[k].phase);
        light *= 1.0 + 0.035 * c + 0.03 * std::max(0.0, c - 1.0);
      }
      // Farther parts of a tilted view (a larger perspective divisor) get more haze.
      double depth = 1.0 / std::max(0.5, 1.0 - tilt[0] * du - tilt[1] * dv);
      double haze = m_options.turbidity * altitude * (0.6 + 2.5 * (depth - 1.0));
      lowLight.at<float>(j, i) = static_cast<float>(light);
      lowHaze.at<float>(j, i) = static_cast<float>(std::min(0.97, std::max(0.0, haze)));
    }
  }
  cv::Mat light, haze;
  cv::resize(lowLight, light, cv::Size(w, h), 0, 0, cv::INTER_LINEAR);
  cv::resize(lowHaze, haze, cv::Size(w, h), 0, 0, cv::INTER_LINEAR);

  // Light, absorption, haze and sensor noise (about 1.5 grey levels).
  const std::uint64_t noiseSeed = hash2(m_options.seed, 3000, index, 0);
  out.bgr.create(h, w, CV_8UC3);
  cv::parallel_for_(cv::Range(0, h), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      const auto* s = scene.ptr<cv::Vec3b>(y);
      const auto* l = light.ptr<float>(y);
      const auto* hz = haze.ptr<float>(y);
      auto* d = out.bgr.ptr<cv::Vec3b>(y);
      for (int x = 0; x < w; ++x) {
        std::uint64_t bits = mix64(noiseSeed + static_cast<std::uint64_t>(y) * 65536u + x);
        for (int ch = 0; ch < 3; ++ch) {
          float u1 = static_cast<float>(bits & 1023u) * (1.f / 1023.f);
          float u2 = static_cast<float>((bits >> 10) & 1023u) * (1.f / 1023.f);
          bits >>= 20;
          float noise = (u1 + u2 - 1.f) * 3.6f;
          float v = s[x][ch] * l[x] * kChannelGain[ch];
          v = v * (1.f - hz[x]) + kWaterColor[ch] * hz[x] + noise;
          d[x][ch] = cv::saturate_cast<std::uint8_t>(v);
        }
      }
    }
  });

  out.particleMask = cv::Mat::zeros(h, w, CV_8UC1);
  if (m_options.particles) drawParticles(index, out.bgr, out.particleMask);
  return out;
}

void SynthReef::drawParticles(int index, cv::Mat& bgr, cv::Mat& particleMask) const {
  const int w = bgr.cols, h = bgr.rows, pad = 10;
  const double pw = w + 2 * pad, ph = h + 2 * pad, t = index;
  const cv::Vec3f color(215.f, 236.f, 226.f);
  for (const Particle& p : m_particles) {
    double wob = p.wobbleAmp * std::sin(kTwoPi * t / p.wobblePeriod + p.wobblePhase);
    double x = std::fmod(p.x0 * pw + p.vx * t + wob, pw);
    double y = std::fmod(p.y0 * ph + p.vy * t + 0.5 * wob, ph);
    if (x < 0) x += pw;
    if (y < 0) y += ph;
    x -= pad;
    y -= pad;
    int reach = static_cast<int>(std::ceil(2.0 * p.radius)) + 1;
    int xa = std::max(0, static_cast<int>(std::floor(x)) - reach);
    int xb = std::min(w - 1, static_cast<int>(std::floor(x)) + reach);
    int ya = std::max(0, static_cast<int>(std::floor(y)) - reach);
    int yb = std::min(h - 1, static_cast<int>(std::floor(y)) + reach);
    const double inv = 1.0 / (p.radius * p.radius);
    for (int yy = ya; yy <= yb; ++yy) {
      auto* d = bgr.ptr<cv::Vec3b>(yy);
      auto* m = particleMask.ptr<std::uint8_t>(yy);
      for (int xx = xa; xx <= xb; ++xx) {
        double d2 = (xx - x) * (xx - x) + (yy - y) * (yy - y);
        float a = static_cast<float>(p.alpha * std::exp(-d2 * inv));
        if (a < 0.01f) continue;
        for (int ch = 0; ch < 3; ++ch)
          d[xx][ch] = cv::saturate_cast<std::uint8_t>(d[xx][ch] * (1.f - a) + color[ch] * a);
        if (a > 0.04f) m[xx] = 255;
      }
    }
  }
}

}  // namespace reef
