// Ward linkage by rounds of reciprocal nearest neighbours, with remembered neighbour lists.
//
// Ward's distance is reducible: if a and b merge into c, D(c, x) >= min(D(a, x), D(b, x)) for every
// other cluster x. Two consequences carry the algorithm:
//  1. Reciprocal nearest neighbours (a is a nearest neighbour of b and b of a) merge in the exact
//     greedy dendrogram, and merging several disjoint such pairs at once changes nothing else
//     (the "RNN" form of the nearest-neighbour chain). Every round merges all of them.
//  2. A cluster x whose nearest neighbour survived a merge keeps it: nothing came closer. Only the
//     new clusters and the clusters whose neighbour was merged need a new one.
// Each cluster remembers up to k neighbours with exact distances and a lower bound r on the
// distance to every active cluster its list does not cover (a cluster covers a listed id when it
// contains it). The invariant survives merges elsewhere by reducibility; a list entry that merged is
// replaced by its new cluster with a recomputed distance. For a new cluster c = a + b the union of
// the two lists is a list, and Lance-Williams with D^2(a, y) >= r_a, D^2(b, y) >= r_b gives
//   D^2(c, y) >= [(na + ny) r_a + (nb + ny) r_b - ny D^2(a, b)] / (na + nb + ny),
// whose minimum over ny >= 1 lies at ny = 1 or ny -> inf. A new neighbour comes from the list when
// the list's best is <= r; only otherwise does a full search over all active clusters run, batched
// for the whole round into one float GEMM pass (NeighbourIndex::search).
//
// Heights are exact ward distances recomputed from double centroids, forced monotone (a merge is
// never lower than its children, which only absorbs last-bit rounding) and finally sorted and
// relabelled exactly as SciPy does after its nearest-neighbour chain.

#include "core/cluster/ward.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <string>

#include "core/cluster/neighbours.h"
#include "core/cluster/parallel.h"
#include "core/util/error.h"

namespace reef {

const OptionTable<WardOptions>& WardOptions::table() {
  using O = WardOptions;
  static const OptionTable<O> t =
      OptionTable<O>()
          .integer("threads", &O::numThreads, "threads (0 = all cores)", 0, 1024)
          .metavar("T")
          .integer("neighbours", &O::neighbours, "neighbours remembered per cluster between merges", 1, 1024);
  return t;
}

void WardOptions::check() const { table().check(*this); }

namespace {

using cluster_internal::NeighbourIndex;
using cluster_internal::ThreadPool;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kBoundMargin = 1.0 - 1e-12;

struct Merge {
  std::int32_t a, b;
  double height;
  double size;
};

// A merge of this round whose new cluster still needs its list.
struct Fresh {
  std::int32_t id;
  double ra, rb, delta, na, nb;
  std::vector<std::int32_t> ids;  // both children's list entries, resolved to current ids
};

double seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

void checkInput(const float* X, std::int64_t n, std::int64_t d) {
  REEF_CHECK(n >= 2, "ward linkage needs at least 2 observations, got ", n);
  REEF_CHECK(d >= 1, "ward linkage needs observations with at least 1 dimension, got d = ", d);
  REEF_CHECK(X != nullptr, "ward linkage: no data (null pointer)");
  REEF_CHECK(n < (std::int64_t{1} << 30), "ward linkage: too many observations (", n, ")");
  for (std::int64_t i = 0; i < n; ++i) {
    const float* row = X + i * d;
    float acc = 0;
    for (std::int64_t j = 0; j < d; ++j) acc += row[j] * 0.0f;  // NaN iff some value is NaN/inf
    if (acc == 0.0f) continue;
    for (std::int64_t j = 0; j < d; ++j) {
      if (!std::isfinite(row[j]))
        REEF_FAIL("ward linkage: observation ", i, " has ", std::isnan(row[j]) ? "a NaN" : "an infinite",
                  " value in dimension ", j);
    }
  }
}

class WardRun {
 public:
  WardRun(const float* X, const double* weights, std::int64_t n, std::int64_t d, const WardOptions& options,
          JobContext& ctx)
      : m_x(X), m_w(weights), m_n(n), m_d(d), m_opt(options), m_ctx(ctx), m_pool(options.numThreads) {}

  WardLinkage run(WardStats& stats);

 private:
  std::int32_t newCluster(std::int32_t a, std::int32_t b, double height, double size);
  std::int32_t find(std::int32_t id);
  void dedupe(std::vector<std::int64_t>& reps, std::vector<double>& sizes, std::vector<std::int32_t>& ids);
  void reportMerges();
  WardLinkage output() const;

