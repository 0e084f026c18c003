#pragma once
// The demo project: a synthetic reef (core/synth) run through every stage the engine has, so a
// newcomer sees a full project in one command (`reefsearch demo DIR`, `reefsearch-studio --demo`).

#include <string>

#include "core/synth/synth.h"
#include "core/util/json.h"

namespace reef {

class JobContext;

struct DemoOptions {
  SynthOptions synth;       // the synthetic reef (defaults: 150 frames of 640x480)
  bool rebuild = false;     // rebuild even if DIR/demo.reef exists
};

struct DemoResult {
  std::string projectPath;  // DIR/demo.reef
  std::string dataDir;      // DIR/synth (video, masks, camera, classes)
  bool reused = false;      // an existing demo project was kept
  Json toJson() const;
};

// Builds (or reuses) the demo in `dir`: writes the synthetic reef to DIR/synth, then a new project
// DIR/demo.reef into which the video is tracked. The project is built under a temporary name and
// renamed at the end, so a cancel or failure never leaves a half demo behind.
DemoResult buildDemo(const std::string& dir, const DemoOptions& options, JobContext& ctx);

}  // namespace reef
