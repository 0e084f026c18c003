#pragma once
// Shared test fixtures for curation: a project with sequences clustered round-robin, and a text
// snapshot of tables for before/after comparisons. Header-only, for tests and test tools.

#include <functional>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "core/project/curation.h"
#include "core/project/project.h"
#include "core/store/database.h"
#include "core/util/error.h"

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

// One random step of the curation property tests and the kill harness: merge, split, move, assign
// (creating up to four classes), review, undo, redo or delete a class. `afterExtraCall` runs after
// a step's first call when the step makes two (the class it then assigns). A move refused because
// the sequence is already in the target is the only error swallowed; any other propagates.
inline void randomEditStep(Curation& c, std::mt19937& rng, long step, const std::function<void()>& afterExtraCall = {}) {
  auto pick = [&](size_t size) { return static_cast<size_t>(std::uniform_int_distribution<size_t>(0, size - 1)(rng)); };
  auto cl = c.clusters();
  REEF_CHECK(!cl.empty(), "the clustering has no clusters");
  int action = static_cast<int>(pick(8));
  try {
    if (action == 0 && cl.size() >= 2) {
      size_t a = pick(cl.size()), b = pick(cl.size());
      if (a != b) c.merge({cl[a].id, cl[b].id});
    } else if (action == 1) {
      auto& target = cl[pick(cl.size())];
      auto m = c.members(target.id);
      if (m.size() >= 2) {
        std::vector<std::vector<std::int64_t>> g(2);
        for (size_t i = 0; i < m.size(); ++i) g[i < m.size() / 2 ? 0 : 1].push_back(m[i]);
        c.split(target.id, g);
      }
    } else if (action == 2) {
      auto m = c.members(cl[pick(cl.size())].id);
      std::int64_t to = pick(3) == 0 ? 0 : cl[pick(cl.size())].id;
      c.moveSequences({m[pick(m.size())]}, to);
    } else if (action == 3) {
      if (c.classes().size() < 4) {
        c.createClass("class" + std::to_string(step), "#112233");
        if (afterExtraCall) afterExtraCall();
      }
      auto classes = c.classes();
      c.assignClass({cl[pick(cl.size())].id}, classes[pick(classes.size())].id);
    } else if (action == 4) {
      c.setReviewed({cl[pick(cl.size())].id}, pick(2) == 0);
    } else if (action == 5 && c.canUndo()) {
      c.undo();
    } else if (action == 6 && c.canRedo()) {
      c.redo();
    } else if (action == 7 && !c.classes().empty() && pick(4) == 0) {
      c.deleteClass(c.classes()[0].id);
    }
  } catch (const Error& e) {
    if (std::string(e.what()).find("already in cluster") == std::string::npos) throw;
  }
}

}  // namespace reef::testing
