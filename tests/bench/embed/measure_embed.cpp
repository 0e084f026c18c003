// measure_embed: the measurements behind the sequence-embedding default (core/embed/README.md).
//
// For each data set, tracks it into a temporary project, labels every patch from ground truth,
// describes every patch of the labelled sequences with the chosen backend, and writes, for each
// sequence-embedding rule, the sequence embeddings made by the real code (selectPatches +
// aggregateSequence) as OUTDIR/<set>_<backend>_<rule>.npy, plus OUTDIR/<set>_labels.npy and
// OUTDIR/<set>_lengths.npy. sequence_rule_purity.py then clusters them (Ward) and scores purity.
//
// Data sets:
//  - synth:   the synthetic reef (core/synth), labels = majority class of the mask inside each box;
//  - seathru: ../shared/data/seathru_d3/sequence (an image folder) when present, labels = majority
//             of the point labels of sequence_points.csv inside each box (unlabelled boxes ignored).
// A sequence's label is the majority of its patches' labels.
//
// usage: measure_embed OUTDIR [--backend classic|resnet18] [--weights FILE] [--frames N] [--seed S]
//                      [--no-seathru]

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "core/embed/descriptor.h"
#include "core/embed/sequence_embedding.h"
#include "core/project/import.h"
#include "core/project/project.h"
#include "core/synth/synth.h"
#include "core/util/job.h"
#include "core/util/npy.h"

using namespace reef;
namespace fs = std::filesystem;

