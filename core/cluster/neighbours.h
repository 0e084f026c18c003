#pragma once
// Internal to core/cluster: the centroids of the active clusters and an exact nearest-neighbour
// search under the Ward distance, shared by wardLinkage() and mergeSuggestions(). Not part of the
// module's API.
//
// Ward distance (SciPy's convention): D(a, b) = sqrt(2 na nb / (na + nb)) * |ca - cb|. Everything
// here works on D^2 ("ward2"), which orders pairs the same way.
//
// Storage: the active clusters occupy slots [0, active()), each with its centroid twice, in double
// (the exact values; every reported distance is computed from these) and rounded to float (for a
// fast screening GEMM), its squared norm, size and the caller's cluster id, plus a list of up to k
// neighbours with exact ward2 values and a lower bound on ward2 to every active cluster not covered
// by the list (see ward.cpp for how the lists stay valid across merges).
//
// search() screens all candidates of a block of queries with a float dot-product tile
// (|q - c|^2 = |q|^2 + |c|^2 - 2 q.c, with a rigorous bound on the float rounding error), then
// recomputes ward2 exactly, in double, for every candidate whose lower bound could still place it
// among the k nearest. The result is exact (up to double rounding of the exact formula), also for
// near-duplicate points whose screened values are pure cancellation noise.

#include <cstdint>
#include <cstdlib>
#include <memory>
#include <vector>

#include "core/cluster/kernels.h"
#include "core/cluster/parallel.h"
#include "core/util/job.h"

namespace reef::cluster_internal {

// 64-byte aligned, uninitialised storage (pages are only touched when written).
template <typename T>
class AlignedArray {
 public:
  AlignedArray() = default;
  explicit AlignedArray(std::int64_t count);
  T* data() { return m_data.get(); }
  const T* data() const { return m_data.get(); }

 private:
  struct Free {
    void operator()(T* p) const { std::free(p); }
  };
  std::unique_ptr<T, Free> m_data;
};

struct SearchStats {
  std::int64_t queries = 0;      // full searches (one per query)
  std::int64_t exactEvals = 0;   // exact ward2 evaluations during searches
  std::int64_t pairs = 0;        // screened (query, candidate) pairs
};

class NeighbourIndex {
 public:
  // Room for `capacity` clusters of dimension d; lists of k neighbours (k >= 1).
  NeighbourIndex(std::int64_t capacity, std::int64_t d, int k, ThreadPool& pool);

  std::int64_t d() const { return m_d; }
  std::int64_t dp() const { return m_dp; }
  int k() const { return m_k; }
  std::int64_t active() const { return m_active; }
  const Kernels& kernelSet() const { return m_kern; }

  // Appends a cluster at slot active() and returns the slot. centroid: d values. The caller centres
  // the data (the screening error grows with |centroid|) and scales it to a maximal magnitude near
  // 1 (so that float products neither overflow nor lose precision to underflow).
  std::int64_t append(const double* centroid, double size, std::int32_t id);
  // Slot `dst` becomes the merge of slots a and b (size-weighted mean, sizes added); dst may be a or b.
  void setMerged(std::int64_t dst, std::int64_t a, std::int64_t b, std::int32_t id);
  // Copies everything of slot `from` (centroid, size, id, list) to slot `to`.
  void moveSlot(std::int64_t from, std::int64_t to);
  // Drops the slots [m, active()).
  void shrink(std::int64_t m) { m_active = m; }

  // Exact ward2 between two slots (symmetric bit for bit).
  double ward2(std::int64_t a, std::int64_t b) const {
    const double sa = m_size[a], sb = m_size[b];
    return (2.0 * sa * sb / (sa + sb)) * m_kern.sqDist(row(a), row(b), m_dp);
  }

  std::int32_t id(std::int64_t s) const { return m_id[s]; }
  double size(std::int64_t s) const { return m_size[s]; }
  const double* row(std::int64_t s) const { return m_cd.data() + s * m_dp; }

