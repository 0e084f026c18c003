#pragma once
// Shared test fixtures for curation: a project with sequences clustered round-robin, and a text
// snapshot of tables for before/after comparisons. Header-only, for tests and test tools.

#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "core/project/curation.h"
#include "core/project/project.h"
#include "core/store/database.h"

namespace reef::testing {

// A new project at `path` with one source and `n` tracked sequences clustered round-robin into `k`
// clusters (the current clustering).
inline std::unique_ptr<Project> makeRoundRobinProject(const std::string& path, int n, int k) {
  auto p = Project::create(path);
  Database& db = p->db();
  Transaction tx(db);
  db.exec("INSERT INTO sources(id, path, kind, width, height, fps, frame_count) VALUES (1, 'v.mp4', 'video', 640, 480, 10, 100)");
  std::vector<std::int64_t> seqs;
  std::vector<int> labels;
  auto& s = db.prepare("INSERT INTO sequences(source_id, kind, first_frame, last_frame, length) VALUES (1, 'tracked', 0, 1, 2)");
  for (int i = 0; i < n; ++i) {
    s.run();
    seqs.push_back(db.lastInsertId());
    labels.push_back(i % k);
  }
  tx.commit();
  saveClustering(*p, 0, Json::object().set("k", k), seqs, labels, {});
  return p;
}

// The rows of each query (up to six columns each) as text, one block per query.
inline std::string tableSnapshot(Project& p, const std::vector<const char*>& queries) {
  std::ostringstream out;
  for (const char* sql : queries) {
    auto& q = p.db().prepare(sql);
    while (q.step()) {
      for (int c = 0; c < 6; ++c) out << q.text(c) << ",";
      out << "\n";
    }
    q.reset();
    out << "--\n";
  }
  return out.str();
}

}  // namespace reef::testing