  const float* m_x;
  const double* m_w;  // per row: its weight (the size it starts with), or null for 1 each
  std::int64_t m_n, m_d;
  WardOptions m_opt;
  JobContext& m_ctx;
  ThreadPool m_pool;

  std::vector<std::int32_t> m_parent;  // per id: itself while active, else the cluster it merged into
  std::vector<double> m_height;        // per id: height of the merge that made it (0 for points)
  std::vector<std::int32_t> m_slot;    // per id: slot in the index, -1 if not active
  std::vector<Merge> m_merges;         // in the order made; merge t makes id n + t
  std::int64_t m_reported = -1;
  double m_unscale = 1.0;  // heights are computed on data scaled by 1 / m_unscale
};

std::int32_t WardRun::newCluster(std::int32_t a, std::int32_t b, double height, double size) {
  const auto c = static_cast<std::int32_t>(m_n + static_cast<std::int64_t>(m_merges.size()));
  height = std::max({height, m_height[a], m_height[b]});
  m_merges.push_back({a, b, height, size});
  m_height[c] = height;
  m_parent[a] = c;
  m_parent[b] = c;
  m_parent[c] = c;
  return c;
}

std::int32_t WardRun::find(std::int32_t id) {
  while (m_parent[id] != id) {
    m_parent[id] = m_parent[m_parent[id]];
    id = m_parent[id];
  }
  return id;
}

// Exact duplicate rows merge first, at height 0 (they are at distance 0 from each other, so any
// exact Ward dendrogram merges them before anything else). Leaves one representative per distinct
// row, in order of first appearance.
void WardRun::dedupe(std::vector<std::int64_t>& reps, std::vector<double>& sizes,
                     std::vector<std::int32_t>& ids) {
  const std::size_t rowBytes = static_cast<std::size_t>(m_d) * sizeof(float);
  std::vector<std::uint64_t> hash(static_cast<std::size_t>(m_n));
  m_pool.parallelFor((m_n + 4095) / 4096, [&](std::int64_t item, int) {
    const std::int64_t end = std::min(m_n, (item + 1) * 4096);
    for (std::int64_t i = item * 4096; i < end; ++i) {
      const float* row = m_x + i * m_d;
      std::uint64_t h = 0x9e3779b97f4a7c15ull;
      for (std::int64_t j = 0; j < m_d; ++j) {
        std::uint32_t w;
        std::memcpy(&w, row + j, 4);
        h = (h ^ w) * 0x100000001b3ull;
        h ^= h >> 29;
      }
      hash[static_cast<std::size_t>(i)] = h;
    }
  });
  std::vector<std::int64_t> order(static_cast<std::size_t>(m_n));
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::int64_t a, std::int64_t b) {
    return hash[a] != hash[b] ? hash[a] < hash[b] : a < b;
  });
  // cluster id of each distinct row's group, keyed by its first row
  std::vector<std::int32_t> groupId(static_cast<std::size_t>(m_n), -1);
  std::vector<double> groupSize(static_cast<std::size_t>(m_n), 0);
  std::vector<std::int64_t> heads;  // first rows of the distinct rows within one hash run
  for (std::size_t s = 0; s < order.size();) {
    std::size_t e = s + 1;
    while (e < order.size() && hash[order[e]] == hash[order[s]]) ++e;
    heads.clear();
    for (std::size_t t = s; t < e; ++t) {
      const std::int64_t i = order[t];
      std::int64_t head = -1;
      for (std::int64_t h : heads) {
        if (std::memcmp(m_x + h * m_d, m_x + i * m_d, rowBytes) == 0) {
          head = h;
          break;
        }
      }
      const double w = m_w ? m_w[i] : 1.0;
      if (head < 0) {
        heads.push_back(i);
        groupId[i] = static_cast<std::int32_t>(i);
        groupSize[i] = w;
      } else {
        groupSize[head] += w;
        groupId[head] = newCluster(groupId[head], static_cast<std::int32_t>(i), 0.0, groupSize[head]);
      }
    }
    s = e;
  }
  for (std::int64_t i = 0; i < m_n; ++i) {
    if (groupSize[i] > 0) {
      reps.push_back(i);
      sizes.push_back(groupSize[i]);
      ids.push_back(groupId[i]);
    }
  }
}

void WardRun::reportMerges() {
  const auto done = static_cast<std::int64_t>(m_merges.size());
  if (done == m_n - 1 || done - m_reported >= 256) {
    m_ctx.report(done, m_n - 1, "ward");
    m_reported = done;
  }
}

