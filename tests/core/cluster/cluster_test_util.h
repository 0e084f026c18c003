#pragma once
// Shared helpers of the core/cluster tests: deterministic synthetic data, temporary folders, the
// Python reference and partition comparison.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <sys/wait.h>
#include <unistd.h>

namespace reef::test {

// Deterministic normal values on every platform (std:: distributions are implementation-defined).
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : m_state(seed * 0x9e3779b97f4a7c15ull + 1) {}
  std::uint64_t bits() {
    std::uint64_t z = (m_state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }
  double uniform() { return static_cast<double>(bits() >> 11) * 0x1.0p-53; }
  std::int64_t below(std::int64_t n) { return static_cast<std::int64_t>(uniform() * static_cast<double>(n)); }
  double normal() {
    const double u1 = uniform() + 0x1.0p-54, u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }

 private:
  std::uint64_t m_state;
};

inline std::vector<float> gaussian(std::int64_t n, std::int64_t d, std::uint64_t seed, double scale = 1.0,
                                   double offset = 0.0) {
  Rng r(seed);
  std::vector<float> x(static_cast<std::size_t>(n * d));
  for (auto& v : x) v = static_cast<float>(offset + scale * r.normal());
  return x;
}

// k Gaussian blobs (centres N(0, spread^2), members N(centre, 1)).
inline std::vector<float> mixture(std::int64_t n, std::int64_t d, std::int64_t k, std::uint64_t seed,
                                  double spread = 3.0) {
  Rng r(seed);
  std::vector<double> c(static_cast<std::size_t>(k * d));
  for (auto& v : c) v = spread * r.normal();
  std::vector<float> x(static_cast<std::size_t>(n * d));
  for (std::int64_t i = 0; i < n; ++i) {
    const std::int64_t j = r.below(k);
    for (std::int64_t t = 0; t < d; ++t) x[i * d + t] = static_cast<float>(c[j * d + t] + r.normal());
  }
  return x;
}

// Rows drawn from n / 8 distinct rows; 30% of them moved by noise of relative size 1e-5 (near
// duplicates), the rest exact duplicates.
inline std::vector<float> duplicates(std::int64_t n, std::int64_t d, std::uint64_t seed) {
  Rng r(seed);
  const std::int64_t u = std::max<std::int64_t>(2, n / 8);
  std::vector<double> base(static_cast<std::size_t>(u * d));
  for (auto& v : base) v = r.normal();
  std::vector<float> x(static_cast<std::size_t>(n * d));
  for (std::int64_t i = 0; i < n; ++i) {
    const std::int64_t j = r.below(u);
    const bool near = r.uniform() < 0.3;
    for (std::int64_t t = 0; t < d; ++t)
      x[i * d + t] = static_cast<float>(base[j * d + t] + (near ? 1e-5 * r.normal() : 0.0));
  }
  return x;
}

// A fresh folder under the system temp directory, removed at destruction.
class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = std::string("reef_cluster_") + (info ? info->test_suite_name() : "t") + "_" +
                       (info ? info->name() : "x") + "_" + std::to_string(::getpid());
    for (auto& ch : name)
      if (ch == '/') ch = '_';
    m_path = std::filesystem::temp_directory_path() / name;
    std::filesystem::remove_all(m_path);
    std::filesystem::create_directories(m_path);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(m_path, ec);
  }
  std::string file(const std::string& name) const { return (m_path / name).string(); }
  std::string path() const { return m_path.string(); }

 private:
  std::filesystem::path m_path;
};

inline std::string quoted(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

// Why the reference cannot run here ("" when it can): Debian's python3 with numpy and scipy.
inline std::string scipyMissing() {
  static const std::string reason = [] {
    const std::string python = REEF_PYTHON;
    if (!std::filesystem::exists(python)) return python + " does not exist";
    const std::string cmd = quoted(python) + " -c 'import numpy, scipy.cluster.hierarchy' >/dev/null 2>&1";
    if (std::system(cmd.c_str()) != 0) return python + " lacks numpy or scipy (apt install python3-scipy)";
    return std::string();
  }();
  return reason;
}

// Runs tests/core/cluster/<script> with args; returns the exit status.
inline int runPython(const std::string& script, const std::vector<std::string>& args) {
  std::string cmd = quoted(REEF_PYTHON) + " " + quoted(std::string(REEF_SOURCE_DIR) + "/tests/core/cluster/" + script);
  for (const auto& a : args) cmd += " " + quoted(a);
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
}

// Whether two labellings define the same partition (any label numbering).
template <typename A, typename B>
bool samePartition(const std::vector<A>& a, const std::vector<B>& b) {
  if (a.size() != b.size()) return false;
  std::map<long long, long long> ab, ba;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const auto x = static_cast<long long>(a[i]), y = static_cast<long long>(b[i]);
    auto [it, fresh] = ab.emplace(x, y);
    if (!fresh && it->second != y) return false;
    auto [jt, fresh2] = ba.emplace(y, x);
    if (!fresh2 && jt->second != x) return false;
  }
  return true;
}

}  // namespace reef::test
