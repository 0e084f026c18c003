// A fresh folder under $TMPDIR (or /tmp), removed with everything in it when the TempDir goes
// (declare it first, so that it outlives the projects opened inside it). REEF_KEEP_TEST_DIRS=1 keeps
// it, for looking at what a failing test left.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>

namespace reef {

struct TempDir {
  std::string path;
  explicit TempDir(const std::string& prefix = "reef_test") {
    std::string t = (std::filesystem::temp_directory_path() / (prefix + "_XXXXXX")).string();
    if (!mkdtemp(t.data())) throw std::runtime_error("mkdtemp failed for " + t);
    path = t;
  }
  ~TempDir() {
    const char* keep = std::getenv("REEF_KEEP_TEST_DIRS");
    if (keep && std::string(keep) == "1") return;
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
};

}  // namespace reef
