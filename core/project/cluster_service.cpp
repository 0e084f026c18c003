#include "core/project/cluster_service.h"

#include <Eigen/Dense>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <numeric>
#include <set>
#include <unordered_map>

#include "core/cluster/cut.h"
#include "core/cluster/pca.h"
#include "core/cluster/suggest.h"
#include "core/cluster/micro_ward.h"
#include "core/cluster/ward.h"
#include "core/project/curation.h"
#include "core/project/embed_service.h"
#include "core/project/project.h"
#include "core/store/database.h"
#include "core/util/error.h"
#include "core/util/job.h"

namespace reef {

namespace {

std::int64_t bucketOf(std::int64_t size) {
  if (size <= 2) return size;
  std::int64_t lo = 3;
  for (std::int64_t hi : {5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000, 10000}) {
    if (size <= hi) return lo;
    lo = hi + 1;
  }
  return lo;
}

}  // namespace

// Every field of ClusterOptions, bound once (core/util/options.h); the stored record keeps the keys
// and order it always had.
const OptionTable<ClusterOptions>& ClusterOptions::table() {
  using O = ClusterOptions;
  static const OptionTable<O> t =
      OptionTable<O>()
          .text("model", &O::model, "whose embeddings (default: the newest model with embeddings)")
          .metavar("NAME")
          .integer("clusters", &O::clusters, "cut into K clusters (0: about one per 20 sequences, at most 1000)", 0,
                   kOptionUnbounded)
          .metavar("K")
          .real("height", &O::height, "cut at this Ward height instead (0: cut by the cluster count)", 0,
                std::numeric_limits<double>::infinity(), false, false)
          .metavar("H")
          .also([](const O& o) -> std::string {
            return o.clusters > 0 && o.height > 0 ? "excludes clusters: give one of them" : "";
          })
          .integer("pca", &O::pca,
                   "reduce to N principal components first: 0 = off, -1 = auto (256 when the embeddings have more than "
                   "1024 dimensions)",
                   -1, 4096)
          .cliFlag("")  // the CLI's "auto"
          .constant("method", "ward")
          .text("ward_method", &O::wardMethod, "Ward: auto (exact up to 200,000 sequences, micro above), exact or micro",
                {"auto", "exact", "micro"})
          .cliFlag("method")
          .metavar("M")
          .flag("inherit", &O::inherit,
                "carry the classes of the current clustering over (every labelled sequence keeps its class, each new "
                "cluster gets its labelled members' majority class)")
          .cliFlag("")  // the CLI's --no-inherit
          .integer("threads", &O::threads, "threads (0 = all cores)", 0, 256)
          .notStored()
          .metavar("T");
  return t;
}

void ClusterOptions::check() const { table().check(*this); }

Json ClusterOptions::toJson() const { return table().toJson(*this); }

int defaultClusterCount(std::int64_t n) {
  // Over-clustering: about one cluster per 20 sequences, at least 2, at most 1000 (what a person
  // can review in a session), never more than n.
  std::int64_t k = std::max<std::int64_t>(2, std::min<std::int64_t>(1000, (n + 19) / 20));
  return static_cast<int>(std::min<std::int64_t>(k, n));
}

Json ClusterReport::toJson() const {
  Json hist = Json::object();
  for (auto& [lo, c] : sizeHistogram) hist.set(std::to_string(lo), c);
  return Json::object()
      .set("clustering_id", clusteringId)
      .set("model", model)
      .set("model_id", modelId)
      .set("sequences", sequences)
      .set("dimensions", dimensions)
      .set("pca", pca)
      .set("clusters", clusters)
      .set("largest", largest)
      .set("smallest", smallest)
      .set("median_size", medianSize)
      .set("size_histogram", hist)
      .set("seconds", seconds)
      .set("seconds_linkage", secondsLinkage)
      .set("ward_method", wardMethod)
      .set("inherited", inherited);
}

Json InheritReport::toJson() const {
  return Json::object()
      .set("from_clustering", fromClustering)
      .set("labelled_sequences", labelledSequences)
      .set("kept", kept)
      .set("clusters_assigned", clustersAssigned)
      .set("clusters_reviewed", clustersReviewed)
      .set("clusters_to_review", clustersToReview)
      .set("conflicts_split_off", conflictsSplitOff)
      .set("not_embedded", notEmbedded)
      .set("suggestions_not_counted", suggestionsNotCounted);
}

InheritReport inheritLabels(Project& project, std::int64_t from, std::int64_t to) {
  Transaction tx(project.db());
  InheritReport r = inheritLabelsInTransaction(project, from, to);
  tx.commit();
  return r;
}

InheritReport inheritLabelsInTransaction(Project& project, std::int64_t from, std::int64_t to) {
  Database& db = project.db();
  InheritReport r;
  r.fromClustering = from;
  // Sequences whose class an earlier inheritance only suggested (unlabelled members of a cluster
  // that took its labelled members' majority); they count as labels once their cluster is reviewed.
  std::set<std::int64_t> suggested;
  {
    auto& q = db.prepare("SELECT params FROM clusterings WHERE id = ?");
    q.bind(1, from);
    const std::string text = q.step() ? q.text(0) : std::string("{}");
    q.reset();
    const Json params = Json::parse(text, "clusterings.params");
    if (const Json* s = params.isObject() ? params.find("suggested_sequences") : nullptr)
      for (const auto& v : s->items()) suggested.insert(v.asInt());
  }
  // The person's labels: sequence -> class (junk and unlabelled clusters give none).
  std::map<std::int64_t, std::int64_t> classOf;
  {
    auto& q = db.prepare(
        "SELECT m.sequence_id, c.class_id, c.reviewed FROM cluster_members m JOIN clusters c ON c.id = m.cluster_id WHERE "
        "m.clustering_id = ? AND c.class_id IS NOT NULL AND c.junk = 0");
    q.bind(1, from);
    while (q.step()) {
      const std::int64_t s = q.int64(0);
      if (suggested.count(s) && q.int64(2) == 0) {
        ++r.suggestionsNotCounted;
        continue;
      }
      classOf[s] = q.int64(1);
    }
    q.reset();
  }
  r.labelledSequences = static_cast<std::int64_t>(classOf.size());
  std::map<std::int64_t, std::vector<std::int64_t>> members;  // new cluster -> sequences
  {
    auto& q = db.prepare("SELECT cluster_id, sequence_id FROM cluster_members WHERE clustering_id = ? ORDER BY sequence_id");
    q.bind(1, to);
    while (q.step()) members[q.int64(0)].push_back(q.int64(1));
    q.reset();
  }
  std::int64_t label = db.queryInt("SELECT COALESCE(MAX(label), -1) FROM clusters WHERE clustering_id = ?", to);
  Json newlySuggested = Json::array();
  auto& setClass = db.prepare("UPDATE clusters SET class_id = ?, reviewed = ? WHERE id = ?");
  auto& newCluster = db.prepare("INSERT INTO clusters(clustering_id, class_id, reviewed, label) VALUES (?, ?, 1, ?)");
  auto& conflictCluster = db.prepare(
      "INSERT INTO clusters(clustering_id, name, class_id, reviewed, label) VALUES (?, 'conflict: check the class', ?, 0, ?)");
  auto& move = db.prepare("UPDATE cluster_members SET cluster_id = ? WHERE clustering_id = ? AND sequence_id = ?");
  auto& add = db.prepare("INSERT INTO cluster_members(clustering_id, sequence_id, cluster_id) VALUES (?, ?, ?)");
  std::set<std::int64_t> placed;
  for (const auto& [cluster, seqs] : members) {
    std::map<std::int64_t, std::int64_t> votes;
    std::int64_t unlabelled = 0;
    for (auto s : seqs) {
      auto it = classOf.find(s);
      if (it == classOf.end()) ++unlabelled;
      else ++votes[it->second];
      placed.insert(s);
    }
    if (votes.empty()) continue;
    std::int64_t majority = votes.begin()->first, best = 0;
    for (const auto& [cls, n] : votes)
      if (n > best) {
        best = n;
        majority = cls;
      }
    // The majority class goes to the cluster when its sequences are at least half of the cluster;
    // a few labelled sequences among unlabelled ones do not label them (they are split off).
    if (2 * best >= static_cast<std::int64_t>(seqs.size())) {
      const bool pure = votes.size() == 1 && unlabelled == 0;
      setClass.bind(1, majority).bind(2, pure ? 1 : 0).bind(3, cluster).run();
      ++r.clustersAssigned;
      ++(pure ? r.clustersReviewed : r.clustersToReview);
      for (auto s : seqs)
        if (!classOf.count(s)) newlySuggested.push(s);
    } else {
      majority = -1;
    }
    // Labelled members of another class keep it: a cluster of their class beside this one, flagged.
    std::map<std::int64_t, std::int64_t> splitOff;
    for (auto s : seqs) {
      auto it = classOf.find(s);
      if (it == classOf.end() || it->second == majority) continue;
      auto c = splitOff.find(it->second);
      if (c == splitOff.end()) {
        // Flagged for review: the new descriptor puts these among sequences of another class.
        conflictCluster.bind(1, to).bind(2, it->second).bind(3, ++label).run();
        c = splitOff.emplace(it->second, db.lastInsertId()).first;
      }
      move.bind(1, c->second).bind(2, to).bind(3, s).run();
      ++r.conflictsSplitOff;
    }
    // A cluster whose members all went to conflict clusters is removed, as curation removes them.
    if (db.queryInt("SELECT count(*) FROM cluster_members WHERE clustering_id = ? AND cluster_id = ?", to, cluster) == 0)
      db.prepare("DELETE FROM clusters WHERE id = ?").bind(1, cluster).run();
  }
  // Labelled sequences the new clustering lacks (no embedding for its model): one cluster per class.
  std::map<std::int64_t, std::int64_t> orphanCluster;
  for (const auto& [s, cls] : classOf) {
    if (placed.count(s)) continue;
    auto c = orphanCluster.find(cls);
    if (c == orphanCluster.end()) {
      newCluster.bind(1, to).bind(2, cls).bind(3, ++label).run();
      c = orphanCluster.emplace(cls, db.lastInsertId()).first;
    }
    add.bind(1, to).bind(2, s).bind(3, c->second).run();
    ++r.notEmbedded;
  }
  {
    auto& q = db.prepare("SELECT params FROM clusterings WHERE id = ?");
    q.bind(1, to);
    const std::string text = q.step() ? q.text(0) : std::string("{}");
    q.reset();
    Json params = Json::parse(text, "clusterings.params");
    if (!params.isObject()) params = Json::object();
    params.set("inherited_from", from).set("suggested_sequences", newlySuggested);
    db.prepare("UPDATE clusterings SET params = ? WHERE id = ?").bind(1, params.dump()).bind(2, to).run();
  }
  // Check what was promised: every labelled sequence has its class in the new clustering.
  for (const auto& [s, cls] : classOf) {
    const std::int64_t now = db.queryInt(
        "SELECT c.class_id FROM cluster_members m JOIN clusters c ON c.id = m.cluster_id WHERE m.clustering_id = ? AND "
        "m.sequence_id = ?",
        to, s);
    r.kept += now == cls;
  }
  return r;
}

ClusterReport clusterProject(Project& project, const ClusterOptions& options, JobContext& ctx) {
  options.check();
  auto start = std::chrono::steady_clock::now();
  Database& db = project.db();
  ClusterReport report;
  if (options.model.empty()) {
    report.modelId = db.queryInt("SELECT model_id FROM embeddings GROUP BY model_id ORDER BY max(rowid) DESC LIMIT 1");
    REEF_CHECK(report.modelId != 0, project.path(), ": no sequence has an embedding yet (run reefsearch embed first)");
  } else {
    auto& q = db.prepare("SELECT id FROM models WHERE name = ?");
    q.bind(1, options.model);
    REEF_CHECK(q.step(), project.path(), ": no model named '", options.model, "'");
    report.modelId = q.int64(0);
    q.reset();
  }
  {
    auto& q = db.prepare("SELECT name FROM models WHERE id = ?");
    q.bind(1, report.modelId);
    if (q.step()) report.model = q.text(0);
    q.reset();
  }
  ctx.report(0, 0, "loading embeddings");
  EmbeddingMatrix e = loadEmbeddings(db, report.modelId);
  const std::int64_t n = static_cast<std::int64_t>(e.sequenceIds.size());
  REEF_CHECK(n >= 2, project.path(), ": clustering needs at least two embedded sequences (model '", report.model,
             "' has ", n, ")");
  std::int64_t d = e.cols;
  const int pcaDims = options.pca >= 0 ? options.pca : (d > kAutoPcaAbove ? kAutoPcaDims : 0);
  report.pca = pcaDims > 0 && pcaDims < d ? pcaDims : 0;
  if (report.pca > 0) {
    ctx.report(0, 0, "PCA");
    PcaOptions po;
    po.dims = report.pca;
    po.numThreads = options.threads;
    e.data = pcaReduce(e.data.data(), n, d, po, ctx);
    d = report.pca;
  }
  report.sequences = n;
  report.dimensions = d;
  int k = options.clusters > 0 ? options.clusters : defaultClusterCount(n);
  REEF_CHECK(options.height > 0 || k <= n, "cannot cut ", n, " sequences into ", k, " clusters");

  auto t0 = std::chrono::steady_clock::now();
  WardLinkage z;
  if (usesMicro(parseWardMethod(options.wardMethod), n)) {
    MicroWardOptions mo;
    mo.numThreads = options.threads;
    z = microWardLinkage(e.data.data(), n, d, mo, ctx);
    report.wardMethod = "micro";
  } else {
    WardOptions wo;
    wo.numThreads = options.threads;
    z = wardLinkage(e.data.data(), n, d, wo, ctx);
    report.wardMethod = "exact";
  }
  report.secondsLinkage = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ctx.checkCancelled();
  std::vector<std::int32_t> labels = options.height > 0 ? cutAtHeight(z, options.height) : cutToK(z, k);

  Json params = options.toJson().set("ward_method_used", report.wardMethod).set("cut_clusters", options.height > 0 ? 0 : k).set("dimensions", d)
                    .set("sequences", n).set("model_id", report.modelId);
  {
    // One transaction: the new clustering becomes current together with the labels it inherits,
    // so no failure in between leaves a current clustering without the person's classes.
    Transaction tx(db);
    const std::int64_t previous = db.queryInt("SELECT id FROM clusterings WHERE is_current = 1 ORDER BY id DESC LIMIT 1");
    report.clusteringId = saveClustering(project, report.modelId, params, e.sequenceIds, labels, z.z, false);
    if (options.inherit && previous &&
        db.queryInt("SELECT count(*) FROM clusters WHERE clustering_id = ? AND class_id IS NOT NULL", previous) > 0) {
      ctx.report(0, 0, "carrying the classes over");
      report.inherited = inheritLabelsInTransaction(project, previous, report.clusteringId).toJson();
    }
    tx.commit();
  }

  std::vector<std::int64_t> sizes;
  {
    // From the stored clustering: inheritance may have split conflicts off into clusters of their own.
    auto& q = db.prepare("SELECT count(*) FROM cluster_members WHERE clustering_id = ? GROUP BY cluster_id");
    q.bind(1, report.clusteringId);
    while (q.step()) sizes.push_back(q.int64(0));
    q.reset();
  }
  std::sort(sizes.begin(), sizes.end());
  report.clusters = static_cast<std::int64_t>(sizes.size());
  report.smallest = sizes.front();
  report.largest = sizes.back();
  report.medianSize = sizes.size() % 2 ? static_cast<double>(sizes[sizes.size() / 2])
                                       : 0.5 * static_cast<double>(sizes[sizes.size() / 2 - 1] + sizes[sizes.size() / 2]);
  for (auto s : sizes) ++report.sizeHistogram[bucketOf(s)];
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

std::vector<std::vector<std::int64_t>> proposeSplit(Project& project, Curation& curation, std::int64_t cluster, int k) {
  REEF_CHECK(k >= 2, "a split needs at least two parts");
  std::vector<std::int64_t> members = curation.members(cluster);
  REEF_CHECK(static_cast<std::int64_t>(members.size()) >= k, "cluster ", cluster, " has ", members.size(),
             " sequences: too few to split into ", k);
  Database& db = project.db();
  auto& q = db.prepare("SELECT coalesce(model_id, 0) FROM clusterings WHERE id = ?");
  q.bind(1, curation.clusteringId());
  std::int64_t model = q.step() ? q.int64(0) : 0;
  q.reset();
  REEF_CHECK(model != 0, "this clustering has no model, so its members cannot be re-clustered");
  EmbeddingMatrix e = loadEmbeddings(db, model, &members);
  REEF_CHECK(e.sequenceIds.size() == members.size(), "only ", e.sequenceIds.size(), " of the ", members.size(),
             " sequences of cluster ", cluster, " have embeddings; embed them first");
  SilentJobContext silent;
  std::vector<std::int32_t> labels = splitCluster(e.data.data(), static_cast<std::int64_t>(e.sequenceIds.size()), e.cols, k, silent);
  std::vector<std::vector<std::int64_t>> groups(static_cast<size_t>(k));
  for (size_t i = 0; i < labels.size(); ++i) groups[static_cast<size_t>(labels[i])].push_back(e.sequenceIds[i]);
  groups.erase(std::remove_if(groups.begin(), groups.end(), [](const auto& g) { return g.empty(); }), groups.end());
  std::stable_sort(groups.begin(), groups.end(), [](const auto& a, const auto& b) { return a.size() > b.size(); });
  return groups;
}

namespace {
std::int64_t modelOf(Project& project, Curation& curation) {
  auto& q = project.db().prepare("SELECT coalesce(model_id, 0) FROM clusterings WHERE id = ?");
  q.bind(1, curation.clusteringId());
  std::int64_t model = q.step() ? q.int64(0) : 0;
  q.reset();
  return model;
}

void normaliseRows(std::vector<float>& rows, std::int64_t d) {
  const std::int64_t n = d ? static_cast<std::int64_t>(rows.size()) / d : 0;
  for (std::int64_t i = 0; i < n; ++i) {
    double s = 0;
    for (std::int64_t j = 0; j < d; ++j) s += double(rows[size_t(i * d + j)]) * rows[size_t(i * d + j)];
    float inv = s > 0 ? static_cast<float>(1.0 / std::sqrt(s)) : 0.f;
    for (std::int64_t j = 0; j < d; ++j) rows[size_t(i * d + j)] *= inv;
  }
}
}  // namespace

std::vector<std::int64_t> orderByAtypicality(Project& project, Curation& curation,
                                             const std::vector<std::int64_t>& sequences) {
  std::int64_t model = modelOf(project, curation);
  if (!model || sequences.empty()) return sequences;
  EmbeddingMatrix e = loadEmbeddings(project.db(), model, &sequences);
  if (e.sequenceIds.empty()) return sequences;
  normaliseRows(e.data, e.cols);
  const std::int64_t n = static_cast<std::int64_t>(e.sequenceIds.size());
  Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> X(e.data.data(), n, e.cols);
  Eigen::RowVectorXf mean = X.colwise().mean();
  float norm = mean.norm();
  if (norm > 0) mean /= norm;
  Eigen::VectorXf sim = X * mean.transpose();
  std::vector<size_t> order(static_cast<size_t>(n));
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return sim(Eigen::Index(a)) < sim(Eigen::Index(b)); });
  std::vector<std::int64_t> out;
  out.reserve(sequences.size());
  std::vector<bool> seen;
  for (size_t i : order) out.push_back(e.sequenceIds[i]);
  std::vector<std::int64_t> sortedEmbedded = e.sequenceIds;
  std::sort(sortedEmbedded.begin(), sortedEmbedded.end());
  for (auto s : sequences)
    if (!std::binary_search(sortedEmbedded.begin(), sortedEmbedded.end(), s)) out.push_back(s);
  return out;
}

