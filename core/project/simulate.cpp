#include "core/project/simulate.h"
#include "core/project/simulate_person.h"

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

// Every field of SimulationOptions, bound once (core/util/options.h).
const OptionTable<SimulationOptions>& SimulationOptions::table() {
  using O = SimulationOptions;
  static const OptionTable<O> t =
      OptionTable<O>()
          .real("target_coverage", &O::targetCoverage, "coverage to reach", 0, 1, true, false)
          .cliFlag("target")
          .metavar("C")
          .integer("paper_max_classes", &O::paperMaxClasses, "class keys of the paper's tool", 1, kOptionUnbounded)
          .cliFlag("")
          .integer("page_size", &O::pageSize, "tiles per suggestion page", 1, kOptionUnbounded)
          .cliFlag("page")
          .integer("merge_review", &O::mergeReview, "merge candidates the person reviews (-1: clusters / 10)", -1,
                   kOptionUnbounded)
          .real("merge_min_similarity", &O::mergeMinSimilarity, "the merge queue stops below this similarity", -1, 1,
                false, false)
          .cliFlag("")
          .integer("seed_per_class", &O::seedPerClass, "clusters per class labelled before trusting suggestions", 0,
                   kOptionUnbounded)
          .integer("seed_max", &O::seedMax, "at most this many seeded clusters (-1: 3 x classes)", -1,
                   kOptionUnbounded)
          .cliFlag("")
          .flag("corrections", &O::corrections, "the correction phase (move misplaced sequences out)")
          .cliFlag("")  // the CLI's --no-corrections
          .real("loop_pass1_coverage", &O::loopPass1Coverage,
                "run the workbench flow as the loop: pass 1 to coverage C, train, re-cluster, pass 2 (0: no loop)", 0, 1,
                false, true)
          .cliFlag("loop")
          .metavar("C")
          .also([](const O& o) -> std::string {
            return o.loopPass1Coverage < o.targetCoverage ? "" : "must be below the target coverage";
          })
          .text("work_dir", &O::workDir, "folder for the two working copies (default: a new one under $TMPDIR)")
          .notStored()
          .metavar("DIR")
          .flag("keep_copies", &O::keepCopies, "keep the two working copies (their paths are printed)")
          .notStored()
          .cliFlag("keep");
  return t;
}

void SimulationOptions::check() const { table().check(*this); }

Json SimulationOptions::toJson() const { return table().toJson(*this); }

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
               .set("tiles_no_fit", tilesNoFit)
               .set("tiles_no_fit_correct", tilesNoFitCorrect)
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

using namespace simulate_detail;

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
      r.tilesNoFit += !s.fits;
      if (maj >= 0 && classOf[static_cast<size_t>(maj)] == s.classId) {
        ++r.tilesCorrect;
        if (!s.fits) {
          ++r.tilesNoFitCorrect;
          ++r.clickActions;  // "?" tiles stay without a class unless clicked
        }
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
                        &FlowResult::tilesNoFit, &FlowResult::tilesNoFitCorrect,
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
