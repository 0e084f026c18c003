#include "core/cluster/kernels.h"

#include <Eigen/Core>

#include <cstdlib>
#include <string>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define REEF_CLUSTER_X86 1
#endif

namespace reef::cluster_internal {
namespace {

// ---- portable ---------------------------------------------------------------------------------

void dotTilePortable(const float* q, int nq, const float* c, int nc, std::int64_t dp, float* out,
                     int ldo) {
  using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  Eigen::Map<const RowMat> Q(q, nq, dp);
  Eigen::Map<const RowMat> C(c, nc, dp);
  Eigen::Map<RowMat, 0, Eigen::OuterStride<>> O(out, nq, nc, Eigen::OuterStride<>(ldo));
  O.noalias() = Q * C.transpose();
}

double sqDistPortable(const double* a, const double* b, std::int64_t dp) {
  double acc[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  for (std::int64_t k = 0; k < dp; k += 8) {
    for (int j = 0; j < 8; ++j) {
      const double t = a[k + j] - b[k + j];
      acc[j] += t * t;
    }
  }
  return ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
}

int screenRowPortable(const float* dots, int n, const double* H, const double* G, const double* I, double h,
                      double g, double i, double tau, int* idx, double* t) {
  int count = 0;
  for (int j = 0; j < n; ++j) {
    const double v = h + H[j] - g * G[j] - 2.0 * static_cast<double>(dots[j]);
    if (2.0 * v <= tau * (i + I[j])) {
      idx[count] = j;
      t[count++] = v;
    }
  }
  return count;
}

int screenColsPortable(const float* dots, int n, const double* H, const double* G, const double* I,
                       const float* tau, double h, double g, double i, int* idx, double* t) {
  int count = 0;
  for (int j = 0; j < n; ++j) {
    const double v = h + H[j] - g * G[j] - 2.0 * static_cast<double>(dots[j]);
    if (2.0 * v <= static_cast<double>(tau[j]) * (i + I[j])) {
      idx[count] = j;
      t[count++] = v;
    }
  }
  return count;
}

// Eigen's GEMM may sum the d products in any order: bound by the worst case.
std::int64_t depthPortable(std::int64_t d) { return d + 1; }

#ifdef REEF_CLUSTER_X86
// ---- AVX2 + FMA -------------------------------------------------------------------------------

constexpr std::int64_t kChunk = 512;  // floats of d per pass: 3 candidate rows + 4 queries in L1

__attribute__((target("avx2,fma"))) inline float hsum(__m256 v) {
  __m128 lo = _mm_add_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps(v, 1));
  lo = _mm_add_ps(lo, _mm_movehl_ps(lo, lo));
  lo = _mm_add_ss(lo, _mm_shuffle_ps(lo, lo, 1));
  return _mm_cvtss_f32(lo);
}

// R query rows x 3 candidate rows over len floats (len % 8 == 0): 3R accumulators.
template <int R>
__attribute__((target("avx2,fma"))) inline void micro(const float* q, std::int64_t dp, const float* c0,
                                                     const float* c1, const float* c2, std::int64_t len,
                                                     float* o) {
  __m256 acc[R][3];
#pragma GCC unroll 4
  for (int r = 0; r < R; ++r)
#pragma GCC unroll 3
    for (int j = 0; j < 3; ++j) acc[r][j] = _mm256_setzero_ps();
  for (std::int64_t k = 0; k < len; k += 8) {
    const __m256 v0 = _mm256_load_ps(c0 + k);
    const __m256 v1 = _mm256_load_ps(c1 + k);
    const __m256 v2 = _mm256_load_ps(c2 + k);
#pragma GCC unroll 4
    for (int r = 0; r < R; ++r) {
      const __m256 a = _mm256_load_ps(q + r * dp + k);
      acc[r][0] = _mm256_fmadd_ps(a, v0, acc[r][0]);
      acc[r][1] = _mm256_fmadd_ps(a, v1, acc[r][1]);
      acc[r][2] = _mm256_fmadd_ps(a, v2, acc[r][2]);
    }
  }
#pragma GCC unroll 4
  for (int r = 0; r < R; ++r)
#pragma GCC unroll 3
    for (int j = 0; j < 3; ++j) o[r * 3 + j] = hsum(acc[r][j]);
}

__attribute__((target("avx2,fma"))) void dotTileAvx2(const float* q, int nq, const float* c, int nc,
                                                     std::int64_t dp, float* out, int ldo) {
  for (std::int64_t k0 = 0; k0 < dp; k0 += kChunk) {
    const std::int64_t len = dp - k0 < kChunk ? dp - k0 : kChunk;
    const bool add = k0 > 0;
    for (int j = 0; j < nc; j += 3) {
      const int nj = nc - j < 3 ? nc - j : 3;
      const float* c0 = c + j * dp + k0;
      const float* c1 = nj > 1 ? c0 + dp : c0;
      const float* c2 = nj > 2 ? c0 + 2 * dp : c0;
      for (int i = 0; i < nq; i += 4) {
        const int ni = nq - i < 4 ? nq - i : 4;
        const float* qi = q + i * dp + k0;
        float o[12];
        switch (ni) {
          case 4: micro<4>(qi, dp, c0, c1, c2, len, o); break;
          case 3: micro<3>(qi, dp, c0, c1, c2, len, o); break;
          case 2: micro<2>(qi, dp, c0, c1, c2, len, o); break;
          default: micro<1>(qi, dp, c0, c1, c2, len, o); break;
        }
        for (int r = 0; r < ni; ++r) {
          float* dst = out + static_cast<std::int64_t>(i + r) * ldo + j;
          for (int s = 0; s < nj; ++s) dst[s] = add ? dst[s] + o[r * 3 + s] : o[r * 3 + s];
        }
      }
    }
  }
}

__attribute__((target("avx2,fma"))) double sqDistAvx2(const double* a, const double* b, std::int64_t dp) {
  __m256d s0 = _mm256_setzero_pd(), s1 = s0, s2 = s0, s3 = s0;
  for (std::int64_t k = 0; k < dp; k += 16) {
    const __m256d t0 = _mm256_sub_pd(_mm256_load_pd(a + k), _mm256_load_pd(b + k));
    const __m256d t1 = _mm256_sub_pd(_mm256_load_pd(a + k + 4), _mm256_load_pd(b + k + 4));
    const __m256d t2 = _mm256_sub_pd(_mm256_load_pd(a + k + 8), _mm256_load_pd(b + k + 8));
    const __m256d t3 = _mm256_sub_pd(_mm256_load_pd(a + k + 12), _mm256_load_pd(b + k + 12));
    s0 = _mm256_fmadd_pd(t0, t0, s0);
    s1 = _mm256_fmadd_pd(t1, t1, s1);
    s2 = _mm256_fmadd_pd(t2, t2, s2);
    s3 = _mm256_fmadd_pd(t3, t3, s3);
  }
  const __m256d s = _mm256_add_pd(_mm256_add_pd(s0, s1), _mm256_add_pd(s2, s3));
  __m128d lo = _mm_add_pd(_mm256_castpd256_pd128(s), _mm256_extractf128_pd(s, 1));
  lo = _mm_add_sd(lo, _mm_unpackhi_pd(lo, lo));
  return _mm_cvtsd_f64(lo);
}

__attribute__((target("avx2,fma"))) inline int flagged(int mask, int j, __m256d v, int* idx, double* t,
                                                      int count) {
  alignas(32) double vv[4];
  _mm256_store_pd(vv, v);
  for (int b = 0; b < 4; ++b) {
    if (mask & (1 << b)) {
      idx[count] = j + b;
      t[count++] = vv[b];
    }
  }
  return count;
}

__attribute__((target("avx2,fma"))) int screenRowAvx2(const float* dots, int n, const double* H,
                                                      const double* G, const double* I, double h, double g,
                                                      double i, double tau, int* idx, double* t) {
  const __m256d vh = _mm256_set1_pd(h), vg = _mm256_set1_pd(g), vtau = _mm256_set1_pd(tau);
  const __m256d vti = _mm256_set1_pd(tau * i), two = _mm256_set1_pd(2.0);
  int count = 0, j = 0;
  for (; j + 4 <= n; j += 4) {
    __m256d v = _mm256_add_pd(vh, _mm256_loadu_pd(H + j));
    v = _mm256_fnmadd_pd(vg, _mm256_loadu_pd(G + j), v);
    v = _mm256_fnmadd_pd(two, _mm256_cvtps_pd(_mm_loadu_ps(dots + j)), v);
    const __m256d rhs = _mm256_fmadd_pd(vtau, _mm256_loadu_pd(I + j), vti);
    const int mask = _mm256_movemask_pd(_mm256_cmp_pd(_mm256_mul_pd(two, v), rhs, _CMP_LE_OQ));
    if (mask) count = flagged(mask, j, v, idx, t, count);
  }
  const int c = screenRowPortable(dots + j, n - j, H + j, G + j, I + j, h, g, i, tau, idx + count, t + count);
  for (int q = 0; q < c; ++q) idx[count + q] += j;
  return count + c;
}

__attribute__((target("avx2,fma"))) int screenColsAvx2(const float* dots, int n, const double* H,
                                                       const double* G, const double* I, const float* tau,
                                                       double h, double g, double i, int* idx, double* t) {
  const __m256d vh = _mm256_set1_pd(h), vg = _mm256_set1_pd(g), vi = _mm256_set1_pd(i);
  const __m256d two = _mm256_set1_pd(2.0);
  int count = 0, j = 0;
  for (; j + 4 <= n; j += 4) {
    __m256d v = _mm256_add_pd(vh, _mm256_loadu_pd(H + j));
    v = _mm256_fnmadd_pd(vg, _mm256_loadu_pd(G + j), v);
    v = _mm256_fnmadd_pd(two, _mm256_cvtps_pd(_mm_loadu_ps(dots + j)), v);
    const __m256d rhs = _mm256_mul_pd(_mm256_cvtps_pd(_mm_loadu_ps(tau + j)), _mm256_add_pd(vi, _mm256_loadu_pd(I + j)));
    const int mask = _mm256_movemask_pd(_mm256_cmp_pd(_mm256_mul_pd(two, v), rhs, _CMP_LE_OQ));
    if (mask) count = flagged(mask, j, v, idx, t, count);
  }
  const int c = screenColsPortable(dots + j, n - j, H + j, G + j, I + j, tau + j, h, g, i, idx + count, t + count);
  for (int q = 0; q < c; ++q) idx[count + q] += j;
  return count + c;
}

// ---- AVX-512F (dot tiles only; the rest reuses the AVX2 kernels) ------------------------------

// 4 rounded additions in a fixed tree (matches depthAvx512). Goes through memory: GCC 12's
// extract/shuffle intrinsics for zmm registers warn under -Wall (GCC bug 105593).
__attribute__((target("avx512f"))) inline float hsum512(__m512 v) {
  alignas(64) float t[16];
  _mm512_store_ps(t, v);
  __m128 a = _mm_add_ps(_mm_load_ps(t), _mm_load_ps(t + 8));
  const __m128 b = _mm_add_ps(_mm_load_ps(t + 4), _mm_load_ps(t + 12));
  a = _mm_add_ps(a, b);
  a = _mm_add_ps(a, _mm_movehl_ps(a, a));
  a = _mm_add_ss(a, _mm_shuffle_ps(a, a, 1));
  return _mm_cvtss_f32(a);
}

// R query rows x 6 candidate rows over len floats (len % 16 == 0): 6R accumulators of 32 registers.
template <int R>
__attribute__((target("avx512f"))) inline void micro512(const float* q, std::int64_t dp, const float* const* c,
                                                       std::int64_t len, float* o) {
  __m512 acc[R][6];
#pragma GCC unroll 4
  for (int r = 0; r < R; ++r)
#pragma GCC unroll 6
    for (int j = 0; j < 6; ++j) acc[r][j] = _mm512_setzero_ps();
  for (std::int64_t k = 0; k < len; k += 16) {
    __m512 v[6];
#pragma GCC unroll 6
    for (int j = 0; j < 6; ++j) v[j] = _mm512_load_ps(c[j] + k);
#pragma GCC unroll 4
    for (int r = 0; r < R; ++r) {
      const __m512 a = _mm512_load_ps(q + r * dp + k);
#pragma GCC unroll 6
      for (int j = 0; j < 6; ++j) acc[r][j] = _mm512_fmadd_ps(a, v[j], acc[r][j]);
    }
  }
#pragma GCC unroll 4
  for (int r = 0; r < R; ++r)
#pragma GCC unroll 6
    for (int j = 0; j < 6; ++j) o[r * 6 + j] = hsum512(acc[r][j]);
}

__attribute__((target("avx512f"))) void dotTileAvx512(const float* q, int nq, const float* c, int nc,
                                                      std::int64_t dp, float* out, int ldo) {
  for (std::int64_t k0 = 0; k0 < dp; k0 += kChunk) {
    const std::int64_t len = dp - k0 < kChunk ? dp - k0 : kChunk;
    const bool add = k0 > 0;
    for (int j = 0; j < nc; j += 6) {
      const int nj = nc - j < 6 ? nc - j : 6;
      const float* cols[6];
      for (int s = 0; s < 6; ++s) cols[s] = c + (j + (s < nj ? s : 0)) * dp + k0;
      for (int i = 0; i < nq; i += 4) {
        const int ni = nq - i < 4 ? nq - i : 4;
        const float* qi = q + i * dp + k0;
        float o[24];
        switch (ni) {
          case 4: micro512<4>(qi, dp, cols, len, o); break;
          case 3: micro512<3>(qi, dp, cols, len, o); break;
          case 2: micro512<2>(qi, dp, cols, len, o); break;
          default: micro512<1>(qi, dp, cols, len, o); break;
        }
        for (int r = 0; r < ni; ++r) {
          float* dst = out + static_cast<std::int64_t>(i + r) * ldo + j;
          for (int s = 0; s < nj; ++s) dst[s] = add ? dst[s] + o[r * 6 + s] : o[r * 6 + s];
        }
      }
    }
  }
}

// Per lane: ceil(len / 16) FMAs per chunk, 4 additions of the horizontal sum, one per further chunk.
std::int64_t depthAvx512(std::int64_t d) {
  const std::int64_t chunks = (d + kChunk - 1) / kChunk;
  const std::int64_t perLane = ((d < kChunk ? d : kChunk) + 15) / 16;
  return perLane + 4 + chunks;
}

// Per lane: ceil(len / 8) FMAs per chunk, 3 additions of the horizontal sum, one addition per
// further chunk.
std::int64_t depthAvx2(std::int64_t d) {
  const std::int64_t chunks = (d + kChunk - 1) / kChunk;
  const std::int64_t perLane = ((d < kChunk ? d : kChunk) + 7) / 8;
  return perLane + 3 + chunks;
}
#endif

const Kernels kPortable{"portable (Eigen GEMM)", &dotTilePortable, &sqDistPortable, &screenRowPortable,
                        &screenColsPortable, &depthPortable};

const Kernels& select() {
  const char* cap = std::getenv("REEF_CLUSTER_KERNELS");
  const std::string limit = cap ? cap : "";
  if (limit == "portable") return kPortable;
#ifdef REEF_CLUSTER_X86
  __builtin_cpu_init();
  const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  if (avx2 && limit != "avx2" && __builtin_cpu_supports("avx512f")) {
    static const Kernels avx512{"avx512f", &dotTileAvx512, &sqDistAvx2, &screenRowAvx2, &screenColsAvx2,
                                &depthAvx512};
    return avx512;
  }
  if (avx2) {
    static const Kernels k{"avx2+fma", &dotTileAvx2, &sqDistAvx2, &screenRowAvx2, &screenColsAvx2, &depthAvx2};
    return k;
  }
#endif
  return kPortable;
}

}  // namespace

const Kernels& kernels() {
  static const Kernels& k = select();
  return k;
}

const Kernels& portableKernels() { return kPortable; }

}  // namespace reef::cluster_internal
