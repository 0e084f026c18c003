#include "core/util/plugin.h"

#include <dlfcn.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <mutex>
#include <vector>

#ifndef REEF_VERSION_STRING
#define REEF_VERSION_STRING "0"
#endif
#ifndef REEF_TORCH_PLUGIN_BUILD_PATH
#define REEF_TORCH_PLUGIN_BUILD_PATH ""
#endif
#ifndef REEF_BUILD_DIR
#define REEF_BUILD_DIR ""
#endif

namespace reef {

namespace {

constexpr const char* kPluginFile = "libreefsearch-torch.so";

std::string exeDir() {
  std::vector<char> buf(4096);
  const ssize_t n = ::readlink("/proc/self/exe", buf.data(), buf.size() - 1);
  if (n <= 0) return {};
  std::string p(buf.data(), static_cast<std::size_t>(n));
  const auto slash = p.rfind('/');
  return slash == std::string::npos ? std::string() : p.substr(0, slash);
}

bool isFile(const std::string& p) { return !p.empty() && ::access(p.c_str(), R_OK) == 0; }

std::vector<std::string> candidates() {
  std::vector<std::string> c;
  if (const char* env = std::getenv("REEF_TORCH_PLUGIN"); env && *env) {
    c.emplace_back(env);
    return c;  // an explicit choice is the only one tried
  }
  const std::string dir = exeDir();
  if (!dir.empty()) {
    c.push_back(dir + "/../lib/reefsearch/" + kPluginFile);
    c.push_back(dir + "/" + kPluginFile);
  }
  // The build tree's plugin, for programs run from that build tree only (an installed or packaged
  // copy must not pick up a developer's build).
  if (*REEF_TORCH_PLUGIN_BUILD_PATH && *REEF_BUILD_DIR && dir.rfind(REEF_BUILD_DIR, 0) == 0)
    c.emplace_back(REEF_TORCH_PLUGIN_BUILD_PATH);
  return c;
}

struct State {
  std::once_flag once;
  void* handle = nullptr;
  std::string error;
};

State& state() {
  static State s;
  return s;
}

void load(State& s) {
  const std::vector<std::string> where = candidates();
  std::string path;
  for (const auto& p : where)
    if (isFile(p)) {
      path = p;
      break;
    }
  if (path.empty()) {
    s.error = std::string("the LibTorch plugin ") + kPluginFile + " was not found (looked at";
    for (std::size_t i = 0; i < where.size(); ++i) s.error += (i ? ", " : " ") + where[i];
    s.error += "); this build or installation has no LibTorch (install libtorch-dev and build with "
               "-DREEF_WITH_TORCH=ON, or install the reefsearch-torch package)";
    return;
  }
  ::dlerror();
  void* h = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!h) {
    const char* e = ::dlerror();
    s.error = "the LibTorch plugin " + path + " could not be loaded: " + (e ? e : "unknown error");
    return;
  }
  using AbiFn = const char* (*)();
  auto abi = reinterpret_cast<AbiFn>(::dlsym(h, "reef_torch_plugin_abi"));
  if (!abi) {
    ::dlclose(h);
    s.error = "the file " + path + " is not a ReefSearch LibTorch plugin (no reef_torch_plugin_abi)";
    return;
  }
  const char* theirs = abi();
  if (std::strcmp(theirs, torchPluginAbi()) != 0) {
    ::dlclose(h);
    s.error = "the LibTorch plugin " + path + " comes from another build (" + theirs + ", this program is " +
              torchPluginAbi() + "); reinstall ReefSearch or set REEF_TORCH_PLUGIN to the matching file";
    return;
  }
  s.handle = h;
}

}  // namespace

const char* torchPluginAbi() { return "reefsearch-torch " REEF_VERSION_STRING " gcc " __VERSION__; }

void* torchPluginSymbol(const char* symbol, std::string* why) {
  State& s = state();
  std::call_once(s.once, [&s] { load(s); });
  if (!s.handle) {
    if (why) *why = s.error;
    return nullptr;
  }
  void* f = ::dlsym(s.handle, symbol);
  if (!f && why) *why = std::string("the LibTorch plugin lacks ") + symbol + " (a broken installation)";
  return f;
}

std::string findTorchPlugin() {
  for (const auto& p : candidates())
    if (isFile(p)) return p;
  return {};
}

bool torchPluginLoaded() {
  State& s = state();
  return s.handle != nullptr;
}

}  // namespace reef
