// bench_sha256 FILE [--repeat N]: the SHA-256 of a file (the weight-file checksum of `weights fetch`
// and of model provenance) through core/embed/sha256.h, best of N, in MB/s. The reference is
// Python's hashlib in the same run (tests/bench/embed/bench_sha256.py runs both).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <sys/stat.h>

#include "core/embed/sha256.h"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench_sha256 FILE [--repeat N]\n");
    return 2;
  }
  const std::string path = argv[1];
  int repeat = 5;
  if (argc >= 4 && std::string(argv[2]) == "--repeat") repeat = std::atoi(argv[3]);
  struct stat st {};
  if (stat(path.c_str(), &st) != 0) {
    std::fprintf(stderr, "bench_sha256: cannot read %s\n", path.c_str());
    return 1;
  }
  double best = 1e30;
  std::string hex;
  for (int i = 0; i < repeat; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    hex = reef::sha256File(path);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (s < best) best = s;
  }
  std::printf("{\"sha256\": \"%s\", \"bytes\": %lld, \"seconds\": %.6f, \"mb_per_s\": %.1f}\n", hex.c_str(),
              static_cast<long long>(st.st_size), best, static_cast<double>(st.st_size) / 1e6 / best);
  return 0;
}
