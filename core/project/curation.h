#pragma once
// The weak-supervision step: the person's edits of the current clustering (merge, split, move,
// junk, classes, reviewed, "not the same") and their undo/redo history.
//
// Every edit is one transaction that writes the change and its journal entry together, so a crash
// never leaves half an edit and the history survives closing the project: undo()/redo() work on the
// journal, not on memory. The journal is linear per clustering: a new edit after undos drops the
// undone entries from the redo path (they stay in the table, marked dropped, as an audit trail).
//
// Ids are database row ids. A Curation is bound to one Project (one connection, one thread).

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "core/util/json.h"

namespace reef {

class Project;
class Transaction;

struct ClusterRow {
  std::int64_t id = 0;
  std::string name;
  std::int64_t classId = 0;  // 0 = no class
  bool reviewed = false;
  bool junk = false;
  std::int64_t size = 0;     // member sequences
  int label = -1;            // the automatic cut's label it came from (-1: made by an edit)
};

struct ClassRow {
  std::int64_t id = 0;
  std::string name;
  std::string color;  // "#rrggbb"
};

struct JournalEntry {
  std::int64_t id = 0;
  std::string at;     // UTC, ISO 8601
  std::string kind;   // "merge", "split", "move", "assign", ...
  std::string summary;
  int state = 0;      // 0 done, 1 undone, 2 dropped
};

// What an edit, an undo or a redo changed, for views to update the affected rows only.
struct EditResult {
  std::int64_t journalId = 0;
  std::string kind;
  std::vector<std::int64_t> changedClusters;  // rows to refresh (still existing)
  std::vector<std::int64_t> addedClusters;    // rows that appeared
  std::vector<std::int64_t> removedClusters;  // rows that disappeared
  bool classesChanged = false;
  bool membersChanged = false;  // sequences moved between clusters (or clusters appeared/vanished)
};

class Curation {
 public:
  // Binds to the project's current clustering. Throws reef::Error when the project has none.
  explicit Curation(Project& project);
  // Binds to a given clustering.
  Curation(Project& project, std::int64_t clusteringId);

  std::int64_t clusteringId() const { return m_clustering; }

  // --- reading ---------------------------------------------------------------------------
  std::vector<ClusterRow> clusters();
  ClusterRow cluster(std::int64_t id);
  std::vector<std::int64_t> members(std::int64_t cluster);
  std::int64_t clusterOf(std::int64_t sequence);
  std::vector<ClassRow> classes();
  bool notSame(std::int64_t a, std::int64_t b);
  bool rejected(std::int64_t a, std::int64_t b);

  // --- edits (each one transaction + one journal entry) ------------------------------------
  // Moves every member of clusters[1..] into clusters[0] and removes the emptied clusters.
  EditResult merge(const std::vector<std::int64_t>& clusters);
  // Keeps groups[0] in `cluster` and makes one new cluster per further group. The groups must
  // partition the cluster's members exactly.
  EditResult split(std::int64_t cluster, const std::vector<std::vector<std::int64_t>>& groups);
  // Moves sequences (of any clusters) to `toCluster`, or to a new cluster when toCluster is 0.
  // Clusters left empty are removed.
  EditResult moveSequences(const std::vector<std::int64_t>& sequences, std::int64_t toCluster);
  // Assigns clusters to a class (classId 0 clears the class).
  EditResult assignClass(const std::vector<std::int64_t>& clusters, std::int64_t classId);
  // Several (clusters, class) groups as one edit: one journal entry, so one undo takes back all of
  // them, also after the project was closed (a confirmed page of suggestions). A cluster may appear
  // in one group only.
  EditResult assignClasses(const std::vector<std::pair<std::vector<std::int64_t>, std::int64_t>>& groups);
  EditResult setReviewed(const std::vector<std::int64_t>& clusters, bool reviewed);
  EditResult setJunk(const std::vector<std::int64_t>& clusters, bool junk);
  EditResult renameCluster(std::int64_t cluster, const std::string& name);
  EditResult createClass(const std::string& name, const std::string& color);  // journalId; new id in addedClasses
  EditResult renameClass(std::int64_t classId, const std::string& name);
  EditResult recolorClass(std::int64_t classId, const std::string& color);
  // Deletes a class; clusters of that class lose it (restored by undo).
  EditResult deleteClass(std::int64_t classId);
  // Marks two clusters as "not the same" (kind not_same) or a rejected merge suggestion (rejected).
  EditResult link(std::int64_t a, std::int64_t b, const std::string& kind);

  // Id of the class created by the last createClass() (or redo of it).
  std::int64_t lastCreatedClass() const { return m_lastClass; }

  // --- history -----------------------------------------------------------------------------
  bool canUndo();
  bool canRedo();
  EditResult undo();  // throws reef::Error when there is nothing to undo
  EditResult redo();
  std::vector<JournalEntry> history();  // oldest first

 private:
  EditResult commit(Transaction& tx, const std::string& kind, const std::string& summary, Json ops);
  EditResult replay(std::int64_t journalId, bool forward);
  std::int64_t journalEdge(bool undo);
  // setReviewed / setJunk: one boolean column of the selected clusters.
  EditResult setFlag(const std::vector<std::int64_t>& clusters, const char* field, bool value, const std::string& kind,
                     const std::string& verb, const std::string& suffix);
  void apply(const Json& op, bool forward, EditResult& result);
  void requireCluster(std::int64_t id);
  void requireClass(std::int64_t id);
  Json clusterRecord(std::int64_t id);
  std::int64_t nextClusterId();

  Project& m_project;
  std::int64_t m_clustering = 0;
  std::int64_t m_lastClass = 0;
};

// Stores an automatic clustering: one cluster per distinct label, every sequence a member, and
// makes it the project's current clustering. `params` records how it was made; `dendrogram` is
// the (n-1) x 4 scipy-format linkage as float64 (may be empty). Returns the clustering id.
// With ownTransaction false the caller holds a Transaction (e.g. to inherit labels in the same one).
std::int64_t saveClustering(Project& project, std::int64_t modelId, const Json& params,
                            const std::vector<std::int64_t>& sequences, const std::vector<int>& labels,
                            const std::vector<double>& dendrogram, bool ownTransaction = true);

}  // namespace reef
