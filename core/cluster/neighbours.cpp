#include "core/cluster/neighbours.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>
#include <new>

#include "core/util/error.h"

namespace reef::cluster_internal {

template <typename T>
AlignedArray<T>::AlignedArray(std::int64_t count) {
  const std::size_t bytes = ((static_cast<std::size_t>(count) * sizeof(T) + 63) / 64) * 64;
  void* p = std::aligned_alloc(64, bytes == 0 ? 64 : bytes);
  if (!p) throw std::bad_alloc();
  m_data.reset(static_cast<T*>(p));
}
template class AlignedArray<float>;
template class AlignedArray<double>;

namespace {
constexpr int kBlockQ = 60;   // queries per screening block (60 x d floats stay in L2; 4 | 60, 3 | 60, 6 | 60)
constexpr int kBlockC = 252;  // candidates per dot tile (a multiple of the kernels' 3 and 6 columns)
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr float kInfF = std::numeric_limits<float>::infinity();

float roundDown(double v) {
  float f = static_cast<float>(v);
  if (static_cast<double>(f) > v) f = std::nextafter(f, -kInfF);
  return f;
}
float roundUp(double v) {
  float f = static_cast<float>(v);
  if (static_cast<double>(f) < v) f = std::nextafter(f, kInfF);
  return f;
}
}  // namespace

void NeighbourIndex::QueryState::reset(std::size_t k) {
  heap.clear();
  cands.clear();
  tau = kInfF;
  limit = 2 * k + 64;
  evals = 0;
}

void NeighbourIndex::offer(QueryState& st, std::int64_t q, double lb, double ub, std::int64_t c) {
  const std::size_t k = static_cast<std::size_t>(m_k);
  st.cands.push_back({roundDown(lb), static_cast<std::int32_t>(c)});
  const float u = roundUp(ub);
  if (st.heap.size() < k) {
    st.heap.push_back(u);
    std::push_heap(st.heap.begin(), st.heap.end());
    if (st.heap.size() == k) st.tau = st.heap.front();
  } else if (u < st.tau) {
    std::pop_heap(st.heap.begin(), st.heap.end());
    st.heap.back() = u;
    std::push_heap(st.heap.begin(), st.heap.end());
    st.tau = st.heap.front();
  }
  if (st.cands.size() > st.limit) compact(st, q);
}

// Drops the candidates the tightened tau excludes. When that frees little, the screening cannot
// tell the candidates apart (near-duplicates far from the centre: the float error exceeds their
// distances), so settle them exactly: every candidate whose bound is <= tau is in the buffer
// (candidates with ub <= tau have lb <= tau), the heap's entries among them, so the k smallest
// exact values give a tau no larger than before and the buffer invariant holds for it.
void NeighbourIndex::compact(QueryState& st, std::int64_t q) {
  const std::size_t k = static_cast<std::size_t>(m_k);
  auto dropAbove = [&st](float t) {
    st.cands.erase(std::remove_if(st.cands.begin(), st.cands.end(), [t](const Cand& x) { return x.lb > t; }),
                   st.cands.end());
  };
  dropAbove(st.tau);
  if (st.cands.size() <= st.limit / 2) return;
  if (st.cands.size() >= k) {
    std::vector<float> ub;
    ub.reserve(st.cands.size());
    for (Cand& c : st.cands) {
      const double e = ward2(q, c.slot);
      c.lb = roundDown(e);
      ub.push_back(roundUp(e));
    }
    st.evals += static_cast<std::int64_t>(st.cands.size());
    std::nth_element(ub.begin(), ub.begin() + static_cast<std::ptrdiff_t>(k - 1), ub.end());
    ub.resize(k);
    std::make_heap(ub.begin(), ub.end());
    st.heap = std::move(ub);
    st.tau = st.heap.front();
    dropAbove(st.tau);
  }
  if (st.cands.size() > st.limit / 2) st.limit *= 2;  // exact ties: keep the work amortised
}

NeighbourIndex::NeighbourIndex(std::int64_t capacity, std::int64_t d, int k, ThreadPool& pool)
    : m_pool(pool), m_kern(kernels()), m_capacity(capacity), m_d(d), m_k(k) {
  REEF_CHECK(capacity >= 1 && d >= 1 && k >= 1, "neighbour index: bad sizes");
  m_dp = ((d + kPad - 1) / kPad) * kPad;
  m_cd = AlignedArray<double>(capacity * m_dp);
  m_cf = AlignedArray<float>(capacity * m_dp);
  const auto cap = static_cast<std::size_t>(capacity);
  m_norm2.resize(cap);
  m_size.resize(cap);
  m_invSize.resize(cap);
  m_h.resize(cap);
  m_g.resize(cap);
  m_id.resize(cap);
  m_listId.resize(cap * static_cast<std::size_t>(k));
  m_listD2.resize(cap * static_cast<std::size_t>(k));
  m_listLen.assign(cap, 0);
  m_bound.assign(cap, kInf);
  m_nn.assign(cap, -1);
  m_nnD2.assign(cap, kInf);
  m_buffers.resize(static_cast<std::size_t>(pool.size()));

  // Screening error (Higham's gamma_h = h u / (1 - h u), u = 2^-24): rounding q and c to float
  // changes q.c by at most (2u + u^2)|q||c|; the float sums add gamma_h (1 + u)^2 |q||c|; s = |q|^2 +
  // |c|^2 - 2 q.c doubles that. The double norms, the double arithmetic of the screening and the
  // exact formula itself err by a few (d + 8) 2^-53 (|q|^2 + |c|^2); float products below the
  // normal range lose up to 2^-149 each. 1% on top covers the arithmetic of the bound itself.
  const double u = std::ldexp(1.0, -24);
  const double h = static_cast<double>(m_kern.roundingDepth(d));
  const double gamma = h * u / (1.0 - h * u);
  m_errScale = 1.01 * 2.0 * (gamma * (1 + u) * (1 + u) + 2.01 * u);
  m_errNorm = 4.0 * (static_cast<double>(d) + 8.0) * std::ldexp(1.0, -53);
  m_errAbs = 4.0 * (static_cast<double>(d) + 8.0) * std::ldexp(1.0, -126);
}

NeighbourIndex::WorkerBuffers& NeighbourIndex::buffers(int worker) {
  WorkerBuffers& buf = m_buffers[static_cast<std::size_t>(worker)];
  if (!buf.q.data()) {
    buf.q = AlignedArray<float>(kBlockQ * m_dp);
    buf.tile = AlignedArray<float>(kBlockQ * kBlockC);
    buf.idx.resize(kBlockC);
    buf.t.resize(kBlockC);
    buf.tau.resize(kBlockQ);
  }
  return buf;
}

void NeighbourIndex::refresh(std::int64_t s) {
  const double* src = m_cd.data() + s * m_dp;
  float* dst = m_cf.data() + s * m_dp;
  double n2 = 0;
  for (std::int64_t k = 0; k < m_dp; ++k) {
    dst[k] = static_cast<float>(src[k]);
    n2 += src[k] * src[k];
  }
  m_norm2[s] = n2;
  m_invSize[s] = 1.0 / m_size[s];
  m_h[s] = n2 * (1.0 - m_errNorm) - 0.5 * m_errAbs;
  m_g[s] = std::sqrt(m_errScale * n2);
}

std::int64_t NeighbourIndex::append(const double* centroid, double size, std::int32_t id) {
  REEF_CHECK(m_active < m_capacity, "neighbour index: full");
  const std::int64_t s = m_active++;
  double* dst = m_cd.data() + s * m_dp;
  std::memcpy(dst, centroid, static_cast<std::size_t>(m_d) * sizeof(double));
  std::fill(dst + m_d, dst + m_dp, 0.0);
  m_size[s] = size;
  m_id[s] = id;
  m_listLen[s] = 0;
  m_bound[s] = kInf;
  m_nn[s] = -1;
  m_nnD2[s] = kInf;
  refresh(s);
  return s;
}

void NeighbourIndex::setMerged(std::int64_t dst, std::int64_t a, std::int64_t b, std::int32_t id) {
  const double na = m_size[a], nb = m_size[b], n = na + nb;
  const double fa = na / n, fb = nb / n;
  const double* ra = m_cd.data() + a * m_dp;
  const double* rb = m_cd.data() + b * m_dp;
  double* r = m_cd.data() + dst * m_dp;
  for (std::int64_t k = 0; k < m_dp; ++k) r[k] = fa * ra[k] + fb * rb[k];
  m_size[dst] = n;
  m_id[dst] = id;
  refresh(dst);
}

void NeighbourIndex::moveSlot(std::int64_t from, std::int64_t to) {
  if (from == to) return;
  const auto dp = static_cast<std::size_t>(m_dp);
  std::memcpy(m_cd.data() + to * m_dp, m_cd.data() + from * m_dp, dp * sizeof(double));
  std::memcpy(m_cf.data() + to * m_dp, m_cf.data() + from * m_dp, dp * sizeof(float));
  m_norm2[to] = m_norm2[from];
  m_size[to] = m_size[from];
  m_invSize[to] = m_invSize[from];
  m_h[to] = m_h[from];
  m_g[to] = m_g[from];
  m_id[to] = m_id[from];
  std::copy_n(listIds(from), m_k, listIds(to));
  std::copy_n(listWard2(from), m_k, listWard2(to));
  m_listLen[to] = m_listLen[from];
  m_bound[to] = m_bound[from];
  m_nn[to] = m_nn[from];
  m_nnD2[to] = m_nnD2[from];
}

// The candidates flagged by a screening kernel (slots base + idx[j], t = |q - c|^2 - e) go to the
// query's state with their ward2 bounds: lb = w t, ub = w (t + 2e), w = 2 / (1/nq + 1/nc).
void NeighbourIndex::offerFlagged(QueryState& st, std::int64_t q, std::int64_t base, int count,
                                  const WorkerBuffers& buf, std::int64_t self) {
  const double nq = m_norm2[q], gq = m_g[q], iq = m_invSize[q];
  for (int j = 0; j < count; ++j) {
    const std::int64_t c = base + buf.idx[j];
    if (c == self) continue;
    const double w = 2.0 / (iq + m_invSize[c]);
    const double e = gq * m_g[c] + m_errNorm * (nq + m_norm2[c]) + m_errAbs;
    const double lb = w * buf.t[j];
    if (lb > static_cast<double>(st.tau)) continue;
    offer(st, q, lb, w * (buf.t[j] + 2.0 * e), c);
  }
}

void NeighbourIndex::scanBlock(const std::int64_t* qslots, int nq, std::int64_t c0, std::int64_t c1,
                               QueryState* states, std::int64_t stride, WorkerBuffers& buf) {
  const std::int64_t dp = m_dp;
  for (int i = 0; i < nq; ++i)
    std::memcpy(buf.q.data() + i * dp, m_cf.data() + qslots[i] * dp, static_cast<std::size_t>(dp) * sizeof(float));
  for (std::int64_t cb = c0; cb < c1; cb += kBlockC) {
    const int nc = static_cast<int>(std::min<std::int64_t>(kBlockC, c1 - cb));
    m_kern.dotTile(buf.q.data(), nq, m_cf.data() + cb * dp, nc, dp, buf.tile.data(), kBlockC);
    for (int i = 0; i < nq; ++i) {
      QueryState& st = states[i * stride];
      const std::int64_t q = qslots[i];
      const int count = m_kern.screenRow(buf.tile.data() + static_cast<std::int64_t>(i) * kBlockC, nc,
                                         m_h.data() + cb, m_g.data() + cb, m_invSize.data() + cb, m_h[q], m_g[q],
                                         m_invSize[q], static_cast<double>(st.tau), buf.idx.data(), buf.t.data());
      if (count > 0) offerFlagged(st, q, cb, count, buf, q);
    }
  }
}

void NeighbourIndex::finish(std::int64_t q, QueryState* states, std::int64_t nRanges,
                            WorkerBuffers& buf, std::int64_t& evals) {
  const std::size_t k = static_cast<std::size_t>(m_k);
  buf.ubs.clear();
  for (std::int64_t r = 0; r < nRanges; ++r)
    buf.ubs.insert(buf.ubs.end(), states[r].heap.begin(), states[r].heap.end());
  double tau = kInf;
  if (buf.ubs.size() >= k) {
    std::nth_element(buf.ubs.begin(), buf.ubs.begin() + static_cast<std::ptrdiff_t>(k - 1), buf.ubs.end());
    tau = static_cast<double>(buf.ubs[k - 1]);
  }
  // Every candidate whose lower bound is <= tau (the k-th smallest upper bound) gets its exact
  // value; all others are farther than tau, and so farther than the k nearest.
  buf.exact.clear();
  for (std::int64_t r = 0; r < nRanges; ++r) {
    for (const Cand& c : states[r].cands) {
      if (static_cast<double>(c.lb) <= tau) buf.exact.emplace_back(ward2(q, c.slot), c.slot);
    }
  }
  evals += static_cast<std::int64_t>(buf.exact.size());
  for (std::int64_t r = 0; r < nRanges; ++r) evals += states[r].evals;
  const std::size_t keep = std::min(buf.exact.size(), k + 1);
  std::partial_sort(buf.exact.begin(), buf.exact.begin() + static_cast<std::ptrdiff_t>(keep), buf.exact.end());
  const std::size_t len = std::min(buf.exact.size(), k);
  double bound = tau;
  if (buf.exact.size() > k) bound = std::min(bound, buf.exact[k].first);
  std::int32_t* ids = listIds(q);
  double* d2 = listWard2(q);
  for (std::size_t j = 0; j < len; ++j) {
    ids[j] = m_id[buf.exact[j].second];
    d2[j] = buf.exact[j].first;
  }
  m_listLen[q] = static_cast<std::int32_t>(len);
  // A relative margin far below any reported precision absorbs the last-bit differences between
  // the screening arithmetic and the exact formula.
  m_bound[q] = bound * (1.0 - 1e-12);
  if (len > 0) {
    m_nn[q] = ids[0];
    m_nnD2[q] = d2[0];
  } else {
    m_nn[q] = -1;
    m_nnD2[q] = kInf;
  }
}

void NeighbourIndex::finishAll(const std::vector<std::int64_t>& queries, std::int64_t nRanges) {
  const auto nQ = static_cast<std::int64_t>(queries.size());
  std::vector<std::int64_t> evals(static_cast<std::size_t>(m_pool.size()), 0);
  constexpr std::int64_t kFinishChunk = 16;
  m_pool.parallelFor((nQ + kFinishChunk - 1) / kFinishChunk, [&](std::int64_t item, int worker) {
    const std::int64_t end = std::min(nQ, (item + 1) * kFinishChunk);
    for (std::int64_t i = item * kFinishChunk; i < end; ++i)
      finish(queries[static_cast<std::size_t>(i)], m_states.data() + i * nRanges, nRanges, buffers(worker),
             evals[static_cast<std::size_t>(worker)]);
  });
  stats.queries += nQ;
  for (auto e : evals) stats.exactEvals += e;
}

bool NeighbourIndex::search(const std::vector<std::int64_t>& queries, const JobContext* ctx) {
  const auto nQ = static_cast<std::int64_t>(queries.size());
  if (nQ == 0) return true;
  const std::int64_t m = m_active;
  const std::int64_t nQB = (nQ + kBlockQ - 1) / kBlockQ;
  const std::int64_t T = m_pool.size();
  // Few queries: split the candidates instead, so that every thread has work.
  std::int64_t nR = 1;
  if (nQB < 2 * T) nR = std::max<std::int64_t>(1, std::min<std::int64_t>((2 * T + nQB - 1) / nQB, m / 1024));
  const std::int64_t rangeLen = (m + nR - 1) / nR;

  m_states.resize(static_cast<std::size_t>(nQ * nR));
  for (auto& st : m_states) st.reset(static_cast<std::size_t>(m_k));
  m_pool.parallelFor(nQB * nR, [&](std::int64_t item, int worker) {
    if (ctx && ctx->cancelled()) return;
    const std::int64_t qb = item / nR, r = item % nR;
    const std::int64_t q0 = qb * kBlockQ;
    const int nq = static_cast<int>(std::min<std::int64_t>(kBlockQ, nQ - q0));
    const std::int64_t c0 = r * rangeLen, c1 = std::min(m, c0 + rangeLen);
    if (c0 >= c1) return;
    scanBlock(queries.data() + q0, nq, c0, c1, m_states.data() + q0 * nR + r, nR, buffers(worker));
  });
  if (ctx && ctx->cancelled()) return false;
  finishAll(queries, nR);
  stats.pairs += nQ * m;
  return true;
}

bool NeighbourIndex::searchAll(JobContext* ctx, const char* text) {
  const std::int64_t m = m_active;
  const std::int64_t nb = (m + kBlockQ - 1) / kBlockQ;
  const std::int64_t dp = m_dp;
  m_states.resize(static_cast<std::size_t>(m));
  for (auto& st : m_states) st.reset(static_cast<std::size_t>(m_k));
  std::unique_ptr<std::mutex[]> locks(new std::mutex[static_cast<std::size_t>(nb)]);
  // Band I: the tiles (I, J), J >= I, of 64 x 64 slots. A tile's rows go to the states of block I,
  // its columns to those of block J, each under its block's lock (never two at once). On diagonal
  // tiles rows take the partners after them and columns those before them.
  const double totalTiles = static_cast<double>(nb) * static_cast<double>(nb + 1) / 2;
  std::atomic<std::int64_t> tilesDone{0};
  m_pool.parallelFor(nb, [&](std::int64_t I, int worker) {
    if (ctx && ctx->cancelled()) return;
    WorkerBuffers& buf = buffers(worker);
    const float* tile = buf.tile.data();
    const std::int64_t r0 = I * kBlockQ;
    const int nr = static_cast<int>(std::min<std::int64_t>(kBlockQ, m - r0));
    for (std::int64_t J = I; J < nb; ++J) {
      const std::int64_t c0 = J * kBlockQ;
      const int nc = static_cast<int>(std::min<std::int64_t>(kBlockQ, m - c0));
      m_kern.dotTile(m_cf.data() + r0 * dp, nr, m_cf.data() + c0 * dp, nc, dp, buf.tile.data(), kBlockQ);
      auto rows = [&] {
        for (int i = 0; i < nr; ++i) {
          const std::int64_t q = r0 + i;
          QueryState& st = m_states[static_cast<std::size_t>(q)];
          const int off = I == J ? i + 1 : 0;
          const int count = m_kern.screenRow(tile + i * kBlockQ + off, nc - off, m_h.data() + c0 + off,
                                             m_g.data() + c0 + off, m_invSize.data() + c0 + off, m_h[q], m_g[q],
                                             m_invSize[q], static_cast<double>(st.tau), buf.idx.data(), buf.t.data());
          if (count > 0) offerFlagged(st, q, c0 + off, count, buf, -1);
        }
      };
      auto cols = [&] {
        float* tau = buf.tau.data();
        for (int j = 0; j < nc; ++j) tau[j] = m_states[static_cast<std::size_t>(c0 + j)].tau;
        for (int i = 0; i < nr; ++i) {
          const std::int64_t p = r0 + i;  // the partner offered to column states
          const int off = I == J ? i + 1 : 0;
          const int count = m_kern.screenCols(tile + i * kBlockQ + off, nc - off, m_h.data() + c0 + off,
                                              m_g.data() + c0 + off, m_invSize.data() + c0 + off, tau + off, m_h[p],
                                              m_g[p], m_invSize[p], buf.idx.data(), buf.t.data());
          for (int f = 0; f < count; ++f) {
            const std::int64_t c = c0 + off + buf.idx[f];
            QueryState& st = m_states[static_cast<std::size_t>(c)];
            const double w = 2.0 / (m_invSize[c] + m_invSize[p]);
            const double e = m_g[c] * m_g[p] + m_errNorm * (m_norm2[c] + m_norm2[p]) + m_errAbs;
            const double lb = w * buf.t[f];
            if (lb > static_cast<double>(st.tau)) continue;
            offer(st, c, lb, w * (buf.t[f] + 2.0 * e), p);
            tau[c - c0] = st.tau;
          }
        }
      };
      if (I == J) {
        std::lock_guard<std::mutex> lock(locks[static_cast<std::size_t>(I)]);
        rows();
        cols();
      } else {
        {
          std::lock_guard<std::mutex> lock(locks[static_cast<std::size_t>(I)]);
          rows();
        }
        std::lock_guard<std::mutex> lock(locks[static_cast<std::size_t>(J)]);
        cols();
      }
      if (ctx && ((J - I) & 15) == 15 && ctx->cancelled()) return;
    }
    const std::int64_t done = tilesDone.fetch_add(nb - I) + (nb - I);
    if (worker == 0 && ctx)
      ctx->report(static_cast<std::int64_t>(static_cast<double>(m) * static_cast<double>(done) / totalTiles), m, text);
  });
  if (ctx && ctx->cancelled()) return false;
  std::vector<std::int64_t> all(static_cast<std::size_t>(m));
  for (std::int64_t s = 0; s < m; ++s) all[static_cast<std::size_t>(s)] = s;
  finishAll(all, 1);
  stats.pairs += m * (m - 1) / 2;
  return true;
}

}  // namespace reef::cluster_internal