std::map<std::int64_t, double> clusterCohesion(Project& project, Curation& curation) {
  std::map<std::int64_t, double> out;
  std::int64_t model = modelOf(project, curation);
  if (!model) return out;
  EmbeddingMatrix e = loadEmbeddings(project.db(), model);
  if (e.sequenceIds.empty()) return out;
  normaliseRows(e.data, e.cols);
  std::unordered_map<std::int64_t, size_t> rowOf;
  for (size_t i = 0; i < e.sequenceIds.size(); ++i) rowOf[e.sequenceIds[i]] = i;
  std::unordered_map<std::int64_t, std::pair<Eigen::VectorXd, std::int64_t>> sums;
  auto& q = project.db().prepare("SELECT sequence_id, cluster_id FROM cluster_members WHERE clustering_id = ?");
  q.bind(1, curation.clusteringId());
  while (q.step()) {
    auto it = rowOf.find(q.int64(0));
    if (it == rowOf.end()) continue;
    auto& acc = sums[q.int64(1)];
    if (acc.first.size() == 0) acc.first = Eigen::VectorXd::Zero(e.cols);
    acc.first += Eigen::Map<const Eigen::VectorXf>(e.data.data() + it->second * size_t(e.cols), e.cols).cast<double>();
    ++acc.second;
  }
  q.reset();
  // Mean cosine to the mean direction = |sum| / n for unit vectors.
  for (auto& [cluster, acc] : sums) out[cluster] = acc.first.norm() / static_cast<double>(acc.second);
  return out;
}

}  // namespace reef
