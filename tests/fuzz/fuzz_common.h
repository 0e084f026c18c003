#pragma once
// Shared helpers of the libFuzzer targets (tests/fuzz). Each target calls one reader of outside
// input; reef::Error is the one accepted outcome besides success, anything else (another exception,
// a crash, a sanitizer report, a hang or a leak) is a finding.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <unistd.h>

namespace reef_fuzz {

// A private folder for this fuzzing process (parallel jobs each get their own), removed at exit.
inline const std::string& tempDir() {
  static const std::string dir = [] {
    const char* base = std::getenv("TMPDIR");
    std::string templ = std::string(base && *base ? base : "/tmp") + "/reef-fuzz-XXXXXX";
    if (!::mkdtemp(templ.data())) std::abort();
    static std::string removeAtExit;
    removeAtExit = templ;
    std::atexit([] { ::rmdir(removeAtExit.c_str()); });
    return templ;
  }();
  return dir;
}

// Writes the fuzzer's bytes to `path` (aborts if it cannot: that is the harness failing).
inline void writeBytes(const std::string& path, const std::uint8_t* data, std::size_t size) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) std::abort();
  if (size && std::fwrite(data, 1, size, f) != size) std::abort();
  if (std::fclose(f) != 0) std::abort();
}

}  // namespace reef_fuzz
