#pragma once
// The project's searches and their exemplars (the CLI's `exemplar` and `heatmap --project`, the
// GUI's exemplar panel and live preview, `pack`). Every edit is one SQLite transaction: it happens
// whole or not at all, and leaves the ranks of the search dense (1..n). Reads are plain queries.
// Data types, box rules and fusion weights: core/search/exemplars.h. Engines: core/search/engine.h.
//
// Storage (schema migration "searches"): exemplars rows carry origin ('patch', 'source', 'file'),
// file_path, label, and for box exemplars the crop as a PNG image (so the search does not depend on
// the file staying where it was); the searches table holds SearchSettings as columns + params JSON.
// A search exists once it has a settings row or an exemplar; "default" always exists.

#include <opencv2/core.hpp>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/embed/descriptor.h"
#include "core/embed/model_blob.h"
#include "core/search/engine.h"
#include "core/search/exemplars.h"
#include "core/search/pack.h"

namespace reef {

class JobContext;
class Project;

// Names of the project's searches, sorted ("default" first).
std::vector<std::string> listSearches(Project& project);
// The settings of a search (defaults, with the name, when it has no row).
SearchSettings searchSettings(Project& project, const std::string& search);
// Stores the settings (insert or replace; settings.check() first). One transaction. A model other
// than the stored one must be in the project (classic or resnet18): reef::Error naming the models.
void setSearchSettings(Project& project, const SearchSettings& settings);
// Deletes a search's settings and exemplars. One transaction; reef::Error when it does not exist.
void deleteSearch(Project& project, const std::string& search);

// Options shared by every "add": where the new exemplar goes in the ranking and how it counts.
struct ExemplarAdd {
  int rank = 0;          // 0 = append at the end; otherwise 1..n+1 (later ones move down)
  double weight = 1.0;   // > 0
  bool negative = false;
  std::int64_t classId = 0;  // 0 = none
  std::string label;
};

// Adds a patch of the project. reef::Error when the patch does not exist or its image is smaller
// than one cell. Returns the new exemplar id.
std::int64_t addPatchExemplar(Project& project, const std::string& search, std::int64_t patchId,
                              const ExemplarAdd& add = {});
// Adds a sequence's middle patch (ord = length / 2) or, with all = true, every patch of it (in
// order, consecutive ranks), in one transaction. Returns the new ids.
std::vector<std::int64_t> addSequenceExemplars(Project& project, const std::string& search, std::int64_t sequenceId,
                                               bool all = false, const ExemplarAdd& add = {});
// Adds a box on frame `frameIndex` of one of the project's sources (read from the source file).
// exemplarSize: see exemplarImage(); default: the search's settings. reef::Error for a box smaller
// than a cell, a frame that cannot be read, an unknown source.
std::int64_t addSourceBoxExemplar(Project& project, const std::string& search, std::int64_t sourceId,
                                  std::int64_t frameIndex, const cv::Rect& box, const ExemplarAdd& add = {});
// Adds a box on any image file (frameIndex 0) or video file (any frame). The crop is stored.
// reef::Error naming the file when it cannot be decoded or the video ends before the frame.
std::int64_t addFileBoxExemplar(Project& project, const std::string& search, const std::string& path,
                                std::int64_t frameIndex, const cv::Rect& box, const ExemplarAdd& add = {});

// A search's exemplars by rank (empty when it has none).
std::vector<Exemplar> listExemplars(Project& project, const std::string& search);
// One exemplar; reef::Error when it does not exist.
Exemplar getExemplar(Project& project, std::int64_t id);
// Moves an exemplar to `rank` (1..n; the others shift). One transaction.
void moveExemplar(Project& project, std::int64_t id, int rank);
// Sets the whole order of a search: `ids` must be exactly its exemplars. One transaction.
void reorderExemplars(Project& project, const std::string& search, const std::vector<std::int64_t>& ids);
void setExemplarWeight(Project& project, std::int64_t id, double weight);  // weight > 0
void setExemplarNegative(Project& project, std::int64_t id, bool negative);
void setExemplarLabel(Project& project, std::int64_t id, const std::string& label);
// Removes an exemplar; the ranks after it close up. One transaction.
void removeExemplar(Project& project, std::int64_t id);

// A search exactly as stored: its exemplar rows (ids, ranks, weights, stored crops: every column)
// and its settings row. What an undo of an exemplar edit puts back (ui/search_panel's undo stack).
struct SearchSnapshot {
  struct Value {
    int type = 5;  // SQLITE_INTEGER 1, FLOAT 2, TEXT 3, BLOB 4, NULL 5
    std::int64_t integer = 0;
    double real = 0;
    std::string bytes;
    bool operator==(const Value& o) const {
      return type == o.type && integer == o.integer && real == o.real && bytes == o.bytes;
    }
  };
  using Row = std::vector<Value>;
  std::string search;
  std::vector<std::string> exemplarColumns, settingsColumns;
  std::vector<Row> exemplars;  // by id
  std::vector<Row> settings;   // none (defaults) or one
  bool operator==(const SearchSnapshot& o) const {
    return search == o.search && exemplarColumns == o.exemplarColumns && settingsColumns == o.settingsColumns &&
           exemplars == o.exemplars && settings == o.settings;
  }
  bool operator!=(const SearchSnapshot& o) const { return !(*this == o); }
};
SearchSnapshot snapshotSearch(Project& project, const std::string& search);
// Puts a search back as `snapshot` has it (rows replaced, same ids), in one transaction. reef::Error
// (nothing changed) when the project no longer allows it, e.g. a patch an exemplar pointed at is gone.
void restoreSearch(Project& project, const SearchSnapshot& snapshot);

// The image an exemplar is described from (BGR, sides multiples of 32): the patch image, or the
// stored crop. reef::Error when it cannot be decoded.
cv::Mat loadExemplarImage(Project& project, const Exemplar& exemplar);

// Which model a search uses: settings.model, or (when empty) the model of the project's current
// clustering, or (no clustering) the classic backend. `modelOverride` non-empty replaces both.
struct SearchModel {
  std::int64_t modelId = 0;   // 0 when the model is not in the project (plain classic)
  std::string name;           // models.name, or "classic-v1"
  std::string backend;        // "classic" or "resnet18"
};
SearchModel resolveSearchModel(Project& project, const std::string& search, const std::string& modelOverride = "");
// The same for a model's name ("" = the model of the current clustering, or classic without one).
// reef::Error naming the project's models when there is no such model.
SearchModel searchModelNamed(Project& project, const std::string& name);
// A backend for that model. `runtime` supplies threads / batch / mode (its backend and weights
// fields are ignored unless the model is absent from the project).
std::unique_ptr<DescriptorBackend> openSearchBackend(Project& project, const SearchModel& model,
                                                     const BackendOptions& runtime, JobContext* ctx = nullptr);
// The model as a self-contained blob (weights included) for the dive pack: loadModelBlob() of
// core/project/model_service.h, or the plain classic blob.
ModelBlob searchModelBlob(Project& project, const SearchModel& model);

// Everything needed to run a search: its settings, exemplars (by rank), their images, fusion
// weights and the model. reef::Error when the search has no positive exemplar.
struct SearchSpec {
  SearchSettings settings;
  SearchModel model;
  std::vector<Exemplar> exemplars;
  std::vector<cv::Mat> images;        // loadExemplarImage, same order
  std::vector<double> fusionWeights;  // fusionWeights(exemplars, settings.rankRule)
  std::vector<ExemplarInput> inputs() const;
  EngineSettings engineSettings() const;
};
SearchSpec loadSearchSpec(Project& project, const std::string& search, const std::string& modelOverride = "");
// A ready engine for a search (describes the exemplars once).
std::unique_ptr<SearchEngine> openSearchEngine(Project& project, const std::string& search,
                                               const BackendOptions& runtime = {}, const std::string& modelOverride = "",
                                               JobContext* ctx = nullptr);

// The dive pack of a search: the model's blob (weights included), every exemplar described once
// with its final fusion weight, the engine and steering parameters and provenance (project path,
// search, exemplar ids and origins, rank rule, model, UTC time). reef::Error as loadSearchSpec and
// loadModelBlob (e.g. a reference model whose weights file is gone).
DivePack makeDivePack(Project& project, const std::string& search, const std::string& modelOverride = "",
                      const BackendOptions& runtime = {}, JobContext* ctx = nullptr);

}  // namespace reef
