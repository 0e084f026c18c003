#pragma once
// The project services that the CLI and the GUI call. A Project owns one SQLite connection to one
// `.reef` file; open it on the thread that uses it (a job on a worker thread opens its own).

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/store/database.h"
#include "core/util/json.h"

namespace reef {

// What a project holds: the counts that `reefsearch info` prints.
struct ProjectInfo {
  std::string path;
  int schemaVersion = 0;
  // Sequences: tracked by the tracker, random (sand / water), imported with their labels (`reefsearch
  // import`: a one-patch sequence per ImageFolder image or CoralNet point, a VIAME / BIIGLE track's
  // boxes; core/project/label_import.h).
  std::int64_t sources = 0, frames = 0, sequences = 0, trackedSequences = 0, randomSequences = 0, importedSequences = 0,
               patches = 0, embeddings = 0, models = 0, clusterings = 0, clusters = 0, classes = 0,
               exemplars = 0, journal = 0, jobs = 0;
  // The current clustering (0: none): its clusters, how many are reviewed, discarded, labelled, and
  // per class (most sequences first) its clusters and sequences.
  std::int64_t currentClustering = 0, currentClusters = 0, reviewedClusters = 0, junkClusters = 0,
               labelledClusters = 0, labelledSequences = 0, currentSequences = 0;
  struct ClassCount {
    std::string name;
    std::int64_t clusters = 0, sequences = 0;
  };
  std::vector<ClassCount> perClass;
  Json toJson() const;
};

class Project {
 public:
  // Creates a new project file (fails if it exists or the folder is not writable).
  static std::unique_ptr<Project> create(const std::string& path);
  // Opens an existing project. Refuses (reef::Error, nothing changed) a non-SQLite file, another
  // program's database, a project from a newer version, a read-only file when mode is ReadWrite.
  // An older project is migrated (ReadWrite only; ReadOnly refuses and says to open it for writing).
  static std::unique_ptr<Project> open(const std::string& path, OpenMode mode = OpenMode::ReadWrite);

  Database& db() { return *m_db; }
  const std::string& path() const { return m_db->path(); }

  ProjectInfo info();

  // Job history: records a job as running, returns its id; finishJob() records its end.
  std::int64_t beginJob(const std::string& kind, const Json& params);
  void finishJob(std::int64_t id, const std::string& status, const std::string& message);

 private:
  explicit Project(std::unique_ptr<Database> db) : m_db(std::move(db)) {}
  std::unique_ptr<Database> m_db;
};

class JobContext;
// Runs `work` as a recorded job: a jobs row 'running' first, then 'done', 'cancelled' or 'failed'
// with the message. Rethrows the work's exception after recording it.
void runRecordedJob(Project& project, const std::string& kind, const Json& params,
                    const std::function<void()>& work);

}  // namespace reef
