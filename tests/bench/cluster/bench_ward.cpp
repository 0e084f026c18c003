// bench_ward INPUT.npy OUTPUT.npy [--threads N] [--neighbours K]
// Ward linkage of the rows of INPUT (n x d, any float dtype) written to OUTPUT ((n-1) x 4 float64,
// SciPy's format); prints one JSON line with the timings (seconds exclude reading and writing).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "core/cluster/ward.h"
#include "core/util/error.h"
#include "core/util/npy.h"

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s INPUT.npy OUTPUT.npy [--threads N] [--neighbours K]\n", argv[0]);
    return 2;
  }
  reef::WardOptions options;
  for (int i = 3; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--threads") == 0) options.numThreads = std::atoi(argv[i + 1]);
    else if (std::strcmp(argv[i], "--neighbours") == 0) options.neighbours = std::atoi(argv[i + 1]);
  }
  try {
    std::vector<float> x;
    std::int64_t n = 0, d = 0;
    {
      reef::NpyArray a = reef::readNpy(argv[1]);  // doubles; released before the run
      REEF_CHECK(a.shape.size() == 2, argv[1], ": expected a 2-D array");
      n = a.shape[0];
      d = a.shape[1];
      x.assign(a.data.begin(), a.data.end());
    }
    reef::SilentJobContext ctx;
    reef::WardStats stats;
    const auto t0 = std::chrono::steady_clock::now();
    const reef::WardLinkage z = reef::wardLinkage(x.data(), n, d, options, ctx, &stats);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    reef::writeNpyF64(argv[2], {z.rows(), 4}, z.z.data());
    std::printf(
        "{\"n\": %lld, \"d\": %lld, \"seconds\": %.4f, \"seconds_first_pass\": %.4f, \"kernel\": \"%s\", "
        "\"unique\": %lld, \"rounds\": %lld, \"full_searches\": %lld, \"list_hits\": %lld, "
        "\"screened_pairs\": %lld, \"exact_evals\": %lld}\n",
        static_cast<long long>(n), static_cast<long long>(d), seconds, stats.secondsInitial, stats.kernel,
        static_cast<long long>(stats.uniquePoints), static_cast<long long>(stats.rounds),
        static_cast<long long>(stats.fullSearches), static_cast<long long>(stats.listHits),
        static_cast<long long>(stats.screenedPairs), static_cast<long long>(stats.exactEvals));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
