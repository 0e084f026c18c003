#pragma once
// Typed reads of a project for the front ends: the GUI's widgets hold no SQL (tests/layering), they
// call these (and the services: Curation, the search, model and train services). Each function reads
// through the Project's own connection; none writes, except the workbench's time record.

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/util/json.h"

namespace reef {

class Project;

// A row of the sources table with its sequence count.
struct SourceRow {
  std::int64_t id = 0;
  std::string path, kind;
  std::int64_t width = 0, height = 0;
  double fps = 0;
  std::int64_t frameCount = 0, framesRead = 0, sequences = 0;
  std::string import;  // the `reefsearch import` kind of labelled sequences (imagefolder, coralnet, viame, biigle), else ""
};
std::vector<SourceRow> listSources(Project& project);  // by id
bool findSource(Project& project, std::int64_t id, SourceRow* out);

std::int64_t sequenceLength(Project& project, std::int64_t sequenceId);         // 0: no such sequence
std::int64_t firstPatchOfSequence(Project& project, std::int64_t sequenceId);  // 0: none
// A stored patch's encoded image (PNG/JPEG bytes); empty when there is no such patch.
std::vector<unsigned char> patchImage(Project& project, std::int64_t patchId);

// What `cluster` without --model clusters (cluster_service.h: the model of the newest embedding)
// and how many sequences it embeds; modelId 0 when nothing is embedded.
struct ClusteringInput {
  std::int64_t modelId = 0;
  std::string model;
  std::int64_t sequences = 0;
};
ClusteringInput clusteringInput(Project& project);
std::int64_t currentClusteringId(Project& project);  // 0: none

// The first patch of every member sequence of a clustering, per cluster, by sequence id.
std::map<std::int64_t, std::vector<std::int64_t>> firstPatchesByCluster(Project& project, std::int64_t clusteringId);
// The first patches of up to `k` member sequences spread over a cluster (by sequence id), read
// with LIMIT/OFFSET on the members index so that the cost does not grow with the cluster.
std::vector<std::int64_t> representativePatches(Project& project, std::int64_t clusterId, int k = 4);

// A member sequence of a cluster as the sequence pane shows it.
struct SequenceTile {
  std::int64_t id = 0, cluster = 0, firstFrame = 0;
  std::string source;                // the source's path
  std::vector<std::int64_t> patches; // in order
};
// The members of the given clusters, cluster by cluster in the order given, sequences by id.
std::vector<SequenceTile> sequenceTiles(Project& project, const std::vector<std::int64_t>& clusters);

struct ModelRow {
  std::int64_t id = 0, parentId = 0;  // parentId 0: no parent row (a reference, or trained from one not stored)
  std::string name, backend;
  bool trained = false;  // made by `train` (its params hold the run), e.g. a classic head
};
std::vector<ModelRow> listModels(Project& project);  // by id

struct TrainRunRow {
  std::int64_t id = 0;
  int epoch = 0, bestEpoch = 0;
  Json params = Json::object();  // options, start, data, before (core/train/train.h)
  Json curve = Json::array();
};
std::vector<TrainRunRow> unfinishedTrainRuns(Project& project);  // newest first
bool findTrainRun(Project& project, std::int64_t runId, TrainRunRow* out);

// The workbench's session: PRAGMA data_version (changes when another connection commits), the
// curation time recorded in the project (meta 'curation_seconds'), WAL checkpoints left to the
// session (autocheckpoint off on this connection) and a passive checkpoint on a connection of its
// own (for a worker thread; false when the project is busy or read-only).
std::int64_t dataVersion(Project& project);
std::int64_t curationSeconds(Project& project);
void storeCurationSeconds(Project& project, std::int64_t seconds);
void holdWalCheckpoints(Project& project);
bool checkpointWal(const std::string& projectPath);

}  // namespace reef
