#include "core/project/assist.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <queue>
#include <set>
#include <unordered_map>
#include <utility>

#include "core/project/curation.h"
#include "core/project/project.h"
#include "core/store/database.h"
#include "core/util/error.h"

namespace reef {

namespace {

using RowMatrixF = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct ClusterState {
  Eigen::VectorXd sum;         // sum of the member embeddings
  std::int64_t embedded = 0;   // members with an embedding
  std::int64_t size = 0;       // all members
};

struct Meta {
  std::int64_t id = 0, classId = 0;
  bool junk = false;
};

}  // namespace

struct Assistant::Impl {
  Project& project;
  Curation& curation;
  int d = 0;
  std::int64_t model = 0;
  RowMatrixF embeddings;                          // one row per embedded sequence
  std::unordered_map<std::int64_t, int> rowOf;    // sequence id -> row
  std::unordered_map<std::int64_t, ClusterState> state;

  Impl(Project& p, Curation& c) : project(p), curation(c) {}

  void recompute(std::int64_t cluster, const std::vector<std::int64_t>& members) {
    ClusterState s;
    s.sum = Eigen::VectorXd::Zero(d);
    s.size = static_cast<std::int64_t>(members.size());
    for (auto seq : members) {
      auto it = rowOf.find(seq);
      if (it == rowOf.end()) continue;
      s.sum += embeddings.row(it->second).transpose().cast<double>();
      ++s.embedded;
    }
    state[cluster] = std::move(s);
  }

  void reload() {
    state.clear();
    std::unordered_map<std::int64_t, std::vector<std::int64_t>> members;
    auto& q = project.db().prepare("SELECT sequence_id, cluster_id FROM cluster_members WHERE clustering_id = ?");
    q.bind(1, curation.clusteringId());
    while (q.step()) members[q.int64(1)].push_back(q.int64(0));
    q.reset();
    for (const auto& [id, seqs] : members) recompute(id, seqs);
  }

  // Cluster rows of the clustering; reloads the sums when a cluster appeared that update() was not
  // told about.
  std::vector<Meta> meta() {
    std::vector<Meta> out;
    auto& q = project.db().prepare("SELECT id, coalesce(class_id, 0), junk FROM clusters WHERE clustering_id = ? ORDER BY id");
    q.bind(1, curation.clusteringId());
    bool stale = false;
    while (q.step()) {
      Meta m{q.int64(0), q.int64(1), q.int64(2) != 0};
      if (!state.count(m.id)) stale = true;
      out.push_back(m);
    }
    q.reset();
    if (stale) reload();
    return out;
  }

  bool hasCentroid(std::int64_t id) const {
    auto it = state.find(id);
    return it != state.end() && it->second.embedded > 0 && it->second.sum.norm() > 0;
  }

  // Unit-length centroids of the given clusters, one row each.
  RowMatrixF unitCentroids(const std::vector<std::int64_t>& ids) const {
    RowMatrixF m(static_cast<Eigen::Index>(ids.size()), d);
    for (size_t i = 0; i < ids.size(); ++i) {
      const auto& s = state.at(ids[i]).sum;
      m.row(static_cast<Eigen::Index>(i)) = (s / s.norm()).transpose().cast<float>();
    }
    return m;
  }

