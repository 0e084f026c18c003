#pragma once
// --model PROJECT.reef[:NAME], as describe and eval take it: a model of a project, which brings its
// own backend and weights.

#include "app/cli/args.h"
#include "core/project/eval_service.h"
#include "core/util/error.h"

namespace reef::cli {

// The descriptor a command runs with: --model's project model (with `runtime`'s threads, batch,
// mode and precision), else `runtime` itself. UsageError when --model comes with --backend or
// --weights, or names no .reef file.
inline EvalModelSpec descriptorSpec(const Args& args, const BackendOptions& runtime) {
  if (!args.has("model")) {
    EvalModelSpec plain;
    plain.backend = runtime;
    return plain;
  }
  if (args.has("backend") || args.has("weights"))
    throw UsageError("--model takes the model's own backend and weights: drop --backend/--weights");
  try {
    return EvalModelSpec::fromModelArgument(args.get("model"), runtime);
  } catch (const Error& e) {
    throw UsageError(e.what());
  }
}

}  // namespace reef::cli
