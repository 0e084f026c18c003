#include "core/train/fewshot.h"

#include <algorithm>
#include <dirent.h>
#include <map>
#include <sys/stat.h>

#include "core/train/train_data.h"
#include "core/util/error.h"

namespace reef {

Json FewShotResult::toJson() const {
  return Json::object().set("shots", shots).set("classes", classes).set("queries", queries).set("accuracy", accuracy);
}

FewShotResult fewShotAccuracy(const std::vector<float>& e, int dim, const std::vector<std::int64_t>& labels, int shots,
                              int episodes, std::uint64_t seed) {
  REEF_CHECK(dim > 0 && e.size() == labels.size() * static_cast<std::size_t>(dim), "few-shot: ", labels.size(),
             " labels for ", e.size(), " values of dimension ", dim);
  REEF_CHECK(shots >= 1 && episodes >= 1, "few-shot: shots and episodes must be >= 1");
  std::map<std::int64_t, std::vector<std::size_t>> byClass;
  for (std::size_t i = 0; i < labels.size(); ++i) byClass[labels[i]].push_back(i);
  std::vector<std::int64_t> classes;
  for (const auto& [c, v] : byClass)
    if (v.size() >= static_cast<std::size_t>(shots) + 1) classes.push_back(c);
  FewShotResult r;
  r.shots = shots;
  r.classes = static_cast<int>(classes.size());
  if (classes.size() < 2) return r;
  std::int64_t right = 0;
  const std::size_t d = static_cast<std::size_t>(dim);
  for (int ep = 0; ep < episodes; ++ep) {
    std::mt19937_64 rng = derivedRng(seed, 3, static_cast<std::uint64_t>(shots), static_cast<std::uint64_t>(ep));
    std::vector<std::vector<double>> proto(classes.size(), std::vector<double>(d, 0.0));
    std::vector<char> support(labels.size(), 0);
    for (std::size_t k = 0; k < classes.size(); ++k) {
      std::vector<std::size_t> items = byClass[classes[k]];
      for (std::size_t i = items.size(); i > 1; --i) std::swap(items[i - 1], items[uniformIndex(rng, i)]);
      for (int s = 0; s < shots; ++s) {
        const std::size_t it = items[static_cast<std::size_t>(s)];
        support[it] = 1;
        for (std::size_t j = 0; j < d; ++j) proto[k][j] += e[it * d + j];
      }
      double n = 0;
      for (double v : proto[k]) n += v * v;
      n = n > 0 ? 1.0 / std::sqrt(n) : 0.0;
      for (double& v : proto[k]) v *= n;
    }
    for (std::size_t k = 0; k < classes.size(); ++k)
      for (std::size_t q : byClass[classes[k]]) {
        if (support[q]) continue;
        std::size_t best = 0;
        double bestSim = -1e300;
        for (std::size_t c = 0; c < classes.size(); ++c) {
          double sim = 0;
          for (std::size_t j = 0; j < d; ++j) sim += proto[c][j] * e[q * d + j];
          if (sim > bestSim) {
            bestSim = sim;
            best = c;
          }
        }
        right += best == k;
        ++r.queries;
      }
  }
  r.accuracy = r.queries ? static_cast<double>(right) / static_cast<double>(r.queries) : 0.0;
  return r;
}

namespace {

std::vector<std::string> listDir(const std::string& dir, bool dirs) {
  std::vector<std::string> out;
  DIR* d = ::opendir(dir.c_str());
  if (!d) return out;
  while (dirent* e = ::readdir(d)) {
    std::string name = e->d_name;
    if (name.empty() || name[0] == '.') continue;
    struct stat st {};
    if (::stat((dir + "/" + name).c_str(), &st) != 0) continue;
    if (dirs == S_ISDIR(st.st_mode)) out.push_back(name);
  }
  ::closedir(d);
  std::sort(out.begin(), out.end());
  return out;
}

bool isImage(std::string name) {
  std::transform(name.begin(), name.end(), name.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  for (const char* ext : {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff"}) {
    const std::string e = ext;
    if (name.size() > e.size() && name.compare(name.size() - e.size(), e.size(), e) == 0) return true;
  }
  return false;
}

}  // namespace

LabelledImages listImageFolder(const std::string& dir, int maxPerClass) {
  struct stat st {};
  REEF_CHECK(::stat(dir.c_str(), &st) == 0 && S_ISDIR(st.st_mode), dir, ": not a folder (expected DIR/<class>/<image>)");
  LabelledImages r;
  for (const auto& cls : listDir(dir, true)) {
    std::vector<std::string> files;
    for (const auto& f : listDir(dir + "/" + cls, false))
      if (isImage(f)) files.push_back(f);
    if (files.empty()) continue;
    if (maxPerClass > 0 && files.size() > static_cast<std::size_t>(maxPerClass)) files.resize(static_cast<std::size_t>(maxPerClass));
    const auto label = static_cast<std::int64_t>(r.classNames.size());
    r.classNames.push_back(cls);
    for (const auto& f : files) {
      r.paths.push_back(dir + "/" + cls + "/" + f);
      r.labels.push_back(label);
    }
  }
  REEF_CHECK(r.classNames.size() >= 2, dir, ": an evaluation folder needs at least two class folders with images "
             "(DIR/<class>/<image>), found ", r.classNames.size());
  return r;
}

}  // namespace reef