  std::int64_t size(std::int64_t id) const {
    auto it = state.find(id);
    return it == state.end() ? 0 : it->second.size;
  }
};

Assistant::Assistant(Project& project, Curation& curation) : m(std::make_unique<Impl>(project, curation)) {
  Database& db = project.db();
  {
    auto& q = db.prepare("SELECT coalesce(model_id, 0) FROM clusterings WHERE id = ?");
    q.bind(1, curation.clusteringId());
    m->model = q.step() ? q.int64(0) : 0;
    q.reset();
  }
  REEF_CHECK(m->model != 0, project.path(), ": clustering ", curation.clusteringId(),
             " has no model, so there are no embeddings to compare clusters with");
  // Upper bound of the rows, so the matrix is allocated once.
  std::int64_t capacity = 0;
  {
    auto& c = db.prepare("SELECT count(*) FROM embeddings WHERE model_id = ?");
    c.bind(1, m->model);
    c.step();
    capacity = c.int64(0);
    c.reset();
  }
  std::vector<std::int64_t> seqs;
  seqs.reserve(static_cast<size_t>(capacity));
  auto& q = db.prepare(
      "SELECT e.sequence_id, e.rows, e.cols, e.data FROM cluster_members cm "
      "JOIN embeddings e ON e.sequence_id = cm.sequence_id AND e.model_id = ? "
      "WHERE cm.clustering_id = ? ORDER BY e.sequence_id");
  q.bind(1, m->model).bind(2, curation.clusteringId());
  try {
    std::vector<float> values;
    while (q.step()) {
      const std::int64_t rows = q.int64(1), cols = q.int64(2);
      std::vector<unsigned char> blob = q.blob(3);
      REEF_CHECK(rows > 0 && cols > 0 && blob.size() == static_cast<size_t>(rows * cols) * sizeof(float),
                 "embedding of sequence ", q.int64(0), ": ", blob.size(), " bytes for ", rows, " x ", cols, " float32");
      if (m->d == 0) {
        REEF_CHECK(cols <= 1 << 20, "embeddings of model ", m->model, " are too wide (", cols, " columns)");
        m->d = static_cast<int>(cols);
        m->embeddings.resize(static_cast<Eigen::Index>(capacity), m->d);
      }
      REEF_CHECK(m->d == cols, "embeddings of model ", m->model, " differ in width (", m->d, " and ", cols, " columns)");
      REEF_CHECK(static_cast<std::int64_t>(seqs.size()) < capacity, "embeddings of model ", m->model,
                 " changed while they were being read; try again");
      auto row = m->embeddings.row(static_cast<Eigen::Index>(seqs.size()));
      if (rows == 1) {
        std::memcpy(row.data(), blob.data(), blob.size());
      } else {
        // Mean over the rows (e.g. the 16 cells of a 4x4x512 descriptor stored as 16 x 512).
        values.resize(static_cast<size_t>(rows * cols));
        std::memcpy(values.data(), blob.data(), blob.size());
        row = Eigen::Map<const RowMatrixF>(values.data(), rows, cols).colwise().mean();
      }
      seqs.push_back(q.int64(0));
    }
  } catch (...) {
    q.reset();
    throw;
  }
  q.reset();
  REEF_CHECK(!seqs.empty(), project.path(), ": no sequence of clustering ", curation.clusteringId(),
             " has an embedding of model ", m->model, " (run reefsearch embed)");
  m->embeddings.conservativeResize(static_cast<Eigen::Index>(seqs.size()), m->d);
  m->rowOf.reserve(seqs.size());
  for (size_t i = 0; i < seqs.size(); ++i) m->rowOf[seqs[i]] = static_cast<int>(i);
  m->reload();
}

Assistant::~Assistant() = default;

int Assistant::dims() const { return m->d; }
std::int64_t Assistant::embeddedSequences() const { return static_cast<std::int64_t>(m->rowOf.size()); }

void Assistant::reload() { m->reload(); }

void Assistant::update(const EditResult& edit) {
  for (auto id : edit.removedClusters) m->state.erase(id);
  std::vector<std::int64_t> touched = edit.changedClusters;
  touched.insert(touched.end(), edit.addedClusters.begin(), edit.addedClusters.end());
  for (auto id : touched) {
    std::vector<std::int64_t> members = m->curation.members(id);
    if (members.empty()) m->state.erase(id);  // no longer exists
    else m->recompute(id, members);
  }
}

std::vector<MergeCandidate> Assistant::mergeCandidates(int topN) {
  std::vector<MergeCandidate> out;
  if (topN <= 0) return out;
  std::vector<Meta> meta = m->meta();
  std::vector<std::int64_t> ids;
  std::vector<std::int64_t> classOf;
  for (const auto& c : meta) {
    if (c.junk || !m->hasCentroid(c.id)) continue;
    ids.push_back(c.id);
    classOf.push_back(c.classId);
  }
  if (ids.size() < 2) return out;
  std::set<std::pair<std::int64_t, std::int64_t>> linked;
  {
    auto& q = m->project.db().prepare("SELECT a, b FROM cluster_links WHERE clustering_id = ?");
    q.bind(1, m->curation.clusteringId());
    while (q.step()) linked.emplace(q.int64(0), q.int64(1));
    q.reset();
  }
  RowMatrixF c = m->unitCentroids(ids);
  Eigen::MatrixXf s = c * c.transpose();
  // Keeps the best topN: the heap's top is the worst kept (lowest similarity, then largest ids).
  struct Item {
    float sim;
    std::int64_t a, b;
  };
  auto better = [](const Item& x, const Item& y) {
    if (x.sim != y.sim) return x.sim > y.sim;
    if (x.a != y.a) return x.a < y.a;
    return x.b < y.b;
  };
  std::priority_queue<Item, std::vector<Item>, decltype(better)> heap(better);
  const auto n = static_cast<Eigen::Index>(ids.size());
  for (Eigen::Index j = 1; j < n; ++j) {
    for (Eigen::Index i = 0; i < j; ++i) {
      const size_t ui = static_cast<size_t>(i), uj = static_cast<size_t>(j);
      if (classOf[ui] && classOf[uj]) continue;
      Item it{s(i, j), std::min(ids[ui], ids[uj]), std::max(ids[ui], ids[uj])};
      if (static_cast<int>(heap.size()) == topN && !better(it, heap.top())) continue;
      if (linked.count({it.a, it.b})) continue;
      heap.push(it);
      if (static_cast<int>(heap.size()) > topN) heap.pop();
    }
  }
  std::unordered_map<std::int64_t, std::int64_t> cls;
  for (size_t i = 0; i < ids.size(); ++i) cls[ids[i]] = classOf[i];
  while (!heap.empty()) {
    Item it = heap.top();
    heap.pop();
    MergeCandidate mc;
    std::int64_t a = it.a, b = it.b;
    bool swap = false;
    if (cls[a] == 0 && cls[b] != 0) swap = true;
    else if ((cls[a] == 0) == (cls[b] == 0) && m->size(b) > m->size(a)) swap = true;
    if (swap) std::swap(a, b);
    mc.a = a;
    mc.b = b;
    mc.similarity = it.sim;
    mc.sizeA = m->size(a);
    mc.sizeB = m->size(b);
    out.push_back(mc);
  }
  std::reverse(out.begin(), out.end());
  return out;
}

std::vector<ClassSuggestion> Assistant::classSuggestions() {
  std::vector<ClassSuggestion> out;
  std::vector<Meta> meta = m->meta();
  std::map<std::int64_t, Eigen::VectorXd> classSum;
  std::map<std::int64_t, int> classClusters;  // labelled clusters per class
  std::vector<std::int64_t> unlabelled;
  std::vector<std::pair<std::int64_t, std::int64_t>> labelled;  // cluster, class
  for (const auto& c : meta) {
    if (c.junk || !m->hasCentroid(c.id)) continue;
    if (c.classId) {
      auto it = classSum.find(c.classId);
      if (it == classSum.end()) it = classSum.emplace(c.classId, Eigen::VectorXd::Zero(m->d)).first;
      it->second += m->state.at(c.id).sum;
      ++classClusters[c.classId];
      labelled.emplace_back(c.id, c.classId);
    } else {
      unlabelled.push_back(c.id);
    }
  }
  if (classSum.empty() || unlabelled.empty()) return out;
  std::vector<std::int64_t> classIds;
  std::map<std::int64_t, Eigen::Index> classRow;
  RowMatrixF q(static_cast<Eigen::Index>(classSum.size()), m->d);
  for (const auto& [id, sum] : classSum) {
    classRow[id] = static_cast<Eigen::Index>(classIds.size());
    q.row(static_cast<Eigen::Index>(classIds.size())) = (sum / std::max(sum.norm(), 1e-30)).transpose().cast<float>();
    classIds.push_back(id);
  }
  RowMatrixF u = m->unitCentroids(unlabelled);
  Eigen::MatrixXf s = u * q.transpose();
  // The yardstick of "fits" (measured against the alternatives in
  // tests/bench/workbench/bench_fit_yardstick.py): the labelled classes' own spread, the cosine of
  // the least typical labelled cluster to its class centroid, over classes with two or more
  // labelled clusters (a lone cluster is its own centroid and says nothing). While no class has
  // two, the two most alike labelled classes: a cluster less like its nearest class than they are
  // like each other.
  double fitBar = 2;
  bool fromSpread = false;
  {
    std::vector<std::int64_t> spreadIds, spreadClass;
    for (const auto& [id, cls] : labelled)
      if (classClusters[cls] >= 2) {
        spreadIds.push_back(id);
        spreadClass.push_back(cls);
      }
    if (!spreadIds.empty()) {
      const RowMatrixF l = m->unitCentroids(spreadIds);
      for (size_t k = 0; k < spreadIds.size(); ++k) {
        const Eigen::Index row = classRow.at(spreadClass[k]);
        fitBar = std::min(fitBar, static_cast<double>(l.row(static_cast<Eigen::Index>(k)).dot(q.row(row))));
      }
      fromSpread = true;
    }
  }
  if (!fromSpread && q.rows() >= 2) {
    fitBar = -2;
    const Eigen::MatrixXf qq = q * q.transpose();
    for (Eigen::Index a = 0; a < qq.rows(); ++a)
      for (Eigen::Index b = a + 1; b < qq.cols(); ++b) fitBar = std::max(fitBar, static_cast<double>(qq(a, b)));
  }
  const bool haveBar = fromSpread || q.rows() >= 2;
  for (Eigen::Index i = 0; i < s.rows(); ++i) {
    ClassSuggestion cs;
    cs.cluster = unlabelled[static_cast<size_t>(i)];
    cs.size = m->size(cs.cluster);
    Eigen::Index best = 0;
    for (Eigen::Index j = 1; j < s.cols(); ++j)
      if (s(i, j) > s(i, best)) best = j;
    cs.classId = classIds[static_cast<size_t>(best)];
    cs.similarity = s(i, best);
    for (Eigen::Index j = 0; j < s.cols(); ++j) {
      if (j == best) continue;
      if (cs.runnerUpClassId == 0 || s(i, j) > cs.runnerUpSimilarity) {
        cs.runnerUpClassId = classIds[static_cast<size_t>(j)];
        cs.runnerUpSimilarity = s(i, j);
      }
    }
    cs.confidence = cs.runnerUpClassId ? cs.similarity - cs.runnerUpSimilarity : 0.0;
    cs.fitBar = haveBar ? fitBar : -2;
    cs.fitBarFromSpread = fromSpread;
    cs.fits = !haveBar || cs.similarity >= fitBar;
    out.push_back(cs);
  }
  std::sort(out.begin(), out.end(), [](const ClassSuggestion& a, const ClassSuggestion& b) {
    if (a.confidence != b.confidence) return a.confidence < b.confidence;
    if (a.size != b.size) return a.size > b.size;
    return a.cluster < b.cluster;
  });
  return out;
}

std::int64_t Assistant::mostNovelCluster() {
  std::vector<Meta> meta = m->meta();
  std::vector<std::int64_t> labelled, unlabelled;
  for (const auto& c : meta) {
    if (c.junk || !m->hasCentroid(c.id)) continue;
    (c.classId ? labelled : unlabelled).push_back(c.id);
  }
  if (unlabelled.empty()) return 0;
  if (labelled.empty()) {
    std::int64_t best = unlabelled.front();
    for (auto id : unlabelled)
      if (m->size(id) > m->size(best)) best = id;
    return best;
  }
  RowMatrixF u = m->unitCentroids(unlabelled), l = m->unitCentroids(labelled);
  Eigen::VectorXf nearest = (u * l.transpose()).rowwise().maxCoeff();
  std::int64_t best = 0;
  double bestScore = -1;
  for (size_t i = 0; i < unlabelled.size(); ++i) {
    double score = (1.0 - nearest(static_cast<Eigen::Index>(i))) * std::log(2.0 + static_cast<double>(m->size(unlabelled[i])));
    if (score > bestScore) {
      bestScore = score;
      best = unlabelled[i];
    }
  }
  return best;
}

double Assistant::similarity(std::int64_t a, std::int64_t b) {
  if (!m->state.count(a) || !m->state.count(b)) m->meta();  // picks up clusters it was not told about
  REEF_CHECK(m->hasCentroid(a), "cluster ", a, " has no centroid (no member with an embedding)");
  REEF_CHECK(m->hasCentroid(b), "cluster ", b, " has no centroid (no member with an embedding)");
  const auto& x = m->state.at(a).sum;
  const auto& y = m->state.at(b).sum;
  return x.dot(y) / (x.norm() * y.norm());
}

std::vector<std::pair<std::int64_t, double>> Assistant::similarTo(std::int64_t cluster) {
  std::vector<Meta> meta = m->meta();
  REEF_CHECK(m->hasCentroid(cluster), "cluster ", cluster, " has no centroid (no member with an embedding)");
  std::vector<std::int64_t> ids;
  for (const auto& c : meta)
    if (c.id != cluster && m->hasCentroid(c.id)) ids.push_back(c.id);
  std::vector<std::pair<std::int64_t, double>> out;
  if (ids.empty()) return out;
  const auto& x = m->state.at(cluster).sum;
  Eigen::VectorXf unit = (x / x.norm()).cast<float>();
  Eigen::VectorXf s = m->unitCentroids(ids) * unit;
  out.reserve(ids.size());
  for (size_t i = 0; i < ids.size(); ++i) out.emplace_back(ids[i], s(static_cast<Eigen::Index>(i)));
  std::stable_sort(out.begin(), out.end(), [](const auto& p, const auto& q) { return p.second > q.second; });
  return out;
}

std::vector<MergeCandidate> mergeCandidates(Project& project, Curation& curation, int topN) {
  Assistant a(project, curation);
  return a.mergeCandidates(topN);
}

std::vector<ClassSuggestion> classSuggestions(Project& project, Curation& curation) {
  Assistant a(project, curation);
  return a.classSuggestions();
}

}  // namespace reef
