#pragma once
// Survey-scale work in shards: each video tracked (and embedded) into a project of its own, on as
// many machines as there are (GNU parallel, a SLURM job array: docs/survey.md), then the shards
// combined into one project that is clustered and curated as usual.
//
// What a shard brings: its sources, sequences, patches, models with their embeddings, classes,
// exemplars and searches, and its jobs (provenance; each copied job's params gain
// "combined_from": the shard). Ids are renumbered (offset by what is already there). Identical models
// are recognised by their key (backend, weights or version, precision, sequence rule, input size:
// what makes two embeddings comparable), so embeddings made in the shards are used as they are and
// never recomputed; a model that only shares a name is kept apart, renamed "<name>-2".
// Classes are merged by name; searches by name (the first shard's settings win).
//
// Refused, naming the shard, with nothing written: a project of a newer (or, read-only, older)
// schema version; the same source in two shards or already in the target (unless skipDuplicates:
// the later copy is left out, counted); a shard with clusterings (its labels live in them, and the
// clusterings of different shards do not make one clustering: combine unclustered shards and cluster
// the result, or noClusterings to leave them out, keeping the classes); a shard listed twice or the
// target itself. Training runs (checkpoints) are project-local and are not copied (counted).
//
// combineProjects writes OUT atomically (built as a temporary sibling, renamed at the end: OUT is
// complete or absent). importShards adds shards to an open project in one transaction.

#include <cstdint>
#include <string>
#include <vector>

#include "core/util/json.h"
#include "core/util/options.h"

namespace reef {

class JobContext;
class Project;

struct CombineOptions {
  bool skipDuplicates = false;  // leave out a source that is already there instead of refusing
  bool noClusterings = false;   // leave the shards' clusterings out instead of refusing
  static const OptionTable<CombineOptions>& table();  // each field bound once
  Json toJson() const { return table().toJson(*this); }
};

struct CombineReport {
  std::string out;
  std::vector<std::string> shards;
  std::int64_t sources = 0, frames = 0, sequences = 0, patches = 0;  // in the result (frames: tracked frames)
  std::int64_t models = 0, embeddings = 0, classes = 0, jobs = 0;
  std::int64_t modelsReused = 0;       // shard models recognised as one already there
  std::int64_t skippedSources = 0;     // duplicates left out (skipDuplicates)
  std::int64_t skippedTrainRuns = 0;   // training checkpoints not copied
  std::int64_t droppedClusterings = 0; // noClusterings
  double seconds = 0;
  Json toJson() const;
};

CombineReport combineProjects(const std::string& out, const std::vector<std::string>& shards, const CombineOptions& options,
                              JobContext& ctx);
CombineReport importShards(Project& project, const std::vector<std::string>& shards, const CombineOptions& options,
                           JobContext& ctx);

}  // namespace reef