namespace {

struct PatchRow {
  std::int64_t id, sequence, ord, frame;
  cv::Rect box;
  int label = -1;
};

std::vector<PatchRow> loadPatches(Project& p) {
  std::vector<PatchRow> rows;
  auto& s = p.db().prepare("SELECT id, sequence_id, ord, frame_index, x, y, w, h FROM patches ORDER BY sequence_id, ord");
  while (s.step())
    rows.push_back({s.int64(0), s.int64(1), s.int64(2), s.int64(3),
                    cv::Rect(static_cast<int>(s.int64(4)), static_cast<int>(s.int64(5)), static_cast<int>(s.int64(6)),
                             static_cast<int>(s.int64(7))),
                    -1});
  s.reset();
  return rows;
}

int majority(const std::map<int, int>& votes) {
  int best = -1, count = 0;
  for (const auto& [label, n] : votes)
    if (n > count) best = label, count = n;
  return best;
}

void run(const std::string& out, const std::string& set, Project& project, std::vector<PatchRow>& patches,
         const BackendOptions& bo) {
  // Sequences and their labels.
  std::map<std::int64_t, std::vector<std::size_t>> bySeq;
  for (std::size_t i = 0; i < patches.size(); ++i) bySeq[patches[i].sequence].push_back(i);
  std::vector<std::int64_t> seqIds;
  std::vector<double> labels, lengths;
  for (const auto& [seq, idx] : bySeq) {
    std::map<int, int> votes;
    for (auto i : idx)
      if (patches[i].label >= 0) ++votes[patches[i].label];
    int l = majority(votes);
    if (l < 0) continue;
    seqIds.push_back(seq);
    labels.push_back(l);
    lengths.push_back(static_cast<double>(idx.size()));
  }
  std::printf("%s: %zu labelled sequences of %zu, %zu patches\n", set.c_str(), seqIds.size(), bySeq.size(),
              patches.size());
  // Describe every patch of the labelled sequences.
  auto backend = createBackend(bo);
  std::map<std::int64_t, std::vector<float>> desc;  // patch id -> flattened descriptor
  std::vector<cv::Mat> batch;
  std::vector<std::int64_t> batchIds;
  std::size_t dim = 0;
  auto flush = [&] {
    if (batch.empty()) return;
    DescriptorBatch d = backend->describe(batch);
    dim = d.imageSize();
    for (std::size_t i = 0; i < batch.size(); ++i)
      desc[batchIds[i]].assign(d.image(static_cast<int>(i)), d.image(static_cast<int>(i)) + dim);
    batch.clear();
    batchIds.clear();
  };
  for (auto seq : seqIds) {
    for (auto i : bySeq[seq]) {
      auto& s = project.db().prepare("SELECT image FROM patches WHERE id = ?");
      s.bind(1, patches[i].id);
      s.step();
      batch.push_back(cv::imdecode(s.blob(0), cv::IMREAD_COLOR));
      s.reset();
      batchIds.push_back(patches[i].id);
      if (batch.size() == 32) flush();
    }
  }
  flush();
  const std::string tag = out + "/" + set + "_" + bo.backend;
  writeNpyF64(out + "/" + set + "_labels.npy", {static_cast<std::int64_t>(labels.size())}, labels.data());
  writeNpyF64(out + "/" + set + "_lengths.npy", {static_cast<std::int64_t>(lengths.size())}, lengths.data());
  std::vector<std::string> rules = {"first", "middle", "mean-2", "mean-4", "mean-8", "mean-all"};
  for (int seed = 0; seed < 3; ++seed) rules.push_back("random@" + std::to_string(seed));
  for (const auto& ruleName : rules) {
    SequenceEmbeddingOptions rule;
    if (ruleName.rfind("random@", 0) == 0) rule = SequenceEmbeddingOptions::parse("random", std::stoull(ruleName.substr(7)));
    else rule = SequenceEmbeddingOptions::parse(ruleName);
    std::vector<float> m(seqIds.size() * dim);
    for (std::size_t q = 0; q < seqIds.size(); ++q) {
      const auto& idx = bySeq[seqIds[q]];
      std::vector<const float*> chosen;
      for (int c : selectPatches(static_cast<int>(idx.size()), seqIds[q], rule))
        chosen.push_back(desc[patches[idx[static_cast<std::size_t>(c)]].id].data());
      aggregateSequence(chosen, dim, m.data() + q * dim);
    }
    std::string fname = ruleName;
    std::replace(fname.begin(), fname.end(), '@', '_');
    writeNpyF32(tag + "_" + fname + ".npy", {static_cast<std::int64_t>(seqIds.size()), static_cast<std::int64_t>(dim)},
                m.data());
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: measure_embed OUTDIR [--backend classic|resnet18] [--weights FILE] [--frames N] [--seed S]\n");
    return 2;
  }
  const std::string out = argv[1];
  BackendOptions bo;
  bo.threads = 2;
  bo.batchSize = 32;
  int frames = 150;
  std::uint64_t seed = 1;
  bool seathruToo = true;
  for (int i = 2; i < argc; ++i) {
    std::string a = argv[i];
    std::string v = i + 1 < argc ? argv[i + 1] : "";
    if (a == "--backend") bo.backend = v, ++i;
    else if (a == "--weights") bo.weights = v, ++i;
    else if (a == "--frames") frames = std::atoi(v.c_str()), ++i;
    else if (a == "--seed") seed = std::stoull(v), ++i;
    else if (a == "--no-seathru") seathruToo = false;
  }
  if (bo.backend == "resnet18" && bo.weights.empty()) bo.weights = "random";
  try {
    fs::create_directories(out);
    SilentJobContext ctx;
    {  // synthetic reef
      const std::string dir = out + "/synth";
      if (!fs::exists(dir + "/reef.avi")) {
        SynthOptions so;
        so.seed = seed;
        so.frames = frames;
        writeSynthDataset(so, dir, ctx);
      }
      const std::string path = out + "/synth.reef";
      if (!fs::exists(path)) {
        auto p = Project::create(path);
        importSource(*p, dir + "/reef.avi", ImportOptions{}, ctx);
      }
      auto p = Project::open(path);
      auto patches = loadPatches(*p);
      std::map<std::int64_t, cv::Mat> masks;
      for (auto& r : patches) {
        auto it = masks.find(r.frame);
        if (it == masks.end()) {
          char name[64];
          std::snprintf(name, sizeof name, "/masks/%06lld.png", static_cast<long long>(r.frame));
          it = masks.emplace(r.frame, cv::imread(dir + name, cv::IMREAD_GRAYSCALE)).first;
        }
        cv::Rect box = r.box & cv::Rect(0, 0, it->second.cols, it->second.rows);
        std::map<int, int> votes;
        for (int y = box.y; y < box.y + box.height; y += 2)
          for (int x = box.x; x < box.x + box.width; x += 2) ++votes[it->second.at<unsigned char>(y, x)];
        r.label = majority(votes);
      }
      run(out, "synth", *p, patches, bo);
    }
    const std::string seathru = std::string(REEF_SOURCE_DIR) + "/../shared/data/seathru_d3";
    if (seathruToo && fs::exists(seathru + "/sequence")) {
      const std::string path = out + "/seathru.reef";
      if (!fs::exists(path)) {
        auto p = Project::create(path);
        importSource(*p, seathru + "/sequence", ImportOptions{}, ctx);
      }
      auto p = Project::open(path);
      std::vector<std::string> files;
      for (const auto& e : fs::directory_iterator(seathru + "/sequence")) files.push_back(e.path().filename().string());
      std::sort(files.begin(), files.end());
      std::map<std::string, std::vector<std::pair<cv::Point, int>>> points;
      std::map<std::string, int> classes;
      std::ifstream csv(seathru + "/sequence_points.csv");
      std::string line;
      std::getline(csv, line);
      while (std::getline(csv, line)) {
        std::stringstream ss(line);
        std::string image, row, col, label;
        std::getline(ss, image, ',');
        std::getline(ss, row, ',');
        std::getline(ss, col, ',');
        std::getline(ss, label, ',');
        int id = classes.emplace(label, static_cast<int>(classes.size())).first->second;
        points[image].push_back({cv::Point(std::atoi(col.c_str()), std::atoi(row.c_str())), id});
      }
      auto patches = loadPatches(*p);
      for (auto& r : patches) {
        if (r.frame < 0 || r.frame >= static_cast<std::int64_t>(files.size())) continue;
        std::map<int, int> votes;
        for (const auto& [pt, id] : points[files[static_cast<std::size_t>(r.frame)]])
          if (r.box.contains(pt)) ++votes[id];
        r.label = majority(votes);
      }
      run(out, "seathru", *p, patches, bo);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
