#include "core/project/curation.h"

#include <algorithm>
#include <optional>
#include <cctype>
#include <unordered_map>
#include <set>
#include <sstream>
#include <unordered_set>

#include "core/project/project.h"
#include "core/store/database.h"
#include "core/util/error.h"

namespace reef {

namespace {

Json idArray(const std::vector<std::int64_t>& ids) {
  Json a = Json::array();
  for (auto id : ids) a.push(id);
  return a;
}

std::vector<std::int64_t> idsOf(const Json& a) {
  std::vector<std::int64_t> v;
  v.reserve(a.size());
  for (const auto& x : a.items()) v.push_back(x.asInt());
  return v;
}

std::vector<std::int64_t> unique(std::vector<std::int64_t> v) {
  std::vector<std::int64_t> out;
  std::unordered_set<std::int64_t> seen;
  for (auto x : v)
    if (seen.insert(x).second) out.push_back(x);
  return out;
}

// Columns an edit may set, per table (the journal never names anything else).
bool settable(const std::string& table, const std::string& field) {
  if (table == "clusters") return field == "name" || field == "class_id" || field == "reviewed" || field == "junk";
  if (table == "classes") return field == "name" || field == "color";
  return false;
}

bool validColor(const std::string& c) {
  if (c.size() != 7 || c[0] != '#') return false;
  return std::all_of(c.begin() + 1, c.end(), [](char x) { return std::isxdigit(static_cast<unsigned char>(x)); });
}

void bindValue(Statement& s, int index, const Json& v) {
  switch (v.type()) {
    case Json::Type::Null: s.bindNull(index); break;
    case Json::Type::Bool: s.bind(index, static_cast<std::int64_t>(v.asBool())); break;
    case Json::Type::Number: s.bind(index, v.asInt()); break;
    case Json::Type::String: s.bind(index, v.asString()); break;
    default: REEF_FAIL("journal: bad value type");
  }
}

void addUnique(std::vector<std::int64_t>& v, std::int64_t x) {
  if (std::find(v.begin(), v.end(), x) == v.end()) v.push_back(x);
}

}  // namespace

Curation::Curation(Project& project) : m_project(project) {
  m_clustering = project.db().queryInt("SELECT id FROM clusterings WHERE is_current = 1 ORDER BY id DESC LIMIT 1");
  REEF_CHECK(m_clustering != 0, project.path(), ": the project has no clustering yet (run reefsearch cluster)");
}

Curation::Curation(Project& project, std::int64_t clusteringId) : m_project(project), m_clustering(clusteringId) {
  auto& q = project.db().prepare("SELECT count(*) FROM clusterings WHERE id = ?");
  q.bind(1, clusteringId);
  q.step();
  bool ok = q.int64(0) == 1;
  q.reset();
  REEF_CHECK(ok, project.path(), ": no clustering with id ", clusteringId);
}

// --- reading ---------------------------------------------------------------------------------

std::vector<ClusterRow> Curation::clusters() {
  std::vector<ClusterRow> rows;
  auto& q = m_project.db().prepare(
      "SELECT c.id, c.name, coalesce(c.class_id, 0), c.reviewed, c.junk, c.label, "
      "(SELECT count(*) FROM cluster_members m WHERE m.cluster_id = c.id) "
      "FROM clusters c WHERE c.clustering_id = ? ORDER BY c.id");
  q.bind(1, m_clustering);
  while (q.step()) {
    ClusterRow r;
    r.id = q.int64(0);
    r.name = q.text(1);
    r.classId = q.int64(2);
    r.reviewed = q.int64(3) != 0;
    r.junk = q.int64(4) != 0;
    r.label = static_cast<int>(q.int64(5));
    r.size = q.int64(6);
    rows.push_back(std::move(r));
  }
  q.reset();
  return rows;
}

ClusterRow Curation::cluster(std::int64_t id) {
  auto& q = m_project.db().prepare(
      "SELECT c.id, c.name, coalesce(c.class_id, 0), c.reviewed, c.junk, c.label, "
      "(SELECT count(*) FROM cluster_members m WHERE m.cluster_id = c.id) "
      "FROM clusters c WHERE c.clustering_id = ? AND c.id = ?");
  q.bind(1, m_clustering).bind(2, id);
  ClusterRow r;
  bool found = q.step();
  if (found) {
    r.id = q.int64(0);
    r.name = q.text(1);
    r.classId = q.int64(2);
    r.reviewed = q.int64(3) != 0;
    r.junk = q.int64(4) != 0;
    r.label = static_cast<int>(q.int64(5));
    r.size = q.int64(6);
  }
  q.reset();
  REEF_CHECK(found, "no cluster ", id, " in the current clustering");
  return r;
}

std::vector<std::int64_t> Curation::members(std::int64_t cluster) {
  std::vector<std::int64_t> ids;
  auto& q = m_project.db().prepare("SELECT sequence_id FROM cluster_members WHERE cluster_id = ? ORDER BY sequence_id");
  q.bind(1, cluster);
  while (q.step()) ids.push_back(q.int64(0));
  q.reset();
  return ids;
}

std::int64_t Curation::clusterOf(std::int64_t sequence) {
  auto& q = m_project.db().prepare("SELECT cluster_id FROM cluster_members WHERE clustering_id = ? AND sequence_id = ?");
  q.bind(1, m_clustering).bind(2, sequence);
  std::int64_t c = q.step() ? q.int64(0) : 0;
  q.reset();
  return c;
}

std::vector<ClassRow> Curation::classes() {
  std::vector<ClassRow> rows;
  auto& q = m_project.db().prepare("SELECT id, name, color FROM classes ORDER BY id");
  while (q.step()) rows.push_back({q.int64(0), q.text(1), q.text(2)});
  q.reset();
  return rows;
}

bool Curation::notSame(std::int64_t a, std::int64_t b) {
  return m_project.db().queryInt(
             "SELECT count(*) FROM cluster_links WHERE clustering_id = ? AND a = ? AND b = ? AND kind = 'not_same'",
             m_clustering, std::min(a, b), std::max(a, b)) > 0;
}

bool Curation::rejected(std::int64_t a, std::int64_t b) {
  return m_project.db().queryInt("SELECT count(*) FROM cluster_links WHERE clustering_id = ? AND a = ? AND b = ?",
                                 m_clustering, std::min(a, b), std::max(a, b)) > 0;
}

void Curation::requireCluster(std::int64_t id) {
  REEF_CHECK(m_project.db().queryInt("SELECT count(*) FROM clusters WHERE id = ? AND clustering_id = ?", id,
                                     m_clustering) == 1,
             "no cluster ", id, " in the current clustering");
}

void Curation::requireClass(std::int64_t id) {
  REEF_CHECK(m_project.db().queryInt("SELECT count(*) FROM classes WHERE id = ?", id) == 1, "no class ", id);
}

Json Curation::clusterRecord(std::int64_t id) {
  auto& q = m_project.db().prepare("SELECT name, class_id, reviewed, junk, label FROM clusters WHERE id = ?");
  q.bind(1, id);
  REEF_CHECK(q.step(), "no cluster ", id);
  Json rec = Json::object()
                 .set("op", "add_cluster")
                 .set("id", id)
                 .set("name", q.text(0))
                 .set("class_id", q.isNull(1) ? Json() : Json(q.int64(1)))
                 .set("reviewed", q.int64(2))
                 .set("junk", q.int64(3))
                 .set("label", q.int64(4));
  q.reset();
  return rec;
}

std::int64_t Curation::nextClusterId() { return m_project.db().queryInt("SELECT coalesce(max(id), 0) + 1 FROM clusters"); }

// --- edits -----------------------------------------------------------------------------------
//
// Each edit builds a list of invertible operations, then commit() applies them and writes the
// journal entry in one transaction. Operations:
//   move         {seqs, from, to}                 sequences between clusters
//   add_cluster  {id, name, class_id, ...}        inverse: del_cluster (the cluster must be empty)
//   del_cluster  {id, name, class_id, ...}
//   set          {table, id, field, old, new}     one column of one row
//   add_class / del_class {id, name, color}
//   add_link / del_link   {a, b, kind}

namespace {
Json setOp(const std::string& table, std::int64_t id, const std::string& field, Json oldValue, Json newValue) {
  return Json::object().set("op", "set").set("table", table).set("id", id).set("field", field)
      .set("old", std::move(oldValue)).set("new", std::move(newValue));
}
}  // namespace

EditResult Curation::merge(const std::vector<std::int64_t>& clustersIn) {
  Transaction tx(m_project.db());  // the reads that shape the edit and its writes: one lock
  auto ids = unique(clustersIn);
  REEF_CHECK(ids.size() >= 2, "merge needs at least two clusters");
  for (auto id : ids) requireCluster(id);
  Json ops = Json::array();
  // A target without a class takes the class of the merged clusters when they have exactly one
  // between them (labelling a cluster and then merging it into an unlabelled neighbour used to
  // drop the person's label). Different classes: the target keeps none, as before.
  const ClusterRow target = cluster(ids[0]);
  if (target.classId == 0) {
    std::set<std::int64_t> classes;
    for (size_t i = 1; i < ids.size(); ++i)
      if (std::int64_t c = cluster(ids[i]).classId) classes.insert(c);
    if (classes.size() == 1) ops.push(setOp("clusters", ids[0], "class_id", Json(), Json(*classes.begin())));
  }
  for (size_t i = 1; i < ids.size(); ++i) {
    // "all": every member of `from` moves, so one UPDATE does it (checked by its row count).
    ops.push(Json::object().set("op", "move").set("seqs", idArray(members(ids[i]))).set("from", ids[i]).set("to", ids[0])
                 .set("all", true));
    Json rec = clusterRecord(ids[i]);
    rec.set("op", "del_cluster");
    ops.push(rec);
  }
  return commit(tx, "merge", "merge " + std::to_string(ids.size()) + " clusters into " + std::to_string(ids[0]), ops);
}

EditResult Curation::split(std::int64_t cluster, const std::vector<std::vector<std::int64_t>>& groups) {
  Transaction tx(m_project.db());  // the reads that shape the edit and its writes: one lock
  requireCluster(cluster);
  REEF_CHECK(groups.size() >= 2, "split needs at least two groups");
  std::vector<std::int64_t> all = members(cluster);
  std::set<std::int64_t> expected(all.begin(), all.end()), seen;
  for (const auto& g : groups) {
    REEF_CHECK(!g.empty(), "split: a group is empty");
    for (auto s : g) {
      REEF_CHECK(expected.count(s), "split: sequence ", s, " is not in cluster ", cluster);
      REEF_CHECK(seen.insert(s).second, "split: sequence ", s, " is in two groups");
    }
  }
  REEF_CHECK(seen.size() == expected.size(), "split: the groups must cover all ", expected.size(), " members");
  Json ops = Json::array();
  std::int64_t next = nextClusterId();
  ClusterRow base = this->cluster(cluster);
  for (size_t i = 1; i < groups.size(); ++i) {
    std::int64_t id = next++;
    ops.push(Json::object()
                 .set("op", "add_cluster")
                 .set("id", id)
                 .set("name", base.name.empty() ? std::string() : base.name + " (" + std::to_string(i + 1) + ")")
                 .set("class_id", base.classId ? Json(base.classId) : Json())
                 .set("reviewed", 0)
                 .set("junk", 0)
                 .set("label", -1));
    ops.push(Json::object().set("op", "move").set("seqs", idArray(groups[i])).set("from", cluster).set("to", id));
  }
  return commit(tx, "split", "split cluster " + std::to_string(cluster) + " into " + std::to_string(groups.size()), ops);
}

EditResult Curation::moveSequences(const std::vector<std::int64_t>& sequencesIn, std::int64_t toCluster) {
  Transaction tx(m_project.db());  // the reads that shape the edit and its writes: one lock
  auto seqs = unique(sequencesIn);
  REEF_CHECK(!seqs.empty(), "move: no sequences selected");
  Json ops = Json::array();
  if (toCluster == 0) {
    toCluster = nextClusterId();
    ops.push(Json::object().set("op", "add_cluster").set("id", toCluster).set("name", "").set("class_id", Json())
                 .set("reviewed", 0).set("junk", 0).set("label", -1));
  } else {
    requireCluster(toCluster);
  }
  // Group by origin cluster, in a stable order.
  std::vector<std::int64_t> origins;
  std::vector<std::vector<std::int64_t>> bySource;
  for (auto s : seqs) {
    std::int64_t from = clusterOf(s);
    REEF_CHECK(from != 0, "move: sequence ", s, " is not in the current clustering");
    if (from == toCluster) continue;
    auto it = std::find(origins.begin(), origins.end(), from);
    if (it == origins.end()) {
      origins.push_back(from);
      bySource.emplace_back();
      it = origins.end() - 1;
    }
    bySource[static_cast<size_t>(it - origins.begin())].push_back(s);
  }
  REEF_CHECK(!origins.empty(), "move: the sequences are already in cluster ", toCluster);
  for (size_t i = 0; i < origins.size(); ++i) {
    ops.push(Json::object().set("op", "move").set("seqs", idArray(bySource[i])).set("from", origins[i]).set("to", toCluster));
    // A cluster left empty disappears (its record is kept for undo).
    auto& q = m_project.db().prepare("SELECT count(*) FROM cluster_members WHERE cluster_id = ?");
    q.bind(1, origins[i]);
    q.step();
    std::int64_t size = q.int64(0);
    q.reset();
    if (static_cast<size_t>(size) == bySource[i].size()) {
      Json rec = clusterRecord(origins[i]);
      rec.set("op", "del_cluster");
      ops.push(rec);
    }
  }
  return commit(tx, "move", "move " + std::to_string(seqs.size()) + " sequences to cluster " + std::to_string(toCluster), ops);
}

EditResult Curation::assignClass(const std::vector<std::int64_t>& clustersIn, std::int64_t classId) {
  return assignClasses({{clustersIn, classId}});
}

EditResult Curation::assignClasses(const std::vector<std::pair<std::vector<std::int64_t>, std::int64_t>>& groups) {
  Transaction tx(m_project.db());  // the reads that shape the edit and its writes: one lock
  REEF_CHECK(!groups.empty(), "assign: no clusters selected");
  Json ops = Json::array();
  std::size_t clusters = 0;
  std::vector<std::int64_t> seen;
  for (const auto& [clustersIn, classId] : groups) {
    auto ids = unique(clustersIn);
    REEF_CHECK(!ids.empty(), "assign: no clusters selected");
    if (classId) requireClass(classId);
    for (auto id : ids) {
      REEF_CHECK(std::find(seen.begin(), seen.end(), id) == seen.end(), "assign: cluster ", id, " is given two classes");
      seen.push_back(id);
      ClusterRow c = cluster(id);
      if (c.classId == classId) continue;
      ops.push(setOp("clusters", id, "class_id", c.classId ? Json(c.classId) : Json(), classId ? Json(classId) : Json()));
    }
    clusters += ids.size();
  }
  const std::string summary = groups.size() == 1
                                  ? "assign " + std::to_string(clusters) + " clusters to class " + std::to_string(groups[0].second)
                                  : "assign " + std::to_string(clusters) + " clusters to " + std::to_string(groups.size()) + " classes";
  return commit(tx, "assign", summary, ops);
}

EditResult Curation::setFlag(const std::vector<std::int64_t>& clustersIn, const char* field, bool value,
                             const std::string& kind, const std::string& verb, const std::string& suffix) {
  Transaction tx(m_project.db());  // the reads that shape the edit and its writes: one lock
  auto ids = unique(clustersIn);
  REEF_CHECK(!ids.empty(), "no clusters selected");
  Json ops = Json::array();
  for (auto id : ids) {
    ClusterRow c = cluster(id);
    bool current = std::string(field) == "reviewed" ? c.reviewed : c.junk;
    if (current != value) ops.push(setOp("clusters", id, field, Json(current ? 1 : 0), Json(value ? 1 : 0)));
  }
  return commit(tx, kind, verb + " " + std::to_string(ids.size()) + " clusters" + suffix, ops);
}

EditResult Curation::setReviewed(const std::vector<std::int64_t>& clusters, bool reviewed) {
  return setFlag(clusters, "reviewed", reviewed, "review", reviewed ? "mark" : "unmark", " reviewed");
}

EditResult Curation::setJunk(const std::vector<std::int64_t>& clusters, bool junk) {
  return setFlag(clusters, "junk", junk, "junk", junk ? "discard" : "restore", "");
}

EditResult Curation::renameCluster(std::int64_t id, const std::string& name) {
  Transaction tx(m_project.db());  // the reads that shape the edit and its writes: one lock
  ClusterRow c = cluster(id);
  Json ops = Json::array();
  if (c.name != name) ops.push(setOp("clusters", id, "name", Json(c.name), Json(name)));
  return commit(tx, "rename_cluster", "rename cluster " + std::to_string(id), ops);
}

EditResult Curation::createClass(const std::string& name, const std::string& color) {
  Transaction tx(m_project.db());  // the reads that shape the edit and its writes: one lock
  REEF_CHECK(!name.empty(), "a class needs a name");
  REEF_CHECK(validColor(color), "class colour must be #rrggbb, not '", color, "'");
  auto& q = m_project.db().prepare("SELECT count(*) FROM classes WHERE name = ?");
  q.bind(1, name);
  q.step();
  bool exists = q.int64(0) > 0;
  q.reset();
  REEF_CHECK(!exists, "a class named '", name, "' already exists");
  std::int64_t id = m_project.db().queryInt("SELECT coalesce(max(id), 0) + 1 FROM classes");
  Json ops = Json::array().push(Json::object().set("op", "add_class").set("id", id).set("name", name).set("color", color));
  return commit(tx, "create_class", "create class " + name, ops);
}

EditResult Curation::renameClass(std::int64_t classId, const std::string& name) {
  Transaction tx(m_project.db());  // the reads that shape the edit and its writes: one lock
  requireClass(classId);
  REEF_CHECK(!name.empty(), "a class needs a name");
  std::string old;
  {
    auto& q = m_project.db().prepare("SELECT name FROM classes WHERE id = ?");
    q.bind(1, classId);
    q.step();
    old = q.text(0);
    q.reset();
    auto& d = m_project.db().prepare("SELECT count(*) FROM classes WHERE name = ? AND id != ?");
    d.bind(1, name).bind(2, classId);
    d.step();
    bool dup = d.int64(0) > 0;
    d.reset();
    REEF_CHECK(!dup, "a class named '", name, "' already exists");
  }
  Json ops = Json::array();
  if (old != name) ops.push(setOp("classes", classId, "name", Json(old), Json(name)));
  return commit(tx, "rename_class", "rename class " + old + " to " + name, ops);
}

EditResult Curation::recolorClass(std::int64_t classId, const std::string& color) {
  Transaction tx(m_project.db());  // the reads that shape the edit and its writes: one lock
  requireClass(classId);
  REEF_CHECK(validColor(color), "class colour must be #rrggbb, not '", color, "'");
  auto& q = m_project.db().prepare("SELECT color FROM classes WHERE id = ?");
  q.bind(1, classId);
  q.step();
  std::string old = q.text(0);
  q.reset();
  Json ops = Json::array();
  if (old != color) ops.push(setOp("classes", classId, "color", Json(old), Json(color)));
  return commit(tx, "recolor_class", "recolour class " + std::to_string(classId), ops);
}

EditResult Curation::deleteClass(std::int64_t classId) {
  Transaction tx(m_project.db());  // the reads that shape the edit and its writes: one lock
  requireClass(classId);
  Json ops = Json::array();
  // Clusters of any clustering lose the class; recorded so undo restores them.
  auto& q = m_project.db().prepare("SELECT id FROM clusters WHERE class_id = ? ORDER BY id");
  q.bind(1, classId);
  std::vector<std::int64_t> affected;
  while (q.step()) affected.push_back(q.int64(0));
  q.reset();
  for (auto id : affected) ops.push(setOp("clusters", id, "class_id", Json(classId), Json()));
  auto& c = m_project.db().prepare("SELECT name, color FROM classes WHERE id = ?");
  c.bind(1, classId);
  c.step();
  ops.push(Json::object().set("op", "del_class").set("id", classId).set("name", c.text(0)).set("color", c.text(1)));
  std::string name = c.text(0);
  c.reset();
  return commit(tx, "delete_class", "delete class " + name, ops);
}

EditResult Curation::link(std::int64_t a, std::int64_t b, const std::string& kind) {
  Transaction tx(m_project.db());  // the reads that shape the edit and its writes: one lock
  REEF_CHECK(kind == "not_same" || kind == "rejected", "link kind must be not_same or rejected");
  REEF_CHECK(a != b, "a cluster cannot be linked to itself");
  requireCluster(a);
  requireCluster(b);
  Json ops = Json::array();
  auto& q = m_project.db().prepare("SELECT count(*) FROM cluster_links WHERE clustering_id = ? AND a = ? AND b = ? AND kind = ?");
  q.bind(1, m_clustering).bind(2, std::min(a, b)).bind(3, std::max(a, b)).bind(4, kind);
  q.step();
  bool exists = q.int64(0) > 0;
  q.reset();
  if (!exists) ops.push(Json::object().set("op", "add_link").set("a", std::min(a, b)).set("b", std::max(a, b)).set("kind", kind));
  return commit(tx, kind == "not_same" ? "not_same" : "reject", kind + " " + std::to_string(a) + " " + std::to_string(b), ops);
}

// --- applying operations ---------------------------------------------------------------------

void Curation::apply(const Json& op, bool forward, EditResult& result) {
  Database& db = m_project.db();
  const std::string& kind = op["op"].asString();
  if (kind == "move") {
    std::int64_t from = op["from"].asInt(), to = op["to"].asInt();
    if (!forward) std::swap(from, to);
    const std::vector<std::int64_t> seqs = idsOf(op["seqs"]);
    const Json* all = op.find("all");
    if (all && all->asBool() && forward) {
      auto& bulk = db.prepare("UPDATE cluster_members SET cluster_id = ? WHERE cluster_id = ?");
      bulk.bind(1, to).bind(2, from);
      bulk.step();
      bulk.reset();
      REEF_CHECK(db.changes() == static_cast<int>(seqs.size()), "journal and project disagree: cluster ", from, " has ",
                 db.changes(), " members, the journal ", seqs.size());
      addUnique(result.changedClusters, from);
      addUnique(result.changedClusters, to);
      result.membersChanged = true;
      return;
    }
    auto& s = db.prepare("UPDATE cluster_members SET cluster_id = ? WHERE clustering_id = ? AND sequence_id = ? AND cluster_id = ?");
    for (auto seq : seqs) {
      s.bind(1, to).bind(2, m_clustering).bind(3, seq).bind(4, from);
      s.step();
      s.reset();
      REEF_CHECK(db.changes() == 1, "journal and project disagree: sequence ", seq, " is not in cluster ", from);
    }
    addUnique(result.changedClusters, from);
    addUnique(result.changedClusters, to);
    result.membersChanged = true;
    return;
  }
  if (kind == "add_cluster" || kind == "del_cluster") {
    bool add = (kind == "add_cluster") == forward;
    result.membersChanged = true;
    std::int64_t id = op["id"].asInt();
    if (add) {
      auto& s = db.prepare("INSERT INTO clusters(id, clustering_id, name, class_id, reviewed, junk, label) VALUES (?, ?, ?, ?, ?, ?, ?)");
      s.bind(1, id).bind(2, m_clustering).bind(3, op["name"].asString());
      bindValue(s, 4, op["class_id"]);
      s.bind(5, op["reviewed"].asInt()).bind(6, op["junk"].asInt()).bind(7, op["label"].asInt());
      s.run();
      addUnique(result.addedClusters, id);
    } else {
      auto& n = db.prepare("SELECT count(*) FROM cluster_members WHERE cluster_id = ?");
      n.bind(1, id);
      n.step();
      std::int64_t left = n.int64(0);
      n.reset();
      REEF_CHECK(left == 0, "journal and project disagree: cluster ", id, " is not empty");
      auto& s = db.prepare("DELETE FROM clusters WHERE id = ? AND clustering_id = ?");
      s.bind(1, id).bind(2, m_clustering);
      s.run();
      REEF_CHECK(db.changes() == 1, "journal and project disagree: no cluster ", id);
      addUnique(result.removedClusters, id);
    }
    return;
  }
  if (kind == "set") {
    const std::string& table = op["table"].asString();
    const std::string& field = op["field"].asString();
    REEF_CHECK(settable(table, field), "journal: cannot set ", table, ".", field);
    const Json& value = forward ? op["new"] : op["old"];
    auto& s = db.prepare("UPDATE " + table + " SET " + field + " = ? WHERE id = ?");
    bindValue(s, 1, value);
    s.bind(2, op["id"].asInt());
    s.run();
    REEF_CHECK(db.changes() == 1, "journal and project disagree: no row ", op["id"].asInt(), " in ", table);
    if (table == "clusters") addUnique(result.changedClusters, op["id"].asInt());
    else result.classesChanged = true;
    return;
  }
  if (kind == "add_class" || kind == "del_class") {
    bool add = (kind == "add_class") == forward;
    std::int64_t id = op["id"].asInt();
    if (add) {
      auto& s = db.prepare("INSERT INTO classes(id, name, color) VALUES (?, ?, ?)");
      s.bind(1, id).bind(2, op["name"].asString()).bind(3, op["color"].asString()).run();
      m_lastClass = id;
    } else {
      auto& s = db.prepare("DELETE FROM classes WHERE id = ?");
      s.bind(1, id).run();
      REEF_CHECK(db.changes() == 1, "journal and project disagree: no class ", id);
    }
    result.classesChanged = true;
    return;
  }
  if (kind == "add_link" || kind == "del_link") {
    bool add = (kind == "add_link") == forward;
    if (add) {
      auto& s = db.prepare("INSERT INTO cluster_links(clustering_id, a, b, kind) VALUES (?, ?, ?, ?)");
      s.bind(1, m_clustering).bind(2, op["a"].asInt()).bind(3, op["b"].asInt()).bind(4, op["kind"].asString()).run();
    } else {
      auto& s = db.prepare("DELETE FROM cluster_links WHERE clustering_id = ? AND a = ? AND b = ? AND kind = ?");
      s.bind(1, m_clustering).bind(2, op["a"].asInt()).bind(3, op["b"].asInt()).bind(4, op["kind"].asString()).run();
    }
    addUnique(result.changedClusters, op["a"].asInt());
    addUnique(result.changedClusters, op["b"].asInt());
    return;
  }
  REEF_FAIL("journal: unknown operation '", kind, "'");
}

namespace {
// Clusters both added and removed by one replay are neither; removed ones are not "changed".
void tidy(EditResult& r) {
  std::vector<std::int64_t> added, removed;
  for (auto id : r.addedClusters)
    if (std::find(r.removedClusters.begin(), r.removedClusters.end(), id) == r.removedClusters.end()) added.push_back(id);
  for (auto id : r.removedClusters)
    if (std::find(r.addedClusters.begin(), r.addedClusters.end(), id) == r.addedClusters.end()) removed.push_back(id);
  r.addedClusters = added;
  r.removedClusters = removed;
  std::vector<std::int64_t> changed;
  for (auto id : r.changedClusters)
    if (std::find(removed.begin(), removed.end(), id) == removed.end() &&
        std::find(added.begin(), added.end(), id) == added.end())
      changed.push_back(id);
  r.changedClusters = changed;
}
}  // namespace

EditResult Curation::commit(Transaction& tx, const std::string& kind, const std::string& summary, Json ops) {
  EditResult result;
  result.kind = kind;
  if (ops.size() == 0) return result;  // nothing to change: no journal entry (tx rolls back)
  Database& db = m_project.db();
  for (const auto& op : ops.items()) apply(op, true, result);
  // The redo path after earlier undos is dropped (kept as an audit trail).
  auto& drop = db.prepare("UPDATE journal SET undone = 2 WHERE clustering_id = ? AND undone = 1");
  drop.bind(1, m_clustering).run();
  auto& ins = db.prepare("INSERT INTO journal(kind, payload, clustering_id) VALUES (?, ?, ?)");
  ins.bind(1, kind).bind(2, Json::object().set("summary", summary).set("ops", std::move(ops)).dump()).bind(3, m_clustering).run();
  result.journalId = db.lastInsertId();
  tx.commit();
  tidy(result);
  return result;
}

EditResult Curation::replay(std::int64_t journalId, bool forward) {
  Database& db = m_project.db();
  auto& q = db.prepare("SELECT kind, payload FROM journal WHERE id = ?");
  q.bind(1, journalId);
  REEF_CHECK(q.step(), "no journal entry ", journalId);
  EditResult result;
  result.kind = q.text(0);
  Json payload = Json::parse(q.text(1), "journal entry " + std::to_string(journalId));
  q.reset();
  result.journalId = journalId;
  Transaction tx(db);
  const auto& ops = payload["ops"].items();
  if (forward) {
    for (const auto& op : ops) apply(op, true, result);
  } else {
    for (auto it = ops.rbegin(); it != ops.rend(); ++it) apply(*it, false, result);
  }
  auto& mark = db.prepare("UPDATE journal SET undone = ? WHERE id = ?");
  mark.bind(1, forward ? 0 : 1).bind(2, journalId).run();
  tx.commit();
  tidy(result);
  return result;
}

// The newest done entry (the next undo) or the oldest undone one (the next redo); 0 when none.
std::int64_t Curation::journalEdge(bool undo) {
  return m_project.db().queryInt(undo ? "SELECT max(id) FROM journal WHERE clustering_id = ? AND undone = 0"
                                      : "SELECT min(id) FROM journal WHERE clustering_id = ? AND undone = 1",
                                 m_clustering);
}

bool Curation::canUndo() { return journalEdge(true) != 0; }
bool Curation::canRedo() { return journalEdge(false) != 0; }

EditResult Curation::undo() {
  std::int64_t id = journalEdge(true);
  REEF_CHECK(id != 0, "nothing to undo");
  return replay(id, false);
}

EditResult Curation::redo() {
  std::int64_t id = journalEdge(false);
  REEF_CHECK(id != 0, "nothing to redo");
  return replay(id, true);
}

std::vector<JournalEntry> Curation::history() {
  std::vector<JournalEntry> out;
  auto& q = m_project.db().prepare("SELECT id, at, kind, payload, undone FROM journal WHERE clustering_id = ? ORDER BY id");
  q.bind(1, m_clustering);
  while (q.step()) {
    JournalEntry e;
    e.id = q.int64(0);
    e.at = q.text(1);
    e.kind = q.text(2);
    e.summary = Json::parse(q.text(3), "journal")["summary"].asString();
    e.state = static_cast<int>(q.int64(4));
    out.push_back(std::move(e));
  }
  q.reset();
  return out;
}

// --- automatic clusterings -------------------------------------------------------------------

std::int64_t saveClustering(Project& project, std::int64_t modelId, const Json& params,
                            const std::vector<std::int64_t>& sequences, const std::vector<int>& labels,
                            const std::vector<double>& dendrogram, bool ownTransaction) {
  REEF_CHECK(sequences.size() == labels.size(), "clustering: ", sequences.size(), " sequences but ", labels.size(), " labels");
  REEF_CHECK(!sequences.empty(), "clustering: no sequences");
  Database& db = project.db();
  std::optional<Transaction> tx;
  if (ownTransaction) tx.emplace(db);
  db.exec("UPDATE clusterings SET is_current = 0");
  auto& ins = db.prepare("INSERT INTO clusterings(model_id, params, dendrogram, is_current) VALUES (?, ?, ?, 1)");
  if (modelId) ins.bind(1, modelId);
  else ins.bindNull(1);
  ins.bind(2, params.dump());
  if (dendrogram.empty()) ins.bindNull(3);
  else ins.bindBlob(3, dendrogram.data(), dendrogram.size() * sizeof(double));
  ins.run();
  std::int64_t clustering = db.lastInsertId();
  std::vector<int> distinct(labels.begin(), labels.end());
  std::sort(distinct.begin(), distinct.end());
  distinct.erase(std::unique(distinct.begin(), distinct.end()), distinct.end());
  std::unordered_map<int, std::int64_t> clusterOf;
  auto& insCluster = db.prepare("INSERT INTO clusters(clustering_id, label) VALUES (?, ?)");
  for (int label : distinct) {
    insCluster.bind(1, clustering).bind(2, label).run();
    clusterOf[label] = db.lastInsertId();
  }
  auto& insMember = db.prepare("INSERT INTO cluster_members(clustering_id, sequence_id, cluster_id) VALUES (?, ?, ?)");
  for (size_t i = 0; i < sequences.size(); ++i) {
    insMember.bind(1, clustering).bind(2, sequences[i]).bind(3, clusterOf[labels[i]]).run();
  }
  if (tx) tx->commit();
  return clustering;
}

}  // namespace reef
