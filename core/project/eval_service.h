#pragma once
// The descriptor an evaluation (core/eval) runs with, for the CLI and the GUI alike: a plain backend
// (createBackend) or a model of a project (model_service: resolveModel + openModelBackend).

#include <memory>
#include <string>

#include "core/embed/descriptor.h"

namespace reef {

class JobContext;

struct EvalModelSpec {
  BackendOptions backend;   // backend, weights, threads, batch, mode (only the runtime part for a project model)
  std::string project;      // "" = use `backend`; else a PROJECT.reef file
  std::string modelName;    // with a project: the model's name; "" = the model of the current clustering

  // "PROJECT.reef" or "PROJECT.reef:NAME" (the name after the last ".reef:"). Throws reef::Error
  // when the text names no .reef file.
  static EvalModelSpec fromModelArgument(const std::string& text, const BackendOptions& runtime);
  std::string describe() const;  // "classic", "resnet18 (random)", "demo.reef:weak-3"
};

// Opens the backend. A project is opened read-only and closed again before this returns (the
// backend holds its own copy of the weights). Errors name the project, the model or the file.
std::unique_ptr<DescriptorBackend> openEvalBackend(const EvalModelSpec& spec, JobContext* ctx = nullptr);

}  // namespace reef
