#pragma once
// Synthetic large projects for benchmarks and for the simulated annotator: no video, no tracking,
// no network, just the tables the merge workbench reads, at any size (100k sequences / 1k clusters
// in seconds).
//
// What a generated project holds:
//   - one fake source "synthetic://reef?seed=S" (1280x720, 10 fps);
//   - N tracked sequences of 2-4 patches each (128x128 boxes drifting over consecutive frames) with
//     small JPEG images (~2-4 KB). Every cluster has a hidden true class (one of `classes`, 6 by
//     default); the colour of a patch follows the true class of its sequence, the texture (stripe
//     orientation and frequency, spots) follows its cluster, so thumbnails of different clusters
//     differ and a few "wrong" sequences inside a cluster stand out by colour. A handful of
//     base images per (cluster, class) are encoded once and reused;
//   - a model row "synthetic" (backend "synthetic") with one embedding per sequence: float32,
//     rows = 1, cols = 64, row-major, raw bytes in embeddings.data; cluster centre + noise, where
//     cluster centres scatter around their class centre and some lean toward another class (the
//     ambiguous clusters a person has to look at);
//   - the current clustering (saveClustering) with exactly K clusters of uneven sizes (log-normal).
//   - Ground truth, outside the project: PATH + ".labels.csv" with header "sequence_id,class" and
//     the true class name of every sequence (a small fraction of sequences differ from the
//     majority class of their cluster, as in a real over-clustering).
// The same seed gives the same project (same rows, same embedding bytes, same labels).

#include <cstdint>
#include <string>
#include <vector>

#include "core/util/json.h"
#include "core/util/options.h"

namespace reef {

class JobContext;

struct SynthProjectOptions {
  std::int64_t sequences = 1000;
  int clusters = 50;
  std::uint64_t seed = 1;
  int classes = 6;             // hidden true classes (names: coral, sand, algae, sponge, rock, water, class_7, ...)
  int dims = 64;               // embedding length
  double impurity = 0.015;     // fraction of sequences whose true class differs from their cluster's
  double ambiguous = 0.3;      // fraction of clusters whose centre leans toward another class
  int batch = 5000;            // sequences per transaction
  // Each field bound once (core/util/options.h): the CLI's options, the record, the checks.
  static const OptionTable<SynthProjectOptions>& table();
  void check() const;          // the first bad field, as an OptionError whose message starts with its key
  Json toJson() const;
};

struct SynthProjectReport {
  std::string path, labelsPath;
  std::int64_t sequences = 0, patches = 0, clusters = 0, classes = 0, embeddings = 0;
  std::int64_t modelId = 0, clusteringId = 0;
  std::int64_t imageBytes = 0;  // total encoded patch bytes stored
  std::int64_t distinctImages = 0;  // JPEGs actually encoded (the rest reuse them)
  double seconds = 0;
  Json toJson() const;
};

// Creates the project at `path` (refuses an existing file) and its labels CSV. On failure or
// cancellation the half-written files are removed. Progress goes to ctx.
SynthProjectReport generateProject(const std::string& path, const SynthProjectOptions& options, JobContext& ctx);
SynthProjectReport generateProject(const std::string& path, std::int64_t sequences, int clusters, std::uint64_t seed,
                                   JobContext& ctx);

// Names of the hidden classes, in class-index order.
std::vector<std::string> synthClassNames(int classes);

}  // namespace reef