WardLinkage WardRun::run(WardStats& stats) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::int64_t n = m_n, d = m_d;
  m_parent.resize(static_cast<std::size_t>(2 * n - 1));
  std::iota(m_parent.begin(), m_parent.end(), 0);
  m_height.assign(static_cast<std::size_t>(2 * n - 1), 0.0);
  m_slot.assign(static_cast<std::size_t>(2 * n - 1), -1);
  m_merges.reserve(static_cast<std::size_t>(n - 1));

  std::vector<std::int64_t> reps;
  std::vector<double> sizes;
  std::vector<std::int32_t> ids;
  dedupe(reps, sizes, ids);
  const auto u = static_cast<std::int64_t>(reps.size());
  stats.uniquePoints = u;
  if (u == 1) {
    reportMerges();
    stats.secondsTotal = seconds(t0);
    return output();
  }

  // Centre the data (the float screening error grows with the centroids' norms) and scale it by a
  // power of two to a largest magnitude in [1, 2) (exact; float products then neither overflow nor
  // underflow). Heights are scaled back at the end.
  std::vector<double> mean(static_cast<std::size_t>(d), 0.0);
  for (std::int64_t i = 0; i < n; ++i) {
    const float* row = m_x + i * d;
    for (std::int64_t j = 0; j < d; ++j) mean[j] += row[j];
  }
  for (auto& v : mean) v /= static_cast<double>(n);
  double maxAbs = 0;
  for (std::int64_t s = 0; s < u; ++s) {
    const float* row = m_x + reps[s] * d;
    for (std::int64_t j = 0; j < d; ++j) maxAbs = std::max(maxAbs, std::abs(static_cast<double>(row[j]) - mean[j]));
  }
  const int scaleExp = maxAbs > 0 ? std::ilogb(maxAbs) : 0;
  const double scale = std::ldexp(1.0, -scaleExp);
  m_unscale = std::ldexp(1.0, scaleExp);

  const int k = static_cast<int>(std::min<std::int64_t>(m_opt.neighbours, u - 1));
  NeighbourIndex idx(u, d, k, m_pool);
  stats.kernel = idx.kernelSet().name;
  {
    std::vector<double> c(static_cast<std::size_t>(d));
    for (std::int64_t s = 0; s < u; ++s) {
      const float* row = m_x + reps[s] * d;
      for (std::int64_t j = 0; j < d; ++j) c[j] = (static_cast<double>(row[j]) - mean[j]) * scale;
      idx.append(c.data(), sizes[s], ids[s]);
      m_slot[ids[s]] = static_cast<std::int32_t>(s);
    }
  }

  // First pass: every point's k nearest neighbours (the one all-pairs GEMM).
  m_ctx.checkCancelled();
  m_ctx.report(0, u, "ward: neighbours");
  if (!idx.searchAll(&m_ctx, "ward: neighbours")) m_ctx.checkCancelled();
  m_ctx.report(u, u, "ward: neighbours");
  stats.secondsInitial = seconds(t0);
  reportMerges();

  std::int64_t m = u;
  std::vector<std::uint8_t> matched, freedFlag;
  std::vector<std::pair<std::int64_t, std::int64_t>> pairs;
  std::vector<std::int64_t> freed, olds, needSearch;
  std::vector<Fresh> fresh;
  std::vector<std::uint8_t> hit;
  std::vector<std::vector<std::pair<double, std::int32_t>>> scratch(static_cast<std::size_t>(m_pool.size()));

  while (m > 1) {
    m_ctx.checkCancelled();
    ++stats.rounds;
    // 1. Reciprocal nearest neighbours: s's neighbour t has no nearer neighbour than s.
    matched.assign(static_cast<std::size_t>(m), 0);
    pairs.clear();
    for (std::int64_t s = 0; s < m; ++s) {
      if (matched[s]) continue;
      const std::int64_t t = m_slot[idx.nn(s)];
      if (matched[t]) continue;
      if (idx.nnWard2(s) <= idx.nnWard2(t)) {
        pairs.emplace_back(s, t);
        matched[s] = matched[t] = 1;
      }
    }
    REEF_CHECK(!pairs.empty(), "ward linkage: internal error (no reciprocal neighbours)");

    // 2. Merge: the new cluster takes the first slot, the second is freed.
    const auto firstNew = static_cast<std::int32_t>(n + static_cast<std::int64_t>(m_merges.size()));
    fresh.resize(pairs.size());
    freed.clear();
    freedFlag.assign(static_cast<std::size_t>(m), 0);
    for (std::size_t p = 0; p < pairs.size(); ++p) {
      const auto [sa, sb] = pairs[p];
      const std::int32_t a = idx.id(sa), b = idx.id(sb);
      Fresh& f = fresh[p];
      f.delta = idx.nnWard2(sa);
      f.na = idx.size(sa);
      f.nb = idx.size(sb);
      f.ra = idx.bound(sa);
      f.rb = idx.bound(sb);
      f.ids.assign(idx.listIds(sa), idx.listIds(sa) + idx.listLen(sa));
      f.ids.insert(f.ids.end(), idx.listIds(sb), idx.listIds(sb) + idx.listLen(sb));
      f.id = newCluster(a, b, std::sqrt(std::max(0.0, f.delta)), f.na + f.nb);
      idx.setMerged(sa, sa, sb, f.id);
      m_slot[f.id] = static_cast<std::int32_t>(sa);
      m_slot[a] = m_slot[b] = -1;
      freed.push_back(sb);
      freedFlag[sb] = 1;
    }
    // 3. Compact: live slots from the tail fill the freed ones.
    const std::int64_t m2 = m - static_cast<std::int64_t>(pairs.size());
    std::sort(freed.begin(), freed.end());
    std::int64_t tail = m - 1;
    for (std::int64_t f : freed) {
      if (f >= m2) break;
      while (freedFlag[tail]) --tail;
      idx.moveSlot(tail, f);
      m_slot[idx.id(f)] = static_cast<std::int32_t>(f);
      --tail;
    }
    idx.shrink(m2);
    m = m2;
    if (m == 1) break;

    // 4. Who needs a neighbour: the new clusters, and the old ones whose neighbour merged.
    //    Resolve their list entries to current clusters (serially: find() compresses paths).
    olds.clear();
    for (std::int64_t s = 0; s < m; ++s) {
      if (idx.id(s) >= firstNew || m_slot[idx.nn(s)] >= 0) continue;
      olds.push_back(s);
      std::int32_t* lid = idx.listIds(s);
      double* ld2 = idx.listWard2(s);
      for (std::int32_t j = 0; j < idx.listLen(s); ++j) {
        const std::int32_t cur = find(lid[j]);
        if (cur != lid[j]) {
          lid[j] = cur;
          ld2[j] = -1.0;  // to recompute
        }
      }
    }
    for (Fresh& f : fresh) {
      std::size_t w = 0;
      for (std::int32_t id : f.ids) {
        const std::int32_t cur = find(id);
        if (cur != f.id) f.ids[w++] = cur;
      }
      f.ids.resize(w);
      std::sort(f.ids.begin(), f.ids.end());
      f.ids.erase(std::unique(f.ids.begin(), f.ids.end()), f.ids.end());
    }

    // 5. Update the lists (parallel: each task writes only its own slot).
    const std::int64_t nOld = static_cast<std::int64_t>(olds.size());
    const std::int64_t tasks = nOld + static_cast<std::int64_t>(fresh.size());
    hit.assign(static_cast<std::size_t>(tasks), 0);
    auto updateList = [&](std::int64_t t, int worker) {
      auto& e = scratch[static_cast<std::size_t>(worker)];
      e.clear();
      std::int64_t s;
      double bound;
      if (t < nOld) {
        s = olds[t];
        const std::int32_t* lid = idx.listIds(s);
        const double* ld2 = idx.listWard2(s);
        for (std::int32_t j = 0; j < idx.listLen(s); ++j) e.emplace_back(ld2[j], lid[j]);
        // entries that merged into the same cluster collapse; recompute the changed ones
        std::sort(e.begin(), e.end(), [](const auto& x, const auto& y) {
          return x.second != y.second ? x.second < y.second : x.first < y.first;
        });
        std::size_t w = 0;
        for (std::size_t j = 0; j < e.size(); ++j) {
          if (w > 0 && e[w - 1].second == e[j].second) continue;
          e[w] = e[j];
          if (e[w].first < 0) e[w].first = idx.ward2(s, m_slot[e[w].second]);
          ++w;
        }
        e.resize(w);
        bound = idx.bound(s);
      } else {
        const Fresh& f = fresh[static_cast<std::size_t>(t - nOld)];
        s = m_slot[f.id];
        for (std::int32_t id : f.ids) e.emplace_back(idx.ward2(s, m_slot[id]), id);
        if (std::isinf(f.ra) || std::isinf(f.rb)) {
          bound = kInf;
        } else {
          const double atOne = (f.na * f.ra + f.nb * f.rb + (f.ra + f.rb - f.delta)) / (f.na + f.nb + 1.0);
          const double atInf = f.ra + f.rb - f.delta;
          bound = std::min(atOne, atInf) * kBoundMargin;
        }
      }
      std::sort(e.begin(), e.end());
      const std::size_t kk = static_cast<std::size_t>(idx.k());
      if (e.size() > kk) {
        bound = std::min(bound, e[kk].first * kBoundMargin);
        e.resize(kk);
      }
      std::int32_t* lid = idx.listIds(s);
      double* ld2 = idx.listWard2(s);
      for (std::size_t j = 0; j < e.size(); ++j) {
        lid[j] = e[j].second;
        ld2[j] = e[j].first;
      }
      idx.listLen(s) = static_cast<std::int32_t>(e.size());
      idx.bound(s) = bound;
      if (!e.empty() && e[0].first <= bound) {
        idx.nn(s) = e[0].second;
        idx.nnWard2(s) = e[0].first;
        hit[static_cast<std::size_t>(t)] = 1;
      }
    };
    if (tasks < 16) {
      for (std::int64_t t = 0; t < tasks; ++t) updateList(t, 0);
    } else {
      constexpr std::int64_t kChunk = 8;
      m_pool.parallelFor((tasks + kChunk - 1) / kChunk, [&](std::int64_t item, int worker) {
        const std::int64_t end = std::min(tasks, (item + 1) * kChunk);
        for (std::int64_t t = item * kChunk; t < end; ++t) updateList(t, worker);
      });
    }
    needSearch.clear();
    for (std::int64_t t = 0; t < tasks; ++t) {
      if (hit[t]) {
        ++stats.listHits;
      } else {
        if (t >= nOld) ++stats.freshMisses;
        needSearch.push_back(t < nOld ? olds[t] : m_slot[fresh[static_cast<std::size_t>(t - nOld)].id]);
      }
    }
    // 6. Full searches for the rest, all at once.
    if (!needSearch.empty()) {
      std::sort(needSearch.begin(), needSearch.end());
      if (!idx.search(needSearch, &m_ctx)) m_ctx.checkCancelled();
    }
    reportMerges();
  }
  reportMerges();
  stats.fullSearches = idx.stats.queries;
  stats.exactEvals = idx.stats.exactEvals;
  stats.screenedPairs = idx.stats.pairs;
  stats.secondsTotal = seconds(t0);
  return output();
}

