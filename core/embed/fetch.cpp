#include "core/embed/fetch.h"

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <thread>
#include <vector>

#include "core/embed/descriptor.h"
#include "core/embed/resnet18.h"
#include "core/embed/sha256.h"
#include "core/embed/weights.h"
#include "core/util/error.h"
#include "core/util/fileio.h"
#include "core/util/job.h"

extern char** environ;

namespace reef {

namespace fs = std::filesystem;

Json FetchReport::toJson() const {
  return Json::object()
      .set("url", url)
      .set("path", path)
      .set("sha256", sha256)
      .set("bytes", bytes)
      .set("tool", tool)
      .set("already_present", alreadyPresent)
      .set("verified", verified);
}

namespace {

std::string urlFileName(const std::string& url) {
  std::string path = url;
  auto q = path.find_first_of("?#");
  if (q != std::string::npos) path = path.substr(0, q);
  auto slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

bool isHex(const std::string& s) {
  if (s.empty()) return false;
  for (char c : s)
    if (!std::isxdigit(static_cast<unsigned char>(c)) || std::isupper(static_cast<unsigned char>(c))) return false;
  return true;
}

std::string findProgram(const char* name) {
  const char* path = std::getenv("PATH");
  std::string p = path ? path : "/usr/bin:/bin";
  size_t start = 0;
  while (start <= p.size()) {
    size_t end = p.find(':', start);
    if (end == std::string::npos) end = p.size();
    std::string dir = p.substr(start, end - start);
    if (!dir.empty()) {
      std::string full = dir + "/" + name;
      if (::access(full.c_str(), X_OK) == 0) return full;
    }
    start = end + 1;
  }
  return {};
}

// Runs argv (no shell), waiting while honouring cancellation. Returns the exit status.
int runProgram(const std::vector<std::string>& args, JobContext& ctx, const std::string& what) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = 0;
  int rc = ::posix_spawn(&pid, args[0].c_str(), nullptr, nullptr, argv.data(), environ);
  REEF_CHECK(rc == 0, what, ": cannot run ", args[0], " (", std::strerror(rc), ")");
  auto start = std::chrono::steady_clock::now();
  for (;;) {
    int status = 0;
    pid_t r = ::waitpid(pid, &status, WNOHANG);
    if (r == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
    if (r < 0 && errno != EINTR) REEF_FAIL(what, ": waiting for ", args[0], " failed");
    if (ctx.cancelled()) {
      ::kill(pid, SIGTERM);
      ::waitpid(pid, &status, 0);
      throw Cancelled();
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    ctx.report(static_cast<std::int64_t>(s), 0, "downloading");
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
}

struct TempFile {
  std::string path;
  ~TempFile() {
    if (!path.empty()) ::unlink(path.c_str());
  }
};

// Checks `file` against the expectations; returns its sha256 and what was verified.
std::pair<std::string, std::string> verify(const std::string& file, const std::string& prefix, const std::string& full,
                                           const std::string& url) {
  const std::string sha = sha256File(file);
  std::string verified;
  if (!prefix.empty()) {
    REEF_CHECK(sha.compare(0, prefix.size(), prefix) == 0, url, ": checksum mismatch: the file's SHA-256 is ", sha,
               " but its name promises ", prefix, "...; the download is corrupted or not the official file. "
               "Nothing was kept.");
    verified = "sha256 prefix " + prefix + " (from the file name, as torchvision checks)";
  }
  if (!full.empty()) {
    REEF_CHECK(sha == full, url, ": checksum mismatch: SHA-256 ", sha, ", expected ", full, ". Nothing was kept.");
    verified += std::string(verified.empty() ? "" : " and ") + "full sha256";
  }
  WeightFile w = readWeightFile(file);
  checkResNet18Weights(w.tensors, url);
  verified += ", resnet18 names, shapes and finite values (" + w.format + ")";
  return {sha, verified};
}

}  // namespace

std::string hashPrefixFromUrl(const std::string& url) {
  std::string name = urlFileName(url);
  auto dot = name.find('.');
  std::string stem = dot == std::string::npos ? name : name.substr(0, dot);
  auto dash = stem.find_last_of('-');
  if (dash == std::string::npos) return {};
  std::string hex = stem.substr(dash + 1);
  return isHex(hex) && hex.size() >= 6 ? hex : std::string();
}

const OptionTable<FetchOptions>& FetchOptions::table() {
  using O = FetchOptions;
  static const OptionTable<O> t =
      OptionTable<O>()
          .text("url", &O::url, "where to download from (default: the official torchvision resnet18 file)")
          .metavar("U")
          .text("out", &O::out, "where to write (default: the weights folder + the URL's file name)")
          .metavar("FILE")
          .text("sha256", &O::sha256, "the expected full SHA-256 (required when the URL's file name has no -<hex> part)")
          .metavar("HEX")
          .also([](const O& o) {
            std::string h = o.sha256;
            for (auto& c : h) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
            return h.empty() || (h.size() == 64 && isHex(h)) ? std::string() : "must be 64 hex digits, got '" + o.sha256 + "'";
          })
          .flag("force", &O::force, "download again even when a verified file is present");
  return t;
}

void FetchOptions::check() const { table().check(*this); }

FetchReport fetchWeights(const FetchOptions& options, JobContext& ctx) {
  options.check();
  FetchReport r;
  r.url = options.url.empty() ? kResNet18ImageNetUrl : options.url;
  const std::string name = urlFileName(r.url);
  REEF_CHECK(!name.empty(), r.url, ": the URL names no file");
  r.path = options.out.empty() ? (fs::path(defaultWeightsPath()).parent_path() / name).string() : options.out;
  const std::string prefix = hashPrefixFromUrl(r.url);
  std::string full = options.sha256;
  for (auto& c : full) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (prefix.empty() && full.empty())
    throw OptionError::relation({r.url + ": no checksum to verify (the file name carries no -<hex> part); give ", "sha256",
                                 " in full"});

  if (!options.force && pathExists(r.path)) {
    try {
      auto [sha, verified] = verify(r.path, prefix, full, r.path);
      r.sha256 = sha;
      r.verified = verified;
      r.alreadyPresent = true;
      r.bytes = static_cast<std::int64_t>(fs::file_size(r.path));
      return r;
    } catch (const Error& e) {
      ctx.note(std::string("existing file does not verify, downloading again: ") + e.what());
    }
  }

  fs::path dir = fs::path(r.path).parent_path();
  if (!dir.empty()) {
    std::error_code ec;
    fs::create_directories(dir, ec);
    REEF_CHECK(!ec, dir.string(), ": cannot create folder (", ec.message(), ")");
  }
  TempFile tmp;
  tmp.path = r.path + ".part-" + std::to_string(::getpid());
  ::unlink(tmp.path.c_str());
  ctx.checkCancelled();
  if (r.url.rfind("file://", 0) == 0) {
    r.tool = "copy";
    ctx.report(0, 0, "copying");
    writeFileAtomic(tmp.path, readFile(r.url.substr(7)));
  } else {
    std::string curl = findProgram("curl"), wget = findProgram("wget");
    int rc;
    if (!curl.empty()) {
      r.tool = "curl";
      rc = runProgram({curl, "-fsSL", "--retry", "3", "-o", tmp.path, r.url}, ctx, r.url);
    } else if (!wget.empty()) {
      r.tool = "wget";
      rc = runProgram({wget, "-q", "-O", tmp.path, r.url}, ctx, r.url);
    } else {
      REEF_FAIL("cannot download ", r.url, ": neither curl nor wget is installed (apt-get install curl), or "
                "download the file elsewhere and give it as the weights file");
    }
    REEF_CHECK(rc == 0, r.url, ": download failed (", r.tool, " exited with ", rc, "); nothing was kept");
  }
  auto [sha, verified] = verify(tmp.path, prefix, full, r.url);
  r.sha256 = sha;
  r.verified = verified;
  r.bytes = static_cast<std::int64_t>(fs::file_size(tmp.path));
  REEF_CHECK(::rename(tmp.path.c_str(), r.path.c_str()) == 0, r.path, ": cannot write (", std::strerror(errno), ")");
  tmp.path.clear();
  return r;
}

}  // namespace reef
