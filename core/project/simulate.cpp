#include "core/project/simulate.h"

#include <sqlite3.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <unordered_map>
#include <vector>

#include "core/project/assist.h"
#include "core/project/cluster_service.h"
#include "core/project/curation.h"
#include "core/project/project.h"
#include "core/store/database.h"
#include "core/util/csv.h"
#include "core/util/error.h"
#include "core/util/fileio.h"
#include "core/util/job.h"

namespace reef {

// --- options and results -----------------------------------------------------------------------

void SimulationOptions::check() const {
  REEF_CHECK(targetCoverage > 0 && targetCoverage <= 1, "simulate: target coverage must be in (0, 1]");
  REEF_CHECK(paperMaxClasses >= 1, "simulate: the paper flow needs at least one class key");
  REEF_CHECK(pageSize >= 1, "simulate: page size must be at least 1");
  REEF_CHECK(seedPerClass >= 0, "simulate: seeds per class must be >= 0");
  REEF_CHECK(loopPass1Coverage >= 0 && loopPass1Coverage < targetCoverage,
             "simulate: the loop's first-pass coverage must be in [0, target)");
}

Json SimulationOptions::toJson() const {
  return Json::object()
      .set("target_coverage", targetCoverage)
      .set("paper_max_classes", paperMaxClasses)
      .set("page_size", pageSize)
      .set("merge_review", mergeReview)
      .set("merge_min_similarity", mergeMinSimilarity)
      .set("seed_per_class", seedPerClass)
      .set("seed_max", seedMax)
      .set("corrections", corrections)
      .set("loop_pass1_coverage", loopPass1Coverage);
}

Json FlowResult::toJson() const {
  Json j = Json::object()
               .set("flow", flow)
               .set("actions", actions)
               .set("class_actions", classActions)
               .set("view_actions", viewActions)
               .set("key_actions", keyActions)
               .set("click_actions", clickActions)
               .set("clusters_viewed", clustersViewed)
               .set("clusters_labelled", clustersLabelled)
               .set("clusters_junked", clustersJunked)
               .set("merges_accepted", mergesAccepted)
               .set("merges_rejected", mergesRejected)
               .set("seeded", seeded)
               .set("pages", pages)
               .set("tiles_shown", tilesShown)
               .set("tiles_correct", tilesCorrect)
               .set("suggestion_accuracy", tilesShown ? static_cast<double>(tilesCorrect) / static_cast<double>(tilesShown) : 0.0)
               .set("corrections", corrections)
               .set("clusters_corrected", clustersCorrected)
               .set("clusters_relabelled", clustersRelabelled)
               .set("splits_accepted", splitsAccepted)
               .set("sequences_moved", sequencesMoved)
               .set("edits", edits)
               .set("clusters_at_end", clustersAtEnd)
               .set("coverage", coverage)
               .set("reached", reached);
  if (!copyPath.empty()) j.set("copy", copyPath);
  return j;
}

Json SimulationReport::toJson() const {
  return Json::object()
      .set("project", project)
      .set("labels", labels)
      .set("sequences", sequences)
      .set("unknown_sequences", unknownSequences)
      .set("clusters", clusters)
      .set("classes", classes)
      .set("options", options.toJson())
      .set("paper", paper.toJson())
      .set("workbench", ours.toJson())
      .set("loop", loop)
      .set("actions_paper", paper.actions)
      .set("actions_workbench", ours.actions)
      .set("ratio", ratio)
      .set("goal_ratio", 1.0 / 3.0)
      .set("goal_met", ratio <= 1.0 / 3.0 && paper.reached && ours.reached)
      .set("seconds", seconds);
}

// --- ground truth --------------------------------------------------------------------------------

namespace {

bool parseId(const std::string& s, std::int64_t& v) {
  if (s.empty()) return false;
  char* end = nullptr;
  errno = 0;
  long long x = std::strtoll(s.c_str(), &end, 10);
  if (errno || *end != '\0' || x <= 0) return false;
  v = x;
  return true;
}

}  // namespace

std::map<std::int64_t, std::string> readGroundTruth(const std::string& csvPath) {
  auto records = csvRecords(readFile(csvPath), csvPath);
  REEF_CHECK(!records.empty(), csvPath, ": empty; expected a header sequence_id,class and one row per sequence");
  std::map<std::int64_t, std::string> truth;
  size_t start = 0;
  std::int64_t id = 0;
  if (!records[0].second.empty() && !parseId(records[0].second[0], id)) start = 1;  // a header
  for (size_t r = start; r < records.size(); ++r) {
    const auto& [line, f] = records[r];
    REEF_CHECK(f.size() >= 2, csvPath, ":", line, ": expected sequence_id,class");
    REEF_CHECK(parseId(f[0], id), csvPath, ":", line, ": '", f[0], "' is not a sequence id");
    REEF_CHECK(!f[1].empty(), csvPath, ":", line, ": empty class");
    REEF_CHECK(truth.emplace(id, f[1]).second, csvPath, ":", line, ": sequence ", id, " is listed twice");
  }
  REEF_CHECK(!truth.empty(), csvPath, ": no rows");
  return truth;
}

// --- the simulation ------------------------------------------------------------------------------


namespace {

// Copies a project with SQLite's online backup (consistent even with a WAL).
void copyProject(Project& source, const std::string& target) {
  REEF_CHECK(!pathExists(target), target, ": already exists");
  sqlite3* dst = nullptr;
  int rc = sqlite3_open_v2(target.c_str(), &dst, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr);
  if (rc != SQLITE_OK) {
    std::string msg = dst ? sqlite3_errmsg(dst) : "out of memory";
    sqlite3_close(dst);
    REEF_FAIL(target, ": cannot create the working copy (", msg, ")");
  }
  sqlite3_backup* b = sqlite3_backup_init(dst, "main", source.db().handle(), "main");
  if (!b) {
    std::string msg = sqlite3_errmsg(dst);
    sqlite3_close(dst);
    REEF_FAIL(target, ": cannot copy the project (", msg, ")");
  }
  rc = sqlite3_backup_step(b, -1);
  sqlite3_backup_finish(b);
  std::string msg = sqlite3_errmsg(dst);
  sqlite3_close(dst);
  REEF_CHECK(rc == SQLITE_DONE, target, ": copying the project failed (", msg, ")");
}

void removeProjectFiles(const std::string& path) {
  for (const char* suffix : {"", "-wal", "-shm", "-journal"}) ::unlink((path + suffix).c_str());
}

const char* kColours[] = {"#e6194b", "#3cb44b", "#ffe119", "#4363d8", "#f58231", "#911eb4",
                          "#46f0f0", "#f032e6", "#bcf60c", "#fabebe", "#008080", "#e6beff"};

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
double measureCoverage(Project& p, std::int64_t clustering, const Truth& t) {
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

std::int64_t editsMade(Project& p, std::int64_t clustering) {
  auto& q = p.db().prepare("SELECT count(*) FROM journal WHERE clustering_id = ? AND undone = 0");
  q.bind(1, clustering);
  q.step();
  std::int64_t n = q.int64(0);
  q.reset();
  return n;
}

void finish(FlowResult& r, Project& p, Curation& cur, const Truth& t, double target) {
  r.actions = r.classActions + r.viewActions + r.keyActions + r.clickActions;
  r.coverage = measureCoverage(p, cur.clusteringId(), t);
  r.reached = r.coverage >= target;
  r.edits = editsMade(p, cur.clusteringId());
  r.clustersAtEnd = static_cast<std::int64_t>(cur.clusters().size());
}

void progress(JobContext& ctx, const std::string& flow, double coverage, double target) {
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
Json diagnoseInheritance(Project& p, std::int64_t before, std::int64_t after, const Truth& t) {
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

FlowResult runPaper(Project& p, const Truth& t, const SimulationOptions& o, JobContext& ctx) {
  FlowResult r;
  r.flow = "paper";
  Curation cur(p);
  Mirror mirror(p, cur, t);
  std::vector<std::int64_t> classOf(t.names.size(), 0);  // truth index -> class id (0: no key)
  const int keyed = std::min<int>(o.paperMaxClasses, static_cast<int>(t.names.size()));
  for (int c = 0; c < keyed; ++c) {
    cur.createClass(t.names[static_cast<size_t>(c)], kColours[c % 12]);
    ++r.classActions;
    classOf[static_cast<size_t>(c)] = cur.lastCreatedClass();
    mirror.mapClass(classOf[static_cast<size_t>(c)], c);
  }
  // The cluster list, largest first.
  std::vector<std::int64_t> order = mirror.ids();
  std::stable_sort(order.begin(), order.end(), [&](std::int64_t a, std::int64_t b) { return mirror.size(a) > mirror.size(b); });
  double coverage = mirror.coverage();
  for (auto id : order) {
    if (coverage >= o.targetCoverage) break;
    ++r.viewActions;  // open the cluster
    ++r.clustersViewed;
    int maj = mirror.majority(id);
    if (maj >= 0 && classOf[static_cast<size_t>(maj)]) {
      ++r.keyActions;  // the class digit
      mirror.update(cur.assignClass({id}, classOf[static_cast<size_t>(maj)]));
      ++r.clustersLabelled;
      coverage = mirror.coverage();
    }
    ++r.keyActions;  // next
    if (r.clustersViewed % 16 == 0) progress(ctx, "paper flow", coverage, o.targetCoverage);
  }
  if (o.corrections && coverage < o.targetCoverage)
    correctClusters(p, cur, mirror, t, classOf, o, false, r, ctx, [&](const EditResult& e) { mirror.update(e); });
  finish(r, p, cur, t, o.targetCoverage);
  return r;
}

FlowResult runWorkbench(Project& p, const Truth& t, const SimulationOptions& base, JobContext& ctx, double target,
                        bool classesExist) {
  FlowResult r;
  r.flow = "workbench";
  SimulationOptions o = base;
  o.targetCoverage = target;
  Curation cur(p);
  Mirror mirror(p, cur, t);
  Assistant assistant(p, cur);
  auto apply = [&](const EditResult& e) {
    assistant.update(e);
    mirror.update(e);
  };
  // a. classes (a second pass finds them by name)
  std::vector<std::int64_t> classOf(t.names.size(), 0);
  std::map<std::string, std::int64_t> existing;
  if (classesExist)
    for (const auto& c : cur.classes()) existing[c.name] = c.id;
  for (size_t c = 0; c < t.names.size(); ++c) {
    auto it = existing.find(t.names[c]);
    if (it != existing.end()) {
      classOf[c] = it->second;
    } else {
      cur.createClass(t.names[c], kColours[c % 12]);
      ++r.classActions;
      classOf[c] = cur.lastCreatedClass();
    }
    mirror.mapClass(classOf[c], static_cast<int>(c));
  }
  const std::int64_t clusters = static_cast<std::int64_t>(mirror.ids().size());
  // b. merge queue
  const std::int64_t budget = o.mergeReview >= 0 ? o.mergeReview : clusters / 10;
  if (budget > 0) {
    ++r.viewActions;  // open the queue
    int streak = 0;
    for (std::int64_t i = 0; i < budget; ++i) {
      auto top = assistant.mergeCandidates(1);
      if (top.empty() || top[0].similarity < o.mergeMinSimilarity) break;
      const auto& c = top[0];
      ++r.keyActions;  // accept or reject
      int ma = mirror.majority(c.a), mb = mirror.majority(c.b);
      if (ma >= 0 && ma == mb) {
        apply(cur.merge({c.a, c.b}));
        ++r.mergesAccepted;
        streak = 0;
      } else {
        apply(cur.link(c.a, c.b, "rejected"));
        ++r.mergesRejected;
        if (++streak >= 3) break;
      }
      if (i % 16 == 0) progress(ctx, "workbench: merge queue", mirror.coverage(), o.targetCoverage);
    }
  }
  // c. seeding with the most novel clusters
  const int seedMax = o.seedMax >= 0 ? o.seedMax : 3 * static_cast<int>(t.names.size());
  std::vector<int> perClass(t.names.size(), 0);
  {
    std::unordered_map<std::int64_t, int> indexOf;
    for (size_t k = 0; k < classOf.size(); ++k) indexOf[classOf[k]] = static_cast<int>(k);
    for (auto id : mirror.ids()) {
      auto it = indexOf.find(mirror.classId(id));
      if (it != indexOf.end()) ++perClass[static_cast<size_t>(it->second)];
    }
  }
  auto needSeeds = [&] {
    for (int n : perClass)
      if (n < o.seedPerClass) return true;
    return false;
  };
  if (seedMax > 0 && o.seedPerClass > 0) {
    ++r.viewActions;  // open "something new"
    while (r.seeded < seedMax && needSeeds() && mirror.coverage() < o.targetCoverage) {
      std::int64_t id = assistant.mostNovelCluster();
      if (!id) break;
      ++r.viewActions;  // look at it
      ++r.keyActions;   // its digit (or junk)
      ++r.clustersViewed;
      ++r.seeded;
      int maj = mirror.majority(id);
      if (maj < 0) {
        apply(cur.setJunk({id}, true));
        ++r.clustersJunked;
      } else {
        apply(cur.assignClass({id}, classOf[static_cast<size_t>(maj)]));
        ++perClass[static_cast<size_t>(maj)];
        ++r.clustersLabelled;
      }
    }
  }
  // d. pages of class suggestions, least confident first
  double coverage = mirror.coverage();
  bool opened = false;
  while (coverage < o.targetCoverage) {
    auto suggestions = assistant.classSuggestions();
    if (suggestions.empty()) break;
    if (!opened) {
      ++r.viewActions;  // open the suggestions
      opened = true;
    }
    const size_t n = std::min<size_t>(suggestions.size(), static_cast<size_t>(o.pageSize));
    ++r.pages;
    std::vector<std::pair<std::int64_t, std::vector<std::int64_t>>> confirm;  // class -> tiles
    for (size_t i = 0; i < n; ++i) {
      const auto& s = suggestions[i];
      ++r.tilesShown;
      int maj = mirror.majority(s.cluster);
      if (maj >= 0 && classOf[static_cast<size_t>(maj)] == s.classId) {
        ++r.tilesCorrect;
        auto it = std::find_if(confirm.begin(), confirm.end(), [&](const auto& g) { return g.first == s.classId; });
        if (it == confirm.end()) confirm.push_back({s.classId, {s.cluster}});
        else it->second.push_back(s.cluster);
        continue;
      }
      ++r.clickActions;  // click the wrong tile
      ++r.keyActions;    // its digit (or junk)
      ++r.corrections;
      if (maj < 0) {
        apply(cur.setJunk({s.cluster}, true));
        ++r.clustersJunked;
      } else {
        apply(cur.assignClass({s.cluster}, classOf[static_cast<size_t>(maj)]));
        ++r.clustersLabelled;
      }
    }
    ++r.keyActions;  // confirm the page (and show the next)
    for (const auto& [cls, ids] : confirm) {
      apply(cur.assignClass(ids, cls));
      r.clustersLabelled += static_cast<std::int64_t>(ids.size());
    }
    coverage = mirror.coverage();
    progress(ctx, "workbench: suggestions", coverage, o.targetCoverage);
  }
  if (o.corrections && coverage < o.targetCoverage) correctClusters(p, cur, mirror, t, classOf, o, true, r, ctx, apply);
  finish(r, p, cur, t, o.targetCoverage);
  return r;
}

std::string makeWorkDir(const SimulationOptions& o, bool& created) {
  created = false;
  if (!o.workDir.empty()) {
    REEF_CHECK(pathExists(o.workDir), o.workDir, ": no such folder for the working copies");
    return o.workDir;
  }
  const char* tmp = std::getenv("TMPDIR");
  std::string pattern = std::string(tmp && *tmp ? tmp : "/tmp") + "/reef-simulate-XXXXXX";
  std::vector<char> buf(pattern.begin(), pattern.end());
  buf.push_back('\0');
  REEF_CHECK(::mkdtemp(buf.data()) != nullptr, pattern, ": cannot create a folder for the working copies");
  created = true;
  return buf.data();
}

}  // namespace

SimulationReport simulateAnnotator(const std::string& projectPath, const std::string& labelsCsv,
                                   const SimulationOptions& options, JobContext& ctx, const LoopStep& between) {
  options.check();
  const auto t0 = std::chrono::steady_clock::now();
  SimulationReport report;
  report.project = projectPath;
  report.labels = labelsCsv;
  report.options = options;
  auto groundTruth = readGroundTruth(labelsCsv);

  auto source = Project::open(projectPath, OpenMode::ReadOnly);
  Truth truth;
  {
    Curation cur(*source);  // refuses a project without a clustering
    std::unordered_map<std::int64_t, bool> inClustering;
    auto& q = source->db().prepare("SELECT sequence_id FROM cluster_members WHERE clustering_id = ?");
    q.bind(1, cur.clusteringId());
    while (q.step()) inClustering[q.int64(0)] = true;
    q.reset();
    std::map<std::string, std::int64_t> freq;
    for (const auto& [seq, name] : groundTruth) {
      if (!inClustering.count(seq)) {
        ++report.unknownSequences;
        continue;
      }
      ++freq[name];
    }
    REEF_CHECK(!freq.empty(), labelsCsv, ": none of its sequence ids is in the current clustering of ", projectPath);
    std::vector<std::pair<std::string, std::int64_t>> byFreq(freq.begin(), freq.end());
    std::stable_sort(byFreq.begin(), byFreq.end(), [](const auto& a, const auto& b) { return a.second > b.second; });
    std::map<std::string, int> index;
    for (const auto& [name, n] : byFreq) {
      index[name] = static_cast<int>(truth.names.size());
      truth.names.push_back(name);
    }
    for (const auto& [seq, name] : groundTruth)
      if (inClustering.count(seq)) truth.of[seq] = index[name];
    truth.total = static_cast<std::int64_t>(truth.of.size());
    report.clusters = static_cast<std::int64_t>(cur.clusters().size());
    // The workbench flow needs embeddings: refuse before any copying.
    auto& m = source->db().prepare(
        "SELECT count(*) FROM clusterings c JOIN embeddings e ON e.model_id = c.model_id WHERE c.id = ? LIMIT 1");
    m.bind(1, cur.clusteringId());
    m.step();
    const bool embedded = m.int64(0) > 0;
    m.reset();
    REEF_CHECK(embedded, projectPath, ": the current clustering has no model with embeddings; the workbench flow needs them");
    // The simulated person creates classes by name: the copies must not have them already.
    for (const auto& c : cur.classes())
      REEF_CHECK(!index.count(c.name), projectPath, ": already has a class '", c.name,
                 "'; the simulation starts from an unlabelled clustering");
  }
  report.sequences = truth.total;
  report.classes = static_cast<std::int64_t>(truth.names.size());

  bool createdDir = false;
  const std::string dir = makeWorkDir(options, createdDir);
  const std::string paperPath = dir + "/paper.reef", oursPath = dir + "/workbench.reef";
  auto cleanup = [&] {
    if (options.keepCopies) return;
    removeProjectFiles(paperPath);
    removeProjectFiles(oursPath);
    if (createdDir) ::rmdir(dir.c_str());
  };
  try {
    copyProject(*source, paperPath);
    copyProject(*source, oursPath);
    source.reset();
    {
      auto p = Project::open(paperPath, OpenMode::ReadWrite);
      report.paper = runPaper(*p, truth, options, ctx);
    }
    {
      auto p = Project::open(oursPath, OpenMode::ReadWrite);
      if (options.loopPass1Coverage > 0 && between) {
        // The loop: label to the first-pass coverage, train and re-cluster (the caller's step; the
        // new clustering inherits the labels), then label the rest on the new clustering.
        const FlowResult pass1 = runWorkbench(*p, truth, options, ctx, options.loopPass1Coverage, false);
        const std::int64_t before = Curation(*p).clusteringId();
        ctx.report(0, 0, "loop: training and re-clustering between the passes");
        const Json step = between(*p, ctx);
        Curation afterStep(*p);
        const std::int64_t after = afterStep.clusteringId();
        const std::int64_t clustersAfter = static_cast<std::int64_t>(afterStep.clusters().size());
        REEF_CHECK(after != before, "simulate: the step between the passes made no new clustering");
        const double inherited = measureCoverage(*p, after, truth);
        const Json inheritanceCheck = diagnoseInheritance(*p, before, after, truth);
        FlowResult pass2 = runWorkbench(*p, truth, options, ctx, options.targetCoverage, true);
        pass2.flow = "workbench pass 2";
        report.ours = pass2;
        report.ours.flow = "workbench (loop: pass 1 + pass 2)";
        for (std::int64_t FlowResult::*f : {&FlowResult::actions, &FlowResult::classActions, &FlowResult::viewActions, &FlowResult::keyActions,
                        &FlowResult::clickActions, &FlowResult::clustersViewed, &FlowResult::clustersLabelled,
                        &FlowResult::clustersJunked, &FlowResult::mergesAccepted, &FlowResult::mergesRejected,
                        &FlowResult::seeded, &FlowResult::pages, &FlowResult::tilesShown, &FlowResult::tilesCorrect,
                        &FlowResult::corrections, &FlowResult::clustersCorrected, &FlowResult::clustersRelabelled, &FlowResult::sequencesMoved,
                        &FlowResult::splitsAccepted})
          report.ours.*f += pass1.*f;
        report.ours.edits = editsMade(*p, before) + pass2.edits;
        report.loop = Json::object()
                          .set("pass1", pass1.toJson())
                          .set("between", step)
                          .set("coverage_after_reclustering", inherited)
                          .set("inheritance_against_truth", inheritanceCheck)
                          .set("clusters_after_reclustering", clustersAfter)
                          .set("pass2", pass2.toJson());
      } else {
        report.ours = runWorkbench(*p, truth, options, ctx, options.targetCoverage, false);
      }
    }
  } catch (...) {
    cleanup();
    throw;
  }
  if (options.keepCopies) {
    report.paper.copyPath = paperPath;
    report.ours.copyPath = oursPath;
  }
  cleanup();
  report.ratio = report.paper.actions ? static_cast<double>(report.ours.actions) / static_cast<double>(report.paper.actions) : 0.0;
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return report;
}

}  // namespace reef
