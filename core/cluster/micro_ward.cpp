#include "core/cluster/micro_ward.h"

#include <Eigen/Core>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "core/cluster/cut.h"
#include "core/cluster/parallel.h"
#include "core/util/error.h"

namespace reef {

using cluster_internal::ThreadPool;

const OptionTable<MicroWardOptions>& MicroWardOptions::table() {
  using O = MicroWardOptions;
  static const OptionTable<O> t =
      OptionTable<O>()
          .integer("micro_clusters", &O::microClusters,
                   "micro: the number of micro-clusters (0: N/10, 1,000 to 40,000)", 0, kOptionUnbounded)
          .cliFlag("micro")
          .metavar("M")
          .integer("cell_size", &O::cellSize, "micro: points per coarse cell, each clustered by exact Ward", 2, 1000000)
          .metavar("C")
          .integer("iterations", &O::iterations, "Lloyd iterations of the coarse k-means", 1, 100)
          .cliFlag("")
          .uint64("seed", &O::seed, "the k-means initial centres")
          .cliFlag("")
          .integer("threads", &O::numThreads, "threads (0 = all cores)", 0, 1024)
          .metavar("T");
  return t;
}

void MicroWardOptions::check() const { table().check(*this); }

std::int64_t defaultMicroClusters(std::int64_t n) {
  return std::min(n, std::clamp<std::int64_t>(n / 10, 1000, 40000));
}

WardMethod parseWardMethod(const std::string& name) {
  if (name == "auto") return WardMethod::Auto;
  if (name == "exact") return WardMethod::Exact;
  if (name == "micro") return WardMethod::Micro;
  REEF_FAIL("unknown Ward method '", name, "' (choose auto, exact or micro)");
}

const char* wardMethodName(WardMethod m) {
  switch (m) {
    case WardMethod::Auto: return "auto";
    case WardMethod::Exact: return "exact";
    case WardMethod::Micro: return "micro";
  }
  return "?";
}

bool usesMicro(WardMethod m, std::int64_t n) { return m == WardMethod::Micro || (m == WardMethod::Auto && n > kAutoExactLimit); }

namespace {

using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Lloyd's k-means of the rows of X (r x d, contiguous): labels (r) and centroids (k x d). Initial
// centres: k distinct rows drawn with `seed`; an emptied centre is re-seeded with the row farthest
// from its centre. `pool` (may be null) splits the assignment into row chunks.
void kmeans(const float* X, std::int64_t r, std::int64_t d, std::int64_t k, int iterations, std::uint64_t seed,
            ThreadPool* pool, std::vector<std::int32_t>& labels, RowMatrix& centres, JobContext* ctx,
            const std::string& what) {
  k = std::min(k, r);
  labels.assign(static_cast<std::size_t>(r), 0);
  centres.resize(k, d);
  if (k <= 1) {
    Eigen::Map<const RowMatrix> all(X, r, d);
    centres.row(0) = (all.cast<double>().colwise().sum() / static_cast<double>(r)).cast<float>();
    return;
  }
  {
    std::mt19937_64 rng(seed);
    std::vector<std::int64_t> idx(static_cast<std::size_t>(r));
    std::iota(idx.begin(), idx.end(), 0);
    for (std::int64_t i = 0; i < k; ++i) {
      std::uniform_int_distribution<std::int64_t> pick(i, r - 1);
      std::swap(idx[i], idx[pick(rng)]);
      centres.row(i) = Eigen::Map<const Eigen::RowVectorXf>(X + idx[i] * d, d);
    }
  }
  const std::int64_t chunk = 4096;
  const std::int64_t chunks = (r + chunk - 1) / chunk;
  std::vector<float> bestDist(static_cast<std::size_t>(r));
  // Every row to its nearest centre (and its squared distance), in row chunks.
  auto assignAll = [&] {
    const Eigen::VectorXf cn = centres.rowwise().squaredNorm();
    auto assign = [&](std::int64_t c, int) {
      const std::int64_t a = c * chunk, rows = std::min(chunk, r - a);
      Eigen::Map<const RowMatrix> x(X + a * d, rows, d);
      const RowMatrix dots = x * centres.transpose();
      for (std::int64_t i = 0; i < rows; ++i) {
        Eigen::Index best = 0;
        const float bd = (cn.transpose() - 2.0f * dots.row(i)).minCoeff(&best);
        labels[static_cast<std::size_t>(a + i)] = static_cast<std::int32_t>(best);
        bestDist[static_cast<std::size_t>(a + i)] = bd + x.row(i).squaredNorm();
      }
    };
    if (pool && chunks > 1) pool->parallelFor(chunks, assign);
    else
      for (std::int64_t c = 0; c < chunks; ++c) assign(c, 0);
  };
  for (int it = 0; it < iterations; ++it) {
    if (ctx) {
      ctx->checkCancelled();
      ctx->report(it, iterations, what);
    }
    assignAll();
    // New centres: the means (double sums); an empty one takes the worst-fitting row.
    Eigen::MatrixXd sums = Eigen::MatrixXd::Zero(k, d);
    std::vector<std::int64_t> counts(static_cast<std::size_t>(k), 0);
    for (std::int64_t i = 0; i < r; ++i) {
      const std::int32_t l = labels[static_cast<std::size_t>(i)];
      sums.row(l) += Eigen::Map<const Eigen::RowVectorXf>(X + i * d, d).cast<double>();
      ++counts[static_cast<std::size_t>(l)];
    }
    for (std::int64_t j = 0; j < k; ++j) {
      if (counts[static_cast<std::size_t>(j)] > 0) {
        centres.row(j) = (sums.row(j) / static_cast<double>(counts[static_cast<std::size_t>(j)])).cast<float>();
        continue;
      }
      const auto worst = std::max_element(bestDist.begin(), bestDist.end()) - bestDist.begin();
      centres.row(j) = Eigen::Map<const Eigen::RowVectorXf>(X + worst * d, d);
      bestDist[static_cast<std::size_t>(worst)] = 0;
    }
  }
  assignAll();  // the labels of the final centres
}

struct Merge {
  std::int64_t a, b;
  double height, size;
};

}  // namespace

WardLinkage microWardLinkage(const float* X, std::int64_t n, std::int64_t d, const MicroWardOptions& o, JobContext& ctx,
                             MicroWardStats* statsOut) {
  o.check();
  REEF_CHECK(X && n >= 2 && d >= 1, "micro-cluster Ward: needs at least 2 observations of at least 1 dimension (got ", n,
             " x ", d, ")");
  for (std::int64_t i = 0; i < n * d; ++i)
    if (!std::isfinite(X[i]))
      REEF_FAIL("ward linkage: observation ", i / d, " has ", std::isnan(X[i]) ? "a NaN" : "an infinite",
                " value in dimension ", i % d);
  const auto t0 = std::chrono::steady_clock::now();
  MicroWardStats stats;
  const std::int64_t m = std::min(n, o.microClusters > 0 ? o.microClusters : defaultMicroClusters(n));
  ThreadPool pool(o.numThreads);

  // 1. Coarse cells: k-means into cells of about cellSize points.
  const std::int64_t k1 = std::clamp<std::int64_t>((n + o.cellSize - 1) / o.cellSize, 1, m);
  std::vector<std::int32_t> coarse;
  RowMatrix coarseCentres;
  kmeans(X, n, d, k1, o.iterations, o.seed, &pool, coarse, coarseCentres, &ctx, "ward: coarse cells");
  std::vector<std::vector<std::int64_t>> cells(static_cast<std::size_t>(k1));
  for (std::int64_t i = 0; i < n; ++i) cells[static_cast<std::size_t>(coarse[static_cast<std::size_t>(i)])].push_back(i);
  cells.erase(std::remove_if(cells.begin(), cells.end(), [](const auto& c) { return c.empty(); }), cells.end());
  const auto C = static_cast<std::int64_t>(cells.size());
  stats.coarseCells = C;
  stats.secondsKmeans = since(t0);

  // 2. Exact Ward of each cell, cut into the cell's share of the m micro-clusters: the merges below
  // the cut are the micro-clusters' own (exact) dendrograms and go into the result as they are.
  // Cell c's internal merges get the ids n + offset[c] + r.
  const auto t1 = std::chrono::steady_clock::now();
  std::vector<std::int64_t> share(static_cast<std::size_t>(C)), offset(static_cast<std::size_t>(C) + 1, 0);
  for (std::int64_t c = 0; c < C; ++c) {
    const auto size = static_cast<std::int64_t>(cells[static_cast<std::size_t>(c)].size());
    share[static_cast<std::size_t>(c)] = std::clamp<std::int64_t>(std::llround(double(m) * double(size) / double(n)), 1, size);
    offset[static_cast<std::size_t>(c) + 1] = offset[static_cast<std::size_t>(c)] + size - share[static_cast<std::size_t>(c)];
  }
  const std::int64_t M = n - offset.back();  // micro-clusters in all
  std::vector<Merge> merges(static_cast<std::size_t>(n - 1));
  // Per micro-cluster (numbered cell by cell): its root id, the root's height, its members.
  std::vector<std::int64_t> firstMicro(static_cast<std::size_t>(C) + 1, 0);
  for (std::int64_t c = 0; c < C; ++c) firstMicro[static_cast<std::size_t>(c) + 1] = firstMicro[static_cast<std::size_t>(c)] + share[static_cast<std::size_t>(c)];
  std::vector<std::int64_t> root(static_cast<std::size_t>(M));
  std::vector<double> rootHeight(static_cast<std::size_t>(M), 0.0);
  std::vector<std::vector<std::int64_t>> members(static_cast<std::size_t>(M));
  {
    std::vector<std::vector<float>> buffers(static_cast<std::size_t>(pool.size()));
    WardOptions inner;
    inner.numThreads = 1;
    std::int64_t cellsDone = 0;
    const std::int64_t step = std::max<std::int64_t>(1, pool.size());
    for (std::int64_t from = 0; from < C; from += step) {
      ctx.checkCancelled();
      const std::int64_t to = std::min(C, from + step);
      pool.parallelFor(to - from, [&](std::int64_t item, int worker) {
        const std::int64_t c = from + item;
        const auto& rows = cells[static_cast<std::size_t>(c)];
        const auto s = static_cast<std::int64_t>(rows.size());
        const std::int64_t k = share[static_cast<std::size_t>(c)], micro0 = firstMicro[static_cast<std::size_t>(c)];
        if (s == 1) {
          root[static_cast<std::size_t>(micro0)] = rows[0];
          members[static_cast<std::size_t>(micro0)] = rows;
          return;
        }
        auto& buf = buffers[static_cast<std::size_t>(worker)];
        buf.resize(rows.size() * static_cast<std::size_t>(d));
        for (std::size_t i = 0; i < rows.size(); ++i)
          std::copy(X + rows[i] * d, X + (rows[i] + 1) * d, buf.begin() + static_cast<std::ptrdiff_t>(i) * d);
        SilentJobContext quiet;
        const WardLinkage z = wardLinkage(buf.data(), s, d, inner, quiet);
        const std::vector<std::int32_t> labels = cutToK(z, k);
        const std::int64_t base = n + offset[static_cast<std::size_t>(c)], internal = s - k;
        // The merges below the cut are rows 0 .. s-k-1 (cutToK undoes the last k-1).
        std::vector<std::int64_t> leafOf(static_cast<std::size_t>(s + internal));
        std::iota(leafOf.begin(), leafOf.begin() + s, 0);
        auto global = [&](double id) {
          const auto v = static_cast<std::int64_t>(id);
          return v < s ? rows[static_cast<std::size_t>(v)] : base + (v - s);
        };
        for (std::int64_t j = 0; j < k; ++j) root[static_cast<std::size_t>(micro0 + j)] = -1;
        for (std::int64_t r = 0; r < internal; ++r) {
          merges[static_cast<std::size_t>(offset[static_cast<std::size_t>(c)] + r)] = {global(z.a(r)), global(z.b(r)), z.height(r), z.size(r)};
          const auto leaf = leafOf[static_cast<std::size_t>(z.a(r))];
          leafOf[static_cast<std::size_t>(s + r)] = leaf;
          const std::int64_t g = micro0 + labels[static_cast<std::size_t>(leaf)];
          root[static_cast<std::size_t>(g)] = base + r;  // rows ascend: the last one is the root
          rootHeight[static_cast<std::size_t>(g)] = z.height(r);
        }
        for (std::int64_t i = 0; i < s; ++i) {
          const std::int64_t g = micro0 + labels[static_cast<std::size_t>(i)];
          members[static_cast<std::size_t>(g)].push_back(rows[static_cast<std::size_t>(i)]);
          if (root[static_cast<std::size_t>(g)] < 0) root[static_cast<std::size_t>(g)] = rows[static_cast<std::size_t>(i)];  // a single point
        }
      });
      cellsDone = to;
      ctx.report(cellsDone, C, "ward: inside the cells");
    }
  }
  stats.microClusters = M;
  for (const auto& g : members) stats.largestMicro = std::max<std::int64_t>(stats.largestMicro, static_cast<std::int64_t>(g.size()));
  stats.secondsInner = since(t1);

  // 3. Exact weighted Ward of the micro-cluster centroids.
  const auto t2 = std::chrono::steady_clock::now();
  if (M > 1) {
    std::vector<float> centroids(static_cast<std::size_t>(M * d));
    std::vector<double> weights(static_cast<std::size_t>(M));
    pool.parallelFor(M, [&](std::int64_t g, int) {
      const auto& rows = members[static_cast<std::size_t>(g)];
      std::vector<double> sum(static_cast<std::size_t>(d), 0.0);
      for (auto r : rows)
        for (std::int64_t j = 0; j < d; ++j) sum[static_cast<std::size_t>(j)] += X[r * d + j];
      for (std::int64_t j = 0; j < d; ++j)
        centroids[static_cast<std::size_t>(g * d + j)] = static_cast<float>(sum[static_cast<std::size_t>(j)] / double(rows.size()));
      weights[static_cast<std::size_t>(g)] = static_cast<double>(rows.size());
    });
    WardOptions top;
    top.numThreads = o.numThreads;
    const WardLinkage z = wardLinkageWeighted(centroids.data(), weights.data(), M, d, top, ctx);
    const std::int64_t base = n + (n - M);
    std::vector<double> nodeHeight(static_cast<std::size_t>(M - 1), 0.0);
    auto global = [&](double id) {
      const auto v = static_cast<std::int64_t>(id);
      return v < M ? root[static_cast<std::size_t>(v)] : base + (v - M);
    };
    auto heightOfNode = [&](double id) {
      const auto v = static_cast<std::int64_t>(id);
      return v < M ? rootHeight[static_cast<std::size_t>(v)] : nodeHeight[static_cast<std::size_t>(v - M)];
    };
    for (std::int64_t r = 0; r < z.rows(); ++r) {
      // A merge is never below its children (the clusters inside a micro-cluster can be wider than
      // the distance between two micro-clusters).
      const double h = std::max({z.height(r), heightOfNode(z.a(r)), heightOfNode(z.b(r))});
      nodeHeight[static_cast<std::size_t>(r)] = h;
      merges[static_cast<std::size_t>(n - M + r)] = {global(z.a(r)), global(z.b(r)), h, z.size(r)};
    }
  }
  stats.secondsTop = since(t2);

  // SciPy's order: by height, children (made earlier) before parents at equal heights.
  std::vector<std::int64_t> order(static_cast<std::size_t>(n - 1));
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::int64_t x, std::int64_t y) {
    return merges[static_cast<std::size_t>(x)].height < merges[static_cast<std::size_t>(y)].height;
  });
  std::vector<std::int64_t> label(static_cast<std::size_t>(n - 1));
  for (std::int64_t r = 0; r < n - 1; ++r) label[static_cast<std::size_t>(order[static_cast<std::size_t>(r)])] = n + r;
  auto relabel = [&](std::int64_t id) { return id < n ? id : label[static_cast<std::size_t>(id - n)]; };
  WardLinkage out;
  out.n = n;
  out.z.resize(static_cast<std::size_t>(4 * (n - 1)));
  for (std::int64_t r = 0; r < n - 1; ++r) {
    const Merge& mg = merges[static_cast<std::size_t>(order[static_cast<std::size_t>(r)])];
    const std::int64_t a = relabel(mg.a), b = relabel(mg.b);
    out.z[static_cast<std::size_t>(4 * r)] = static_cast<double>(std::min(a, b));
    out.z[static_cast<std::size_t>(4 * r + 1)] = static_cast<double>(std::max(a, b));
    out.z[static_cast<std::size_t>(4 * r + 2)] = mg.height;
    out.z[static_cast<std::size_t>(4 * r + 3)] = mg.size;
  }
  ctx.report(n - 1, n - 1, "ward");
  stats.secondsTotal = since(t0);
  if (statsOut) *statsOut = stats;
  return out;
}

}  // namespace reef
