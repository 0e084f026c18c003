// A fresh folder under $TMPDIR (or /tmp), removed with everything in it when the TempDir goes
// (declare it first, so that it outlives the projects opened inside it). REEF_KEEP_TEST_DIRS=1 keeps
// it, for looking at what a failing test left.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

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

// A fresh folder (a TempDir) that lives until the test program ends, for helpers that hand out
// paths: "$TMPDIR/<prefix>_XXXXXX". Safe to call from several threads.
inline std::string scratchDir(const std::string& prefix = "reef_test") {
  static std::mutex mutex;
  static std::vector<std::unique_ptr<TempDir>> dirs;  // removed at exit
  auto dir = std::make_unique<TempDir>(prefix);
  const std::string path = dir->path;
  std::lock_guard<std::mutex> lock(mutex);
  dirs.push_back(std::move(dir));
  return path;
}

}  // namespace reef
