#pragma once
// The demo project: a synthetic reef (core/synth) run through every stage the engine has, so a
// newcomer sees a full project in one command (`reefsearch demo DIR`, `reefsearch-studio --demo`).

#include <string>

#include "core/synth/synth.h"
#include "core/util/json.h"
#include "core/util/options.h"

namespace reef {

class JobContext;
class Project;

struct DemoOptions {
  SynthOptions synth;       // the synthetic reef (defaults: 150 frames of 640x480)
  bool rebuild = false;     // rebuild even if DIR/demo.reef exists
  static const OptionTable<DemoOptions>& table();  // SynthOptions' fields, then rebuild
};

struct DemoResult {
  std::string projectPath;  // DIR/demo.reef
  std::string dataDir;      // DIR/synth (video, masks, camera, classes)
  std::string labelsPath;   // DIR/demo.labels.csv: true class per sequence (for simulate and purity)
  bool reused = false;      // an existing demo project was kept
  Json toJson() const;
};

// Builds (or reuses) the demo in `dir`: writes the synthetic reef to DIR/synth, then a new project
// DIR/demo.reef into which the video is tracked, embedded (classic backend) and over-clustered. The project is built under a temporary name and
// renamed at the end, so a cancel or failure never leaves a half demo behind.
DemoResult buildDemo(const std::string& dir, const DemoOptions& options, JobContext& ctx);

// Ground truth of a project tracked from a synthetic reef in `dataDir`: for every sequence, the
// majority class (synthClassName) at its patch centres in the masks. Written as CSV
// "sequence_id,class" (the format of `reefsearch simulate --labels`). Returns the sequences written.
std::int64_t writeSynthLabels(Project& project, const std::string& dataDir, const std::string& csvPath);

}  // namespace reef