// SciPy's order: merges sorted by height (stable), clusters renumbered n + row.
WardLinkage WardRun::output() const {
  const std::int64_t n = m_n;
  const std::size_t rows = m_merges.size();
  std::vector<std::int64_t> order(rows);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::int64_t x, std::int64_t y) { return m_merges[x].height < m_merges[y].height; });
  std::vector<std::int64_t> label(rows);
  for (std::size_t r = 0; r < rows; ++r) label[order[r]] = n + static_cast<std::int64_t>(r);
  auto relabel = [&](std::int32_t id) { return id < n ? static_cast<std::int64_t>(id) : label[id - n]; };
  WardLinkage out;
  out.n = n;
  out.z.resize(rows * 4);
  for (std::size_t r = 0; r < rows; ++r) {
    const Merge& mg = m_merges[order[r]];
    const std::int64_t a = relabel(mg.a), b = relabel(mg.b);
    out.z[4 * r] = static_cast<double>(std::min(a, b));
    out.z[4 * r + 1] = static_cast<double>(std::max(a, b));
    out.z[4 * r + 2] = mg.height * m_unscale;
    out.z[4 * r + 3] = mg.size;
  }
  return out;
}

}  // namespace

WardLinkage wardLinkage(const float* X, std::int64_t n, std::int64_t d, const WardOptions& options,
                        JobContext& ctx, WardStats* stats) {
  options.check();
  checkInput(X, n, d);
  WardStats local;
  WardRun run(X, nullptr, n, d, options, ctx);
  WardLinkage result = run.run(stats ? *stats : local);
  return result;
}

WardLinkage wardLinkageWeighted(const float* X, const double* weights, std::int64_t n, std::int64_t d,
                                const WardOptions& options, JobContext& ctx, WardStats* stats) {
  options.check();
  checkInput(X, n, d);
  REEF_CHECK(weights, "ward linkage: no weights given");
  for (std::int64_t i = 0; i < n; ++i)
    REEF_CHECK(std::isfinite(weights[i]) && weights[i] > 0, "ward linkage: observation ", i, " has weight ", weights[i],
               " (weights must be positive)");
  WardStats local;
  WardRun run(X, weights, n, d, options, ctx);
  return run.run(stats ? *stats : local);
}

}  // namespace reef
