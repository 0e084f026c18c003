#include "core/synth/synth_world.h"

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <vector>

namespace reef::synth_detail {
namespace {

constexpr double kTwoPi = 6.283185307179586;

// Salts: one per independent random field.
enum Salt : std::uint64_t {
  kWarpX = 1, kWarpY, kRegionPoint, kRegionBlock,
  kSandDir = 11, kSandPhase, kSandLight, kSandGrain,
  kBranchBase = 21, kBranchGrain, kBranchColony,
  kBrainWarpX = 31, kBrainWarpY, kBrainBlob, kBrainBase, kBrainGroove, kBrainGrain,
  kTableBase = 41, kTablePlate, kTableSpoke, kTableGrain,
  kRubbleWarpX = 51, kRubbleWarpY, kRubbleStone, kRubbleGrain,
  kWaterLight = 61, kWaterGrain,
};

constexpr double kRegionCell = 230.0;  // mean region (Voronoi cell) size in world px
constexpr double kRegionWarp = 75.0;   // domain warp amplitude of the region boundaries

inline std::int64_t floorDiv(std::int64_t a, std::int64_t b) {
  std::int64_t q = a / b;
  return (a % b != 0 && ((a < 0) != (b < 0))) ? q - 1 : q;
}

inline double grain(std::uint64_t seed, std::uint64_t salt, double x, double y) {
  return unit(hash2(seed, salt, static_cast<std::int64_t>(std::floor(x)),
                    static_cast<std::int64_t>(std::floor(y)))) - 0.5;
}

// Region cells come in blocks of 3 x 2 that hold each class once (in a hashed order), so every
// class appears at least once in any 3 x 2 cells and a camera sees all of them regularly.
int cellClass(std::uint64_t seed, std::int64_t ci, std::int64_t cj) {
  std::int64_t bi = floorDiv(ci, 3), bj = floorDiv(cj, 2);
  int local = static_cast<int>((ci - 3 * bi) + 3 * (cj - 2 * bj));
  std::array<int, 6> perm{0, 1, 2, 3, 4, 5};
  SplitMix rng(hash2(seed, kRegionBlock, bi, bj));
  for (int k = 5; k > 0; --k) std::swap(perm[k], perm[rng.below(k + 1)]);
  return perm[local];
}

cv::Vec3f sand(std::uint64_t seed, double x, double y) {
  double a = 0.7 + 0.8 * fbm(seed, kSandDir, x, y, 520.0, 2);
  double phase = (x * std::cos(a) + y * std::sin(a)) * (kTwoPi / 11.0) +
                 4.0 * fbm(seed, kSandPhase, x, y, 70.0, 2);
  double rip = std::sin(phase) + 0.35 * std::sin(2.0 * phase);
  double light = 1.0 + 0.07 * fbm(seed, kSandLight, x, y, 130.0, 3);
  double g = 8.0 * grain(seed, kSandGrain, x, y);
  return cv::Vec3f(static_cast<float>(140 * light + 4.5 * rip + g),
                   static_cast<float>(186 * light + 5.0 * rip + g),
                   static_cast<float>(214 * light + 5.0 * rip + g));
}

cv::Vec3f openWater(std::uint64_t seed, double x, double y) {
  double light = 1.0 + 0.2 * fbm(seed, kWaterLight, x, y, 360.0, 2);
  double g = 2.0 * grain(seed, kWaterGrain, x, y);
  return cv::Vec3f(static_cast<float>(128 * light + g), static_cast<float>(90 * light + g),
                   static_cast<float>(24 * light + g));
}

// The ground between branching colonies (the branches are drawn on top, see drawBranching).
cv::Vec3f branchingBase(std::uint64_t seed, double x, double y) {
  double light = 0.85 + 0.2 * fbm(seed, kBranchBase, x, y, 25.0, 2);
  double g = 10.0 * grain(seed, kBranchGrain, x, y);
  return cv::Vec3f(static_cast<float>(100 * light + g), static_cast<float>(64 * light + g),
                   static_cast<float>(118 * light + g));
}

// Rounded domes packed on a jittered grid, with meandering grooves (iso-lines of a noise field).
cv::Vec3f brain(std::uint64_t seed, double x, double y) {
  const double cell = 66.0;
  double wx = x + 8.0 * fbm(seed, kBrainWarpX, x, y, 40.0, 2);
  double wy = y + 8.0 * fbm(seed, kBrainWarpY, x, y, 40.0, 2);
  auto ci = static_cast<std::int64_t>(std::floor(wx / cell));
  auto cj = static_cast<std::int64_t>(std::floor(wy / cell));
  double dome = 0.0, rx = 0.0, ry = 0.0;
  for (int dj = -1; dj <= 1; ++dj) {
    for (int di = -1; di <= 1; ++di) {
      std::uint64_t h = hash2(seed, kBrainBlob, ci + di, cj + dj);
      double cx = (static_cast<double>(ci + di) + 0.25 + 0.5 * unit(h)) * cell;
      double cy = (static_cast<double>(cj + dj) + 0.25 + 0.5 * unit(mix64(h))) * cell;
      double r = cell * (0.5 + 0.2 * unit(mix64(h ^ 0x5555)));
      double d2 = (wx - cx) * (wx - cx) + (wy - cy) * (wy - cy);
      double v = 1.0 - d2 / (r * r);
      if (v > dome) {
        dome = v;
        rx = wx - cx;
        ry = wy - cy;
      }
    }
  }
  double g = 8.0 * grain(seed, kBrainGrain, x, y);
  if (dome <= 0.0) {
    double light = 0.8 + 0.2 * fbm(seed, kBrainBase, x, y, 20.0, 2);
    return cv::Vec3f(static_cast<float>(38 * light + g), static_cast<float>(60 * light + g),
                     static_cast<float>(70 * light + g));
  }
  // Ridges and valleys about 6.5 px apart whose direction and phase meander over the dome.
  double theta = 2.0 * fbm(seed, kBrainGroove, x, y, 45.0, 2);
  double phase = (rx * std::cos(theta) + ry * std::sin(theta)) * (kTwoPi / 6.5) +
                 2.5 * fbm(seed, kBrainGroove + 500, x, y, 14.0, 2);
  double valley = std::min(1.0, std::max(0.0, (-std::sin(phase) - 0.15) / 0.25));
  // The valleys break off now and then: their ends are corners for a tracker.
  double gap = fbm(seed, kBrainGroove + 900, x, y, 18.0, 1);
  valley *= std::min(1.0, std::max(0.0, (gap + 0.45) / 0.05));
  double shade = (0.5 + 0.5 * std::sqrt(dome)) * (1.0 - 0.7 * valley);
  if (dome < 0.15) shade *= 0.55 + 0.45 * dome / 0.15;
  return cv::Vec3f(static_cast<float>(62 * shade + g), static_cast<float>(178 * shade + g),
                   static_cast<float>(205 * shade + g));
}

// Tiers of flat, overlapping plates with fine radial spokes, growth rings and pale corallites; an
// upper plate shades the plates and the dark ground below it.
cv::Vec3f table(std::uint64_t seed, double x, double y) {
  const double cell = 110.0;
  const double shadowX = 9.0, shadowY = 11.0;
  auto ci = static_cast<std::int64_t>(std::floor(x / cell));
  auto cj = static_cast<std::int64_t>(std::floor(y / cell));
  struct Plate {
    double top, edge, d, a;
    int spokes;
  };
  Plate best{-1.0, 0, 0, 0, 0};
  double shadowTop = -1.0;  // highest plate whose shadow falls on the point
  for (int dj = -1; dj <= 1; ++dj) {
    for (int di = -1; di <= 1; ++di) {
      std::uint64_t h = hash2(seed, kTablePlate, ci + di, cj + dj);
      std::uint64_t h2 = mix64(h);
      std::uint64_t h3 = mix64(h2);
      double cx = (static_cast<double>(ci + di) + 0.2 + 0.6 * unit(h)) * cell;
      double cy = (static_cast<double>(cj + dj) + 0.2 + 0.6 * unit(h2)) * cell;
      double r = cell * (0.5 + 0.22 * unit(h3));
      double top = unit(h3 ^ 0xABCD);
      double phase7 = kTwoPi * unit(h3 ^ 7), phase13 = kTwoPi * unit(h3 ^ 9);
      auto edgeAt = [&](double a) {
        return r * (1.0 + 0.06 * std::sin(7.0 * a + phase7) + 0.03 * std::sin(13.0 * a + phase13));
      };
      double sx = x - shadowX - cx, sy = y - shadowY - cy;
      double s2 = sx * sx + sy * sy;
      if (s2 < 1.1 * 1.1 * r * r && std::sqrt(s2) < edgeAt(std::atan2(sy, sx)))
        shadowTop = std::max(shadowTop, top);
      double dx = x - cx, dy = y - cy;
      double d2 = dx * dx + dy * dy;
      if (d2 > 1.1 * 1.1 * r * r) continue;
      double a = std::atan2(dy, dx);
      double edge = edgeAt(a);
      double d = std::sqrt(d2);
      if (d < edge && top > best.top)
        best = {top, edge, d, a, 44 + static_cast<int>(unit(h3 ^ 3) * 24)};
    }
  }
  double g = 8.0 * grain(seed, kTableGrain, x, y);
  if (best.top < 0.0) {
    double light = (0.8 + 0.2 * fbm(seed, kTableBase, x, y, 22.0, 2)) * (shadowTop >= 0 ? 0.6 : 1.0);
    return cv::Vec3f(static_cast<float>(50 * light + g), static_cast<float>(62 * light + g),
                     static_cast<float>(44 * light + g));
  }
  double r = best.d / best.edge;
  double wiggle = 1.5 * fbm(seed, kTableSpoke, x, y, 30.0, 1);
  double spokeRaw = std::cos(best.a * best.spokes + wiggle);
  double spoke = spokeRaw * std::min(1.0, std::max(0.0, (r - 0.12) / 0.25));
  double ring = std::cos(kTwoPi * best.d / 7.5);
  double shade = 0.74 + 0.15 * spoke + 0.11 * ring;
  // Pale corallites where the ridges cross: small bright dots, good corners for a tracker.
  if (r > 0.2 && spokeRaw > 0.5 && ring > 0.5) shade *= 1.6;
  if (r > 0.92) shade *= 1.2;           // pale growing rim
  if (r < 0.1) shade *= 0.8;            // the stalk below the centre
  if (shadowTop > best.top) shade *= 0.62;  // under a higher plate
  return cv::Vec3f(static_cast<float>(92 * shade + g), static_cast<float>(172 * shade + g),
                   static_cast<float>(84 * shade + g));
}

// Many small irregular stones (a warped Voronoi diagram) with dark cracks between them.
cv::Vec3f rubble(std::uint64_t seed, double x, double y) {
  const double cell = 13.0;
  double wx = x + 3.0 * fbm(seed, kRubbleWarpX, x, y, 11.0, 1);
  double wy = y + 3.0 * fbm(seed, kRubbleWarpY, x, y, 11.0, 1);
  auto ci = static_cast<std::int64_t>(std::floor(wx / cell));
  auto cj = static_cast<std::int64_t>(std::floor(wy / cell));
  double f1 = 1e9, f2 = 1e9;
  std::uint64_t id = 0;
  for (int dj = -1; dj <= 1; ++dj) {
    for (int di = -1; di <= 1; ++di) {
      std::uint64_t h = hash2(seed, kRubbleStone, ci + di, cj + dj);
      double cx = (static_cast<double>(ci + di) + 0.1 + 0.8 * unit(h)) * cell;
      double cy = (static_cast<double>(cj + dj) + 0.1 + 0.8 * unit(mix64(h))) * cell;
      double d = std::sqrt((wx - cx) * (wx - cx) + (wy - cy) * (wy - cy));
      if (d < f1) {
        f2 = f1;
        f1 = d;
        id = h;
      } else if (d < f2) {
        f2 = d;
      }
    }
  }
  double g = 10.0 * grain(seed, kRubbleGrain, x, y);
  double grey = 110.0 + 90.0 * unit(mix64(id ^ 1));
  double tint = unit(mix64(id ^ 2));  // < 0.35 warm (brownish), > 0.8 cool (bluish), else grey
  double tb = tint < 0.35 ? 0.82 : (tint > 0.8 ? 1.08 : 1.0);
  double tr = tint < 0.35 ? 1.1 : (tint > 0.8 ? 0.94 : 1.0);
  double shade = std::max(0.5, 1.12 - 0.5 * f1 / (0.7 * cell));
  double crack = std::min(1.0, (f2 - f1) / 2.2);
  double k = shade * crack;
  double c = 34.0 * (1.0 - crack);
  return cv::Vec3f(static_cast<float>(grey * tb * k + c + g), static_cast<float>(grey * k + c + g),
                   static_cast<float>(grey * tr * k + c + g));
}

cv::Vec3f albedoAt(std::uint64_t seed, int cls, double x, double y) {
  switch (cls) {
    case 0: return sand(seed, x, y);
    case 1: return branchingBase(seed, x, y);
    case 2: return brain(seed, x, y);
    case 3: return table(seed, x, y);
    case 4: return rubble(seed, x, y);
    default: return openWater(seed, x, y);
  }
}

// Branching colonies: random-walk strokes that fork, thick and dark at the base, pale at the tips,
// with a dark outline so that every branch stands out from its neighbours.
void drawBranching(std::uint64_t seed, cv::Point origin, cv::Mat& layer) {
  const double cell = 40.0, reach = 96.0, margin = reach + 10.0;
  const int shift = 4;
  const double scale = 1 << shift;
  auto fix = [&](cv::Point2d p) {
    return cv::Point(static_cast<int>(std::lround((p.x - origin.x) * scale)),
                     static_cast<int>(std::lround((p.y - origin.y) * scale)));
  };
  auto i0 = static_cast<std::int64_t>(std::floor((origin.x - margin) / cell));
  auto i1 = static_cast<std::int64_t>(std::floor((origin.x + layer.cols + margin) / cell));
  auto j0 = static_cast<std::int64_t>(std::floor((origin.y - margin) / cell));
  auto j1 = static_cast<std::int64_t>(std::floor((origin.y + layer.rows + margin) / cell));
  struct Branch {
    cv::Point2d p;
    double angle, thick;
    int steps, depth;
  };
  struct Segment {
    cv::Point a, b;
    cv::Scalar color;
    int thick;
  };
  std::vector<Branch> stack;
  std::vector<Segment> segments;
  for (std::int64_t j = j0; j <= j1; ++j) {
    for (std::int64_t i = i0; i <= i1; ++i) {
      SplitMix rng(hash2(seed, kBranchColony, i, j));
      cv::Point2d c((static_cast<double>(i) + rng.uniform(0.1, 0.9)) * cell,
                    (static_cast<double>(j) + rng.uniform(0.1, 0.9)) * cell);
      bool inside = false;
      const double probe = 40.0;
      const double offs[5][2] = {{0, 0}, {probe, 0}, {-probe, 0}, {0, probe}, {0, -probe}};
      for (const auto& o : offs) inside = inside || classAt(seed, c.x + o[0], c.y + o[1]) == 1;
      if (!inside) continue;
      static const cv::Vec3d palette[3] = {{195, 100, 220}, {215, 135, 232}, {175, 80, 210}};
      cv::Vec3d base = palette[rng.below(3)];
      for (int k = 0; k < 3; ++k) base[k] += rng.uniform(-15.0, 15.0);
      cv::Vec3d tip(std::min(255.0, base[0] + 30), std::min(255.0, base[1] + 60),
                    std::min(255.0, base[2] + 25));
      int n = 4 + rng.below(4);
      double a0 = rng.uniform(0.0, kTwoPi);
      for (int k = 0; k < n; ++k) {
        stack.push_back({c + cv::Point2d(rng.uniform(-3, 3), rng.uniform(-3, 3)),
                         a0 + kTwoPi * k / n + rng.uniform(-0.3, 0.3), rng.uniform(4.5, 6.0),
                         8 + rng.below(7), 0});
      }
      segments.clear();
      std::vector<std::pair<cv::Point, cv::Scalar>> tips;
      while (!stack.empty()) {
        Branch b = stack.back();
        stack.pop_back();
        cv::Point2d p = b.p;
        double thick = b.thick;
        for (int s = 0; s < b.steps; ++s) {
          b.angle += 0.28 * rng.normal();
          double len = rng.uniform(5.0, 7.0);
          cv::Point2d q = p + len * cv::Point2d(std::cos(b.angle), std::sin(b.angle));
          if (cv::norm(q - c) > reach) break;
          double t = static_cast<double>(s + 1) / b.steps;
          thick = b.thick * (1.0 - 0.5 * t);
          double w = std::pow(t, 1.5);
          cv::Scalar col(base[0] + (tip[0] - base[0]) * w, base[1] + (tip[1] - base[1]) * w,
                         base[2] + (tip[2] - base[2]) * w);
          segments.push_back(
              {fix(p), fix(q), col, std::max(1, static_cast<int>(std::lround(thick)))});
          p = q;
          if (b.depth < 2 && rng.uniform() < 0.16) {
            double turn = rng.uniform(0.5, 0.9) * (rng.uniform() < 0.5 ? -1.0 : 1.0);
            stack.push_back({p, b.angle + turn, thick * 0.9, (b.steps - s) * 4 / 5 + 2,
                             b.depth + 1});
          }
        }
        tips.push_back({fix(p), cv::Scalar(tip[0], tip[1], tip[2])});
      }
      for (const auto& sg : segments)
        cv::line(layer, sg.a, sg.b, cv::Scalar(85, 52, 102), sg.thick + 3, cv::LINE_AA, shift);
      for (const auto& sg : segments)
        cv::line(layer, sg.a, sg.b, sg.color, sg.thick, cv::LINE_AA, shift);
      for (const auto& tp : tips)
        cv::circle(layer, tp.first, static_cast<int>(2.0 * scale), tp.second, cv::FILLED,
                   cv::LINE_AA, shift);
    }
  }
}

}  // namespace

int classAt(std::uint64_t seed, double x, double y) {
  double wx = x + kRegionWarp * fbm(seed, kWarpX, x, y, 190.0, 3);
  double wy = y + kRegionWarp * fbm(seed, kWarpY, x, y, 190.0, 3);
  auto ci = static_cast<std::int64_t>(std::floor(wx / kRegionCell));
  auto cj = static_cast<std::int64_t>(std::floor(wy / kRegionCell));
  double best = 1e18;
  std::int64_t bi = ci, bj = cj;
  for (int dj = -1; dj <= 1; ++dj) {
    for (int di = -1; di <= 1; ++di) {
      std::uint64_t h = hash2(seed, kRegionPoint, ci + di, cj + dj);
      double cx = (static_cast<double>(ci + di) + 0.15 + 0.7 * unit(h)) * kRegionCell;
      double cy = (static_cast<double>(cj + dj) + 0.15 + 0.7 * unit(mix64(h))) * kRegionCell;
      double d2 = (wx - cx) * (wx - cx) + (wy - cy) * (wy - cy);
      if (d2 < best) {
        best = d2;
        bi = ci + di;
        bj = cj + dj;
      }
    }
  }
  return cellClass(seed, bi, bj);
}

void renderWorld(std::uint64_t seed, cv::Point origin, cv::Size size, cv::Mat& cls,
                 cv::Mat& albedo) {
  cls.create(size, CV_8UC1);
  albedo.create(size, CV_8UC3);
  cv::parallel_for_(cv::Range(0, size.height), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      auto* c = cls.ptr<std::uint8_t>(y);
      auto* a = albedo.ptr<cv::Vec3b>(y);
      double wy = origin.y + y;
      for (int x = 0; x < size.width; ++x) {
        double wx = origin.x + x;
        int k = classAt(seed, wx, wy);
        cv::Vec3f v = albedoAt(seed, k, wx, wy);
        c[x] = static_cast<std::uint8_t>(k);
        a[x] = cv::Vec3b(cv::saturate_cast<std::uint8_t>(v[0]), cv::saturate_cast<std::uint8_t>(v[1]),
                         cv::saturate_cast<std::uint8_t>(v[2]));
      }
    }
  });
  cv::Mat layer = albedo.clone();
  drawBranching(seed, origin, layer);
  layer.copyTo(albedo, cls == 1);
}

}  // namespace reef::synth_detail
