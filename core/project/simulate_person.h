#pragma once
// The simulated person of core/project/simulate.cpp (its internals, included by that file only):
// the ground truth, the Mirror of what the person sees per cluster, coverage measured from the
// project, and phase e, the corrections of impure labelled clusters (see simulate.h for the flows
// and their action counts).

#include <algorithm>
#include <cstdio>
#include <map>
#include <string>
#include <unordered_map>
#include <vector>

#include "core/project/assist.h"
#include "core/project/cluster_service.h"
#include "core/project/curation.h"
#include "core/project/project.h"
#include "core/project/simulate.h"
#include "core/store/database.h"
#include "core/util/error.h"
#include "core/util/job.h"

namespace reef::simulate_detail {

struct Truth {
  std::vector<std::string> names;                 // class index -> name, most frequent first
  std::unordered_map<std::int64_t, int> of;       // sequence -> class index
  std::int64_t total = 0;
};

// What the simulated person knows and sees: per cluster, how many members of each true class it
// holds, and the class the project says it has. Kept in step with the project through EditResults.
class Mirror {
 public:
  Mirror(Project& p, Curation& c, const Truth& t) : m_cur(c), m_truth(t) {
    std::unordered_map<std::int64_t, std::vector<std::int64_t>> members;
    auto& q = p.db().prepare("SELECT sequence_id, cluster_id FROM cluster_members WHERE clustering_id = ?");
    q.bind(1, c.clusteringId());
    while (q.step()) members[q.int64(1)].push_back(q.int64(0));
    q.reset();
    for (const auto& row : c.clusters()) load(row, members[row.id]);
  }

  void update(const EditResult& r) {
    for (auto id : r.removedClusters) m_cl.erase(id);
    std::vector<std::int64_t> ids = r.changedClusters;
    ids.insert(ids.end(), r.addedClusters.begin(), r.addedClusters.end());
    for (auto id : ids) {
      std::vector<std::int64_t> members = m_cur.members(id);
      if (members.empty()) {
        m_cl.erase(id);
        continue;
      }
      load(m_cur.cluster(id), members);
    }
  }

  // The true class most members have (-1: no member has a known class).
  int majority(std::int64_t id) const {
    const auto& h = m_cl.at(id).hist;
    int best = -1;
    std::int64_t n = 0;
    for (size_t c = 0; c < h.size(); ++c)
      if (h[c] > n) {
        n = h[c];
        best = static_cast<int>(c);
      }
    return best;
  }

  double coverage() const {
    std::int64_t ok = 0;
    for (const auto& [id, c] : m_cl) {
      if (c.junk || !c.classId) continue;
      auto it = m_classIndex.find(c.classId);
      if (it != m_classIndex.end()) ok += c.hist[static_cast<size_t>(it->second)];
    }
    return m_truth.total ? static_cast<double>(ok) / static_cast<double>(m_truth.total) : 0.0;
  }

  void mapClass(std::int64_t classId, int index) { m_classIndex[classId] = index; }
  std::int64_t classId(std::int64_t cluster) const { return m_cl.at(cluster).classId; }
  std::int64_t size(std::int64_t cluster) const { return m_cl.at(cluster).size; }
  bool reviewed(std::int64_t cluster) const { return m_cl.at(cluster).reviewed; }
  std::vector<std::int64_t> ids() const {
    std::vector<std::int64_t> v;
    for (const auto& [id, c] : m_cl) v.push_back(id);
    std::sort(v.begin(), v.end());
    return v;
  }

 private:
  struct Cluster {
    std::vector<std::int64_t> hist;
    std::int64_t classId = 0, size = 0;
    bool junk = false, reviewed = false;
  };
  void load(const ClusterRow& row, const std::vector<std::int64_t>& members) {
    Cluster c;
    c.hist.assign(m_truth.names.size(), 0);
    for (auto s : members) {
      auto it = m_truth.of.find(s);
      if (it != m_truth.of.end()) ++c.hist[static_cast<size_t>(it->second)];
    }
    c.classId = row.classId;
    c.junk = row.junk;
    c.reviewed = row.reviewed;
    c.size = static_cast<std::int64_t>(members.size());
    m_cl[row.id] = std::move(c);
  }

