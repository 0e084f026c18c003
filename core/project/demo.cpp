#include "core/project/demo.h"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <map>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "core/project/cluster_service.h"
#include "core/project/embed_service.h"
#include "core/project/import.h"
#include "core/project/project.h"
#include "core/util/error.h"
#include "core/util/fileio.h"
#include "core/util/job.h"
#include "core/store/database.h"

namespace reef {

Json DemoResult::toJson() const {
  return Json::object().set("project", projectPath).set("data", dataDir).set("labels", labelsPath).set("reused", reused);
}

std::int64_t writeSynthLabels(Project& project, const std::string& dataDir, const std::string& csvPath) {
  std::map<std::int64_t, cv::Mat> masks;  // frame -> mask (loaded once each)
  auto maskOf = [&](std::int64_t frame) -> const cv::Mat& {
    auto it = masks.find(frame);
    if (it == masks.end()) {
      char name[32];
      std::snprintf(name, sizeof name, "/masks/%06lld.png", static_cast<long long>(frame));
      cv::Mat m = cv::imread(dataDir + name, cv::IMREAD_GRAYSCALE);
      REEF_CHECK(!m.empty(), dataDir, name, ": missing ground-truth mask");
      it = masks.emplace(frame, m).first;
    }
    return it->second;
  };
  std::ostringstream out;
  out << "sequence_id,class\n";
  std::int64_t written = 0;
  auto& q = project.db().prepare("SELECT sequence_id, frame_index, x, y, w, h FROM patches ORDER BY sequence_id, ord");
  std::int64_t current = 0;
  std::vector<int> votes(kSynthClassCount, 0);
  auto flush = [&] {
    if (!current) return;
    int best = static_cast<int>(std::max_element(votes.begin(), votes.end()) - votes.begin());
    out << current << "," << synthClassName(best) << "\n";
    ++written;
    std::fill(votes.begin(), votes.end(), 0);
  };
  while (q.step()) {
    std::int64_t seq = q.int64(0);
    if (seq != current) {
      flush();
      current = seq;
    }
    const cv::Mat& m = maskOf(q.int64(1));
    int cx = static_cast<int>(q.int64(2) + q.int64(4) / 2), cy = static_cast<int>(q.int64(3) + q.int64(5) / 2);
    if (cx >= 0 && cy >= 0 && cx < m.cols && cy < m.rows) {
      int c = m.at<unsigned char>(cy, cx);
      if (c < kSynthClassCount) ++votes[static_cast<size_t>(c)];
    }
  }
  q.reset();
  flush();
  writeFileAtomic(csvPath, out.str());
  return written;
}

namespace {
void makeDir(const std::string& dir) {
  if (::mkdir(dir.c_str(), 0755) != 0 && errno != EEXIST) REEF_FAIL(dir, ": cannot create (", std::strerror(errno), ")");
}
void removeProjectFiles(const std::string& path) {
  for (const char* suffix : {"", "-wal", "-shm", "-journal"}) ::unlink((path + suffix).c_str());
}
}  // namespace

const OptionTable<DemoOptions>& DemoOptions::table() {
  using O = DemoOptions;
  static const OptionTable<O> t = OptionTable<O>()
                                      .nest(&O::synth, SynthOptions::table())
                                      .flag("rebuild", &O::rebuild, "rebuild even if DIR/demo.reef exists");
  return t;
}

DemoResult buildDemo(const std::string& dir, const DemoOptions& options, JobContext& ctx) {
  options.synth.check();
  DemoResult result;
  makeDir(dir);
  result.projectPath = dir + "/demo.reef";
  result.dataDir = dir + "/synth";
  if (!options.rebuild && pathExists(result.projectPath)) {
    // Checks that it is a usable project and upgrades one made by an older ReefSearch (the GUI and
    // the walkthrough open the demo for writing anyway; read-only it would be refused as "older").
    Project::open(result.projectPath, OpenMode::ReadWrite);
    result.reused = true;
    result.labelsPath = dir + "/demo.labels.csv";
    ctx.note("using the existing demo project " + result.projectPath + " (rebuild it to start afresh)");
    return result;
  }

  ctx.note("writing the synthetic reef to " + result.dataDir);
  writeSynthDataset(options.synth, result.dataDir, ctx);

  const std::string tmp = dir + "/.demo-building.reef";
  removeProjectFiles(tmp);
  try {
    {
      auto project = Project::create(tmp);
      ImportOptions import;
      ctx.note("tracking patch sequences");
      runRecordedJob(*project, "track", import.toJson(), [&] {
        ImportReport r = importSource(*project, result.dataDir + "/reef.avi", import, ctx);
        ctx.note("tracked " + std::to_string(r.stats.sequences) + " sequences and " +
                 std::to_string(r.stats.randomSequences) + " random patches from " +
                 std::to_string(r.stats.framesSampled) + " frames");
      });
      // Every further stage the engine has: embeddings with the classic backend (no download) and
      // the Ward over-clustering the workbench curates.
      EmbedOptions embed;
      ctx.note("embedding sequences (" + embed.backend.backend + " backend)");
      runRecordedJob(*project, "embed", embed.toJson(), [&] {
        EmbedReport r = embedSequences(*project, embed, ctx);
        ctx.note("embedded " + std::to_string(r.embedded) + " sequences (" + std::to_string(r.dim) + " values each)");
      });
      ClusterOptions cluster;
      ctx.note("over-clustering with Ward");
      runRecordedJob(*project, "cluster", cluster.toJson(), [&] {
        ClusterReport r = clusterProject(*project, cluster, ctx);
        ctx.note("clustered into " + std::to_string(r.clusters) + " clusters");
      });
      project->db().exec("PRAGMA wal_checkpoint(TRUNCATE)");
    }
    {
      auto project = Project::open(tmp, OpenMode::ReadWrite);
      result.labelsPath = dir + "/demo.labels.csv";
      writeSynthLabels(*project, result.dataDir, result.labelsPath);
    }
    removeProjectFiles(result.projectPath);
    if (::rename(tmp.c_str(), result.projectPath.c_str()) != 0)
      REEF_FAIL(result.projectPath, ": cannot move the demo project into place (", std::strerror(errno), ")");
  } catch (...) {
    removeProjectFiles(tmp);
    throw;
  }
  return result;
}

}  // namespace reef
