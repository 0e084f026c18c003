#pragma once
// Internal to core/synth: hashing, noise and the procedural seabed (class regions and albedo).
// Every value is a function of (seed, absolute world coordinates), never of the rendered extent.

#include <opencv2/core.hpp>

#include <cmath>
#include <cstdint>

namespace reef::synth_detail {

inline std::uint64_t mix64(std::uint64_t z) {
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// Hash of a seed, a salt and two integer coordinates.
inline std::uint64_t hash2(std::uint64_t seed, std::uint64_t salt, std::int64_t a, std::int64_t b) {
  std::uint64_t h = mix64(seed ^ (salt * 0xD1B54A32D192ED03ull));
  h = mix64(h ^ static_cast<std::uint64_t>(a));
  return mix64(h ^ (static_cast<std::uint64_t>(b) * 0x9E3779B97F4A7C15ull));
}

// Uniform in [0, 1) from the top 53 bits.
inline double unit(std::uint64_t h) { return static_cast<double>(h >> 11) * 0x1.0p-53; }

// A small deterministic generator (splitmix64) with portable distributions.
class SplitMix {
 public:
  explicit SplitMix(std::uint64_t seed) : m_state(seed) {}
  std::uint64_t next() {
    m_state += 0x9E3779B97F4A7C15ull;
    return mix64(m_state);
  }
  double uniform() { return unit(next()); }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  int below(int n) { return static_cast<int>(uniform() * n); }
  // Approximately normal (sum of four uniforms, unit variance).
  double normal() {
    double s = uniform() + uniform() + uniform() + uniform() - 2.0;
    return s * 1.7320508075688772;
  }

 private:
  std::uint64_t m_state;
};

// Smooth value noise in about [-1, 1] on a lattice of `cell` world px, at absolute coordinates.
inline float valueNoise(std::uint64_t seed, std::uint64_t salt, double x, double y, double cell) {
  double fx = x / cell, fy = y / cell;
  double ix = std::floor(fx), iy = std::floor(fy);
  double tx = fx - ix, ty = fy - iy;
  tx = tx * tx * (3.0 - 2.0 * tx);
  ty = ty * ty * (3.0 - 2.0 * ty);
  auto a = static_cast<std::int64_t>(ix), b = static_cast<std::int64_t>(iy);
  double v00 = unit(hash2(seed, salt, a, b)), v10 = unit(hash2(seed, salt, a + 1, b));
  double v01 = unit(hash2(seed, salt, a, b + 1)), v11 = unit(hash2(seed, salt, a + 1, b + 1));
  double v0 = v00 + (v10 - v00) * tx, v1 = v01 + (v11 - v01) * tx;
  return static_cast<float>(2.0 * (v0 + (v1 - v0) * ty) - 1.0);
}

// Fractal sum of `octaves` value noises (each half the cell and half the amplitude), about [-1, 1].
inline float fbm(std::uint64_t seed, std::uint64_t salt, double x, double y, double cell,
                 int octaves) {
  float sum = 0.f, amp = 1.f, norm = 0.f;
  for (int o = 0; o < octaves; ++o) {
    sum += amp * valueNoise(seed, salt + 977u * static_cast<std::uint64_t>(o), x, y, cell);
    norm += amp;
    amp *= 0.5f;
    cell *= 0.5;
  }
  return sum / norm;
}

// Ground-truth class (0..5) at a world point.
int classAt(std::uint64_t seed, double x, double y);

// Fills `cls` (CV_8UC1) and `albedo` (CV_8UC3) for the world rectangle whose pixel (0, 0) is the
// world point `origin` (integer coordinates).
void renderWorld(std::uint64_t seed, cv::Point origin, cv::Size size, cv::Mat& cls,
                 cv::Mat& albedo);

}  // namespace reef::synth_detail