  // Neighbour list of a slot: ids and exact ward2, len() entries, unordered.
  std::int32_t* listIds(std::int64_t s) { return m_listId.data() + s * m_k; }
  double* listWard2(std::int64_t s) { return m_listD2.data() + s * m_k; }
  std::int32_t& listLen(std::int64_t s) { return m_listLen[s]; }
  // Lower bound of ward2 to every active cluster not covered by the list (+inf: none).
  double& bound(std::int64_t s) { return m_bound[s]; }
  // The nearest neighbour (an id) and its ward2.
  std::int32_t& nn(std::int64_t s) { return m_nn[s]; }
  double& nnWard2(std::int64_t s) { return m_nnD2[s]; }

  // Full search over all active slots for every query slot: fills its list with the k nearest
  // (exact; ties broken by slot), its bound and its nearest neighbour. Returns false, leaving the
  // queries' lists unspecified, if ctx (may be null) was cancelled meanwhile.
  bool search(const std::vector<std::int64_t>& queries, const JobContext* ctx);
  // The same for every active slot at once, computing each pair's screening product once (half
  // the work of search() over all slots). Progress goes to ctx->report(done, active(), text) from
  // the calling thread.
  bool searchAll(JobContext* ctx, const char* text);

  SearchStats stats;

 private:
  // Screening state of one query. Bounds are kept in float, rounded outwards (lb down, ub up), so
  // every comparison stays conservative.
  struct Cand {
    float lb;
    std::int32_t slot;
  };
  struct QueryState {
    std::vector<float> heap;  // max-heap of the k smallest upper bounds seen
    std::vector<Cand> cands;  // every candidate whose lower bound was <= the k-th upper bound then
    float tau;                // heap top once it holds k values, +inf before
    std::size_t limit;        // compact cands beyond this size
    std::int64_t evals;       // exact evaluations made while compacting
    void reset(std::size_t k);
  };
  struct WorkerBuffers {
    AlignedArray<float> q;     // gathered query rows
    AlignedArray<float> tile;  // dot products
    std::vector<int> idx;      // flagged candidates of one tile row
    std::vector<double> t;
    std::vector<float> tau;    // column states' tau (searchAll)
    std::vector<std::pair<double, std::int32_t>> exact;
    std::vector<float> ubs;
  };

  void refresh(std::int64_t s);  // float copy and norms of slot s from its double centroid
  void offerFlagged(QueryState& st, std::int64_t q, std::int64_t base, int count, const WorkerBuffers& buf,
                    std::int64_t self);
  // Offers candidate slot c with ward2 bounds [lb, ub] to query q's state.
  void offer(QueryState& st, std::int64_t q, double lb, double ub, std::int64_t c);
  void compact(QueryState& st, std::int64_t q);
  void scanBlock(const std::int64_t* qslots, int nq, std::int64_t c0, std::int64_t c1,
                 QueryState* states, std::int64_t stride, WorkerBuffers& buf);
  void finish(std::int64_t q, QueryState* states, std::int64_t nRanges, WorkerBuffers& buf,
              std::int64_t& evals);
  void finishAll(const std::vector<std::int64_t>& queries, std::int64_t nRanges);
  WorkerBuffers& buffers(int worker);

  ThreadPool& m_pool;
  const Kernels& m_kern;
  std::int64_t m_capacity, m_d, m_dp;
  int m_k;
  std::int64_t m_active = 0;
  double m_errScale = 0;  // e = m_errScale |q| |c| + m_errNorm (|q|^2 + |c|^2) bounds the screening error
  double m_errNorm = 0;
  double m_errAbs = 0;

  AlignedArray<double> m_cd;
  AlignedArray<float> m_cf;
  // Per slot: |c|^2, size, 1 / size, and the screening terms H = |c|^2 (1 - errNorm) - errAbs / 2,
  // G = sqrt(errScale) |c|, so that t = H_q + H_c - G_q G_c - 2 q.c = |q - c|^2 - e lower-bounds
  // the exact squared distance.
  std::vector<double> m_norm2, m_size, m_invSize, m_h, m_g;
  std::vector<std::int32_t> m_id;
  std::vector<std::int32_t> m_listId;
  std::vector<double> m_listD2;
  std::vector<std::int32_t> m_listLen;
  std::vector<double> m_bound;
  std::vector<std::int32_t> m_nn;
  std::vector<double> m_nnD2;

  std::vector<QueryState> m_states;
  std::vector<WorkerBuffers> m_buffers;
};

}  // namespace reef::cluster_internal