  Curation& m_cur;
  const Truth& m_truth;
  std::unordered_map<std::int64_t, Cluster> m_cl;
  std::unordered_map<std::int64_t, int> m_classIndex;
};

// Coverage measured afresh from the project's tables (not from the mirror).
inline double measureCoverage(Project& p, std::int64_t clustering, const Truth& t) {
  std::unordered_map<std::int64_t, std::string> got;
  auto& q = p.db().prepare(
      "SELECT m.sequence_id, k.name FROM cluster_members m JOIN clusters c ON c.id = m.cluster_id "
      "JOIN classes k ON k.id = c.class_id WHERE m.clustering_id = ? AND c.junk = 0");
  q.bind(1, clustering);
  std::int64_t ok = 0;
  while (q.step()) {
    auto it = t.of.find(q.int64(0));
    if (it != t.of.end() && t.names[static_cast<size_t>(it->second)] == q.text(1)) ++ok;
  }
  q.reset();
  return t.total ? static_cast<double>(ok) / static_cast<double>(t.total) : 0.0;
}

inline std::int64_t editsMade(Project& p, std::int64_t clustering) {
  auto& q = p.db().prepare("SELECT count(*) FROM journal WHERE clustering_id = ? AND undone = 0");
  q.bind(1, clustering);
  q.step();
  std::int64_t n = q.int64(0);
  q.reset();
  return n;
}

inline void finish(FlowResult& r, Project& p, Curation& cur, const Truth& t, double target) {
  r.actions = r.classActions + r.viewActions + r.keyActions + r.clickActions;
  r.coverage = measureCoverage(p, cur.clusteringId(), t);
  r.reached = r.coverage >= target;
  r.edits = editsMade(p, cur.clusteringId());
  r.clustersAtEnd = static_cast<std::int64_t>(cur.clusters().size());
}

inline void progress(JobContext& ctx, const std::string& flow, double coverage, double target) {
  ctx.checkCancelled();
  char text[128];
  std::snprintf(text, sizeof text, "%s (coverage %.1f%%)", flow.c_str(), 100 * coverage);
  ctx.report(static_cast<std::int64_t>(std::min(coverage, target) * 1000), static_cast<std::int64_t>(target * 1000), text);
}

// e. corrections: a person who knows the truth fixes impure labelled clusters by moving the
// misplaced sequences out (select them, N = a new cluster, its class digit). Assisted (the
// workbench): clusters by increasing cohesion, each cluster's filmstrip most atypical first; plain
// (the paper's tool): clusters in list order (largest first), members in stored order. Cost: a view
// per cluster looked at, a key per further page of `pageSize` members scrolled to reach the last
// misplaced one, to select them a click per lone misplaced sequence and two (click, Shift+click) per
// run of consecutive ones of one class, two keys per class they go to.
template <typename Apply>
void correctClusters(Project& p, Curation& cur, Mirror& mirror, const Truth& t, const std::vector<std::int64_t>& classOf,
                     const SimulationOptions& o, bool assisted, FlowResult& r, JobContext& ctx, Apply apply) {
  std::vector<std::int64_t> order;
  for (auto id : mirror.ids())
    if (mirror.classId(id)) order.push_back(id);
  if (assisted) {
    // The "not reviewed" filter first (what a re-clustering flagged), each part by cohesion.
    const std::map<std::int64_t, double> cohesion = clusterCohesion(p, cur);
    auto of = [&](std::int64_t id) {
      auto it = cohesion.find(id);
      return it == cohesion.end() ? 2.0 : it->second;
    };
    std::stable_sort(order.begin(), order.end(), [&](std::int64_t a, std::int64_t b) {
      if (mirror.reviewed(a) != mirror.reviewed(b)) return !mirror.reviewed(a);
      return of(a) < of(b);
    });
  } else {
    std::stable_sort(order.begin(), order.end(), [&](std::int64_t a, std::int64_t b) { return mirror.size(a) > mirror.size(b); });
  }
  std::unordered_map<std::int64_t, int> indexOf;  // class id -> truth index
  for (size_t k = 0; k < classOf.size(); ++k)
    if (classOf[k]) indexOf[classOf[k]] = static_cast<int>(k);
  double coverage = mirror.coverage();
  bool opened = false;
  for (auto id : order) {
    if (coverage >= o.targetCoverage) break;
    auto ci = indexOf.find(mirror.classId(id));
    if (ci == indexOf.end()) continue;
    if (!opened) {
      ++r.viewActions;  // sort the overview (by cohesion, or not at all) and start
      opened = true;
    }
    ++r.viewActions;  // open the cluster
    ++r.clustersViewed;
    // A cluster most of whose members belong to another class gets that class (its digit) first.
    int truthIndex = ci->second;
    const int maj = mirror.majority(id);
    if (maj >= 0 && maj != truthIndex && classOf[static_cast<size_t>(maj)]) {
      ++r.keyActions;
      apply(cur.assignClass({id}, classOf[static_cast<size_t>(maj)]));
      truthIndex = maj;
      ++r.clustersRelabelled;
    }
    // Misplaced members (known truth of another class that has a key) of a group, for a class.
    auto misplaced = [&](const std::vector<std::int64_t>& group, int cls) {
      std::int64_t n = 0;
      for (auto s : group) {
        auto it = t.of.find(s);
        n += it != t.of.end() && it->second != cls && classOf[static_cast<size_t>(it->second)];
      }
      return n;
    };
    auto majorityOf = [&](const std::vector<std::int64_t>& group) {
      std::map<int, std::int64_t> h;
      for (auto s : group) {
        auto it = t.of.find(s);
        if (it != t.of.end() && classOf[static_cast<size_t>(it->second)]) ++h[it->second];
      }
      int best = -1;
      std::int64_t n = 0;
      for (const auto& [k, c] : h)
        if (c > n) {
          n = c;
          best = k;
        }
      return best;
    };
    // The workbench's split (S: Ward on the members' embeddings, with a preview): accepted when it
    // puts at least two misplaced sequences apart (S, accept, the new part's digit), else declined
    // (S, Esc). Repeated while it pays; what is left is moved by hand below.
    if (assisted) {
      for (int tries = 0; tries < 4; ++tries) {
        const std::vector<std::int64_t> all = cur.members(id);
        const std::int64_t before = misplaced(all, truthIndex);
        if (before < 6 || all.size() < 8) break;
        std::vector<std::vector<std::int64_t>> parts;
        try {
          parts = proposeSplit(p, cur, id, 2);
        } catch (const Error&) {
          break;  // members without embeddings: nothing to split on
        }
        if (parts.size() < 2) break;  // identical embeddings: no second part
        r.keyActions += 1;  // S: the preview
        const int other = majorityOf(parts[1]);
        const std::int64_t after =
            misplaced(parts[0], truthIndex) + (other >= 0 ? misplaced(parts[1], other) : static_cast<std::int64_t>(parts[1].size()));
        if (other < 0 || before - after < 2) {
          r.keyActions += 1;  // Esc
          break;
        }
        r.keyActions += 2;  // accept, the new part's class digit
        EditResult split = cur.split(id, parts);
        apply(split);
        REEF_CHECK(!split.addedClusters.empty(), "simulate: a split made no new cluster");
        apply(cur.assignClass({split.addedClusters[0]}, classOf[static_cast<size_t>(other)]));
        ++r.splitsAccepted;
      }
    }
    std::vector<std::int64_t> members = cur.members(id);
    if (assisted) members = orderByAtypicality(p, cur, members);
    std::map<int, std::vector<std::int64_t>> out;  // true class -> misplaced sequences
    std::map<int, std::int64_t> clicks;           // selecting them: a click, or click + Shift+click a run
    std::size_t last = 0;
    int run = -1;  // the class of the run of misplaced sequences the previous member belongs to
    std::size_t runLength = 0;
    auto endRun = [&] {
      if (run >= 0) clicks[run] += runLength > 1 ? 2 : 1;
      run = -1;
      runLength = 0;
    };
    for (std::size_t i = 0; i < members.size(); ++i) {
      auto it = t.of.find(members[i]);
      if (it == t.of.end() || it->second == truthIndex || !classOf[static_cast<size_t>(it->second)]) {
        endRun();
        continue;
      }
      if (it->second != run) endRun();
      run = it->second;
      ++runLength;
      out[it->second].push_back(members[i]);
      last = i;
    }
    endRun();
    if (out.empty()) {
      coverage = mirror.coverage();
      continue;
    }
    r.keyActions += static_cast<std::int64_t>(last / static_cast<std::size_t>(o.pageSize));  // page down
    for (const auto& [k, seqs] : out) {
      r.clickActions += clicks[k];
      r.keyActions += 2;  // N (a new cluster from the selection), its class digit
      EditResult moved = cur.moveSequences(seqs, 0);
      apply(moved);
      REEF_CHECK(!moved.addedClusters.empty(), "simulate: moving sequences out made no new cluster");
      apply(cur.assignClass({moved.addedClusters[0]}, classOf[static_cast<size_t>(k)]));
      r.sequencesMoved += static_cast<std::int64_t>(seqs.size());
    }
    ++r.clustersCorrected;
    coverage = mirror.coverage();
    if (r.clustersCorrected % 8 == 0) progress(ctx, assisted ? "workbench: corrections" : "paper flow: corrections", coverage, o.targetCoverage);
  }
}

// How a re-clustering treated the first pass's labels, against the truth: the labelled sequences
// whose class is wrong, how many of them the new clustering flagged (put in a conflict cluster),
// and how many flags fell on right labels.
inline Json diagnoseInheritance(Project& p, std::int64_t before, std::int64_t after, const Truth& t) {
  auto labels = [&](std::int64_t clustering, std::unordered_map<std::int64_t, std::pair<std::string, bool>>& out) {
    auto& q = p.db().prepare(
        "SELECT m.sequence_id, k.name, c.name = 'conflict: check the class' FROM cluster_members m JOIN clusters c ON "
        "c.id = m.cluster_id JOIN classes k ON k.id = c.class_id WHERE m.clustering_id = ? AND c.junk = 0");
    q.bind(1, clustering);
    while (q.step()) out[q.int64(0)] = {q.text(1), q.int64(2) != 0};
    q.reset();
  };
  std::unordered_map<std::int64_t, std::pair<std::string, bool>> was, now;
  labels(before, was);
  labels(after, now);
  std::int64_t labelled = 0, wrong = 0, flagged = 0, flaggedWrong = 0;
  for (const auto& [seq, cls] : t.of) {
    auto w = was.find(seq);
    if (w == was.end()) continue;
    ++labelled;
    const bool isWrong = w->second.first != t.names[static_cast<size_t>(cls)];
    wrong += isWrong;
    auto n = now.find(seq);
    const bool isFlagged = n != now.end() && n->second.second;
    flagged += isFlagged;
    flaggedWrong += isFlagged && isWrong;
  }
  return Json::object()
      .set("labelled_before", labelled)
      .set("labelled_wrong_before", wrong)
      .set("flagged", flagged)
      .set("flagged_wrong_labels", flaggedWrong)
      .set("flagged_right_labels", flagged - flaggedWrong)
      .set("wrong_labels_not_flagged", wrong - flaggedWrong);
}

}  // namespace reef::simulate_detail
