#include "core/project/eval_service.h"

#include "core/project/model_service.h"
#include "core/project/project.h"
#include "core/util/error.h"
#include "core/util/job.h"

namespace reef {

EvalModelSpec EvalModelSpec::fromModelArgument(const std::string& text, const BackendOptions& runtime) {
  EvalModelSpec s;
  s.backend = runtime;
  const auto pos = text.rfind(".reef:");
  if (pos != std::string::npos) {
    s.project = text.substr(0, pos + 5);
    s.modelName = text.substr(pos + 6);
  } else {
    s.project = text;
  }
  REEF_CHECK(s.project.size() > 5 && s.project.compare(s.project.size() - 5, 5, ".reef") == 0, "model '", text,
             "': expected PROJECT.reef or PROJECT.reef:NAME");
  return s;
}

std::string EvalModelSpec::describe() const {
  if (!project.empty()) return project + (modelName.empty() ? "" : ":" + modelName);
  if (backend.backend == "resnet18")
    return "resnet18 (" + (backend.weights.empty() ? std::string("default weights") : backend.weights) + ")";
  return backend.backend;
}

std::unique_ptr<DescriptorBackend> openEvalBackend(const EvalModelSpec& spec, JobContext* ctx) {
  if (spec.project.empty()) return createBackend(spec.backend, ctx);
  auto project = Project::open(spec.project, OpenMode::ReadOnly);
  const std::int64_t id = resolveModel(project->db(), spec.modelName);
  auto backend = openModelBackend(project->db(), id, spec.backend);
  if (ctx && !backend->warning().empty()) ctx->note(backend->warning());
  return backend;
}

}  // namespace reef
