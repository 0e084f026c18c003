#include "core/cluster/cut.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/util/error.h"

namespace reef {
namespace {

class UnionFind {
 public:
  explicit UnionFind(std::int64_t n) : m_parent(static_cast<std::size_t>(n)) {
    std::iota(m_parent.begin(), m_parent.end(), 0);
  }
  std::int64_t find(std::int64_t x) {
    while (m_parent[x] != x) {
      m_parent[x] = m_parent[m_parent[x]];
      x = m_parent[x];
    }
    return x;
  }
  void unite(std::int64_t a, std::int64_t b) {
    a = find(a);
    b = find(b);
    if (a != b) m_parent[std::max(a, b)] = std::min(a, b);
  }

 private:
  std::vector<std::int64_t> m_parent;
};

// Leaves under each cluster id are united by walking the rows: row i joins the representative
// leaves of its two children. rep[id] = one leaf of cluster id.
std::vector<std::int32_t> labelsFromRows(const double* z, std::int64_t n, const std::vector<char>& apply) {
  UnionFind uf(n);
  std::vector<std::int64_t> rep(static_cast<std::size_t>(2 * n - 1));
  std::iota(rep.begin(), rep.begin() + n, 0);
  for (std::int64_t i = 0; i < n - 1; ++i) {
    const auto a = static_cast<std::int64_t>(z[4 * i]), b = static_cast<std::int64_t>(z[4 * i + 1]);
    rep[n + i] = rep[a];
    if (apply[i]) uf.unite(rep[a], rep[b]);
  }
  std::vector<std::int32_t> labels(static_cast<std::size_t>(n));
  std::vector<std::int32_t> rootLabel(static_cast<std::size_t>(n), -1);
  std::int32_t next = 0;
  for (std::int64_t i = 0; i < n; ++i) {
    const std::int64_t r = uf.find(i);
    if (rootLabel[r] < 0) rootLabel[r] = next++;
    labels[i] = rootLabel[r];
  }
  return labels;
}

}  // namespace

void checkLinkage(const double* z, std::int64_t n) {
  REEF_CHECK(n >= 1, "linkage: needs at least 1 observation, got ", n);
  REEF_CHECK(n == 1 || z != nullptr, "linkage: no rows (null pointer)");
  std::vector<double> size(static_cast<std::size_t>(2 * n - 1), 1.0);
  std::vector<char> used(static_cast<std::size_t>(2 * n - 1), 0);
  for (std::int64_t i = 0; i < n - 1; ++i) {
    const double* r = z + 4 * i;
    for (int c = 0; c < 2; ++c) {
      REEF_CHECK(r[c] == std::floor(r[c]) && r[c] >= 0 && r[c] < static_cast<double>(n + i), "linkage row ", i,
                 ": child ", r[c], " is not an existing cluster (0..", n + i - 1, ")");
      const auto id = static_cast<std::size_t>(r[c]);
      REEF_CHECK(!used[id], "linkage row ", i, ": cluster ", id, " is merged twice");
      used[id] = 1;
    }
    REEF_CHECK(r[0] != r[1], "linkage row ", i, ": merges cluster ", r[0], " with itself");
    REEF_CHECK(std::isfinite(r[2]) && r[2] >= 0, "linkage row ", i, ": bad height ", r[2]);
    const double s = size[static_cast<std::size_t>(r[0])] + size[static_cast<std::size_t>(r[1])];
    REEF_CHECK(r[3] == s, "linkage row ", i, ": size ", r[3], " is not the children's sum ", s);
    size[static_cast<std::size_t>(n + i)] = s;
  }
}

std::vector<std::int32_t> cutToK(const double* z, std::int64_t n, std::int64_t k) {
  REEF_CHECK(k >= 1 && k <= n, "cut: the number of clusters must be 1..", n, ", got ", k);
  checkLinkage(z, n);
  std::vector<char> apply(static_cast<std::size_t>(n > 1 ? n - 1 : 0), 0);
  for (std::int64_t i = 0; i < n - k; ++i) apply[static_cast<std::size_t>(i)] = 1;
  return labelsFromRows(z, n, apply);
}

std::vector<std::int32_t> cutAtHeight(const double* z, std::int64_t n, double h) {
  REEF_CHECK(!std::isnan(h), "cut: the height is NaN");
  checkLinkage(z, n);
  // the largest height in each subtree (fcluster's "MD" for the distance criterion)
  std::vector<double> maxHeight(static_cast<std::size_t>(2 * n - 1), 0.0);
  std::vector<char> apply(static_cast<std::size_t>(n > 1 ? n - 1 : 0), 0);
  for (std::int64_t i = 0; i < n - 1; ++i) {
    const double* r = z + 4 * i;
    const double md = std::max({r[2], maxHeight[static_cast<std::size_t>(r[0])], maxHeight[static_cast<std::size_t>(r[1])]});
    maxHeight[static_cast<std::size_t>(n + i)] = md;
    apply[static_cast<std::size_t>(i)] = md <= h;
  }
  return labelsFromRows(z, n, apply);
}

std::vector<std::int32_t> cutToK(const WardLinkage& linkage, std::int64_t k) {
  return cutToK(linkage.z.data(), linkage.n, k);
}

std::vector<std::int32_t> cutAtHeight(const WardLinkage& linkage, double h) {
  return cutAtHeight(linkage.z.data(), linkage.n, h);
}

}  // namespace reef
