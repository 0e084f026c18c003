#pragma once
// A small synthetic reef project with the true classes as the user's classes (as if every cluster
// had been merged and named correctly), built once per test binary and copied per test.

#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>
#include <vector>

#include "core/project/curation.h"
#include "core/project/demo.h"
#include "core/project/embed_service.h"
#include "core/project/project.h"
#include "core/store/database.h"
#include "core/util/error.h"
#include "core/util/fileio.h"
#include "core/util/job.h"
#include "tests/common/temp_dir.h"

namespace reef::testing {

// A fresh folder removed when the test program exits (scratchDir): a training test copies the
// labelled reef project several times (hundreds of MB each), and before this every run left its
// copies in /tmp (41 GB had piled up on the development machine; a CI run once ran out of disk).
// REEF_KEEP_TEST_DIRS=1 keeps them for a look.
inline std::string makeTempDir(const char* tag) { return scratchDir(std::string("reef-") + tag); }

inline void copyFile(const std::string& from, const std::string& to) { writeFileAtomic(to, readFile(from)); }

// Replaces the current clustering by one cluster per true class, each named and given its class.
// Returns the number of classes.
inline int labelByTruth(Project& p, const std::string& labelsCsv) {
  std::ifstream in(labelsCsv);
  std::string line;
  std::getline(in, line);  // header
  std::vector<std::int64_t> seqs;
  std::vector<int> labels;
  std::map<std::string, int> index;
  std::vector<std::string> names;
  while (std::getline(in, line)) {
    const auto comma = line.find(',');
    if (comma == std::string::npos) continue;
    const std::string cls = line.substr(comma + 1);
    auto it = index.find(cls);
    if (it == index.end()) {
      it = index.emplace(cls, static_cast<int>(names.size())).first;
      names.push_back(cls);
    }
    seqs.push_back(std::stoll(line.substr(0, comma)));
    labels.push_back(it->second);
  }
  const std::int64_t model = findModel(p.db(), "classic-v1");
  const std::int64_t clustering = saveClustering(p, model, Json::object().set("truth", true), seqs, labels, {});
  Database& db = p.db();
  Transaction tx(db);
  for (std::size_t k = 0; k < names.size(); ++k) {
    db.prepare("INSERT INTO classes(name) VALUES (?)").bind(1, names[k]).run();
    const std::int64_t cls = db.lastInsertId();
    std::int64_t member = 0;
    for (std::size_t i = 0; i < seqs.size() && !member; ++i)
      if (labels[i] == static_cast<int>(k)) member = seqs[i];
    db.prepare(
          "UPDATE clusters SET class_id = ?, name = ? WHERE id = (SELECT cluster_id FROM cluster_members WHERE "
          "clustering_id = ? AND sequence_id = ?)")
        .bind(1, cls)
        .bind(2, names[k])
        .bind(3, clustering)
        .bind(4, member)
        .run();
  }
  tx.commit();
  return static_cast<int>(names.size());
}

// The labelled synthetic reef project (built once; the path of a fresh copy per call).
inline std::string labelledReefCopy(const std::string& destDir) {
  static std::string master;
  if (master.empty()) {
    const std::string dir = makeTempDir("train-fixture");
    DemoOptions o;
    o.synth.frames = 80;
    o.synth.width = 480;
    o.synth.height = 360;
    SilentJobContext ctx;
    DemoResult r = buildDemo(dir, o, ctx);
    {
      auto p = Project::open(r.projectPath);
      labelByTruth(*p, r.labelsPath);
    }
    master = r.projectPath;
  }
  static int n = 0;
  const std::string path = destDir + "/reef" + std::to_string(++n) + ".reef";
  {
    // A consistent copy through SQLite (the master is in WAL mode).
    auto p = Project::open(master, OpenMode::ReadWrite);
    p->db().exec("VACUUM INTO '" + path + "'");
  }
  return path;
}

}  // namespace reef::testing
