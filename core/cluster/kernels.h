#pragma once
// Internal to core/cluster: the hot loops of the neighbour search, chosen once at run time with
// __builtin_cpu_supports: AVX-512F dot tiles where available, else AVX2+FMA, else portable code
// (Eigen's SSE2 GEMM for the dot tiles). The library itself is built for the baseline x86-64
// target, so the binary runs on any amd64 machine. Not part of the module's API.

#include <cstdint>

namespace reef::cluster_internal {

// Rows are padded to a multiple of kPad values with zeros and start 64-byte aligned.
constexpr std::int64_t kPad = 16;

struct Kernels {
  const char* name;
  // out[i * ldo + j] = sum_k q[i * dp + k] * c[j * dp + k] in float, for i < nq, j < nc.
  void (*dotTile)(const float* q, int nq, const float* c, int nc, std::int64_t dp, float* out, int ldo);
  // sum_k (a_k - b_k)^2 in double. Bit-for-bit symmetric in (a, b) and independent of where the rows
  // lie (a fixed summation order), so a distance computed twice compares equal.
  double (*sqDist)(const double* a, const double* b, std::int64_t dp);
  // Screening of one row of a dot tile against per-candidate data (H, G, I arrays of n values):
  //   t_j = h + H[j] - g G[j] - 2 dots[j]   (a lower bound of |q - c_j|^2, see neighbours.cpp)
  // flags j where 2 t_j <= tau (i + I[j]); writes the flagged j and t_j to idx/t, returns how many.
  // screenRow: one tau for the row; screenCols: tau[j] per candidate.
  int (*screenRow)(const float* dots, int n, const double* H, const double* G, const double* I, double h,
                   double g, double i, double tau, int* idx, double* t);
  int (*screenCols)(const float* dots, int n, const double* H, const double* G, const double* I,
                    const float* tau, double h, double g, double i, int* idx, double* t);
  // The largest number of rounded additions on any path of dotTile's sums over d (unpadded) terms,
  // for the error bound gamma_h = h u / (1 - h u) of the float dot products.
  std::int64_t (*roundingDepth)(std::int64_t d);
};

// The kernels for this CPU (selected on first call; thread-safe). REEF_CLUSTER_KERNELS=portable|avx2
// in the environment caps the choice (for tests and comparisons).
const Kernels& kernels();
// The portable kernels, whatever the CPU (for tests comparing the two).
const Kernels& portableKernels();

}  // namespace reef::cluster_internal
