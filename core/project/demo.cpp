#include "core/project/demo.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "core/project/import.h"
#include "core/project/project.h"
#include "core/util/error.h"
#include "core/util/fileio.h"
#include "core/util/job.h"

namespace reef {

Json DemoResult::toJson() const {
  return Json::object().set("project", projectPath).set("data", dataDir).set("reused", reused);
}

namespace {
void makeDir(const std::string& dir) {
  if (::mkdir(dir.c_str(), 0755) != 0 && errno != EEXIST) REEF_FAIL(dir, ": cannot create (", std::strerror(errno), ")");
}
void removeProjectFiles(const std::string& path) {
  for (const char* suffix : {"", "-wal", "-shm", "-journal"}) ::unlink((path + suffix).c_str());
}
}  // namespace

DemoResult buildDemo(const std::string& dir, const DemoOptions& options, JobContext& ctx) {
  options.synth.check();
  DemoResult result;
  makeDir(dir);
  result.projectPath = dir + "/demo.reef";
  result.dataDir = dir + "/synth";
  if (!options.rebuild && pathExists(result.projectPath)) {
    Project::open(result.projectPath, OpenMode::ReadOnly);  // checks that it is a usable project
    result.reused = true;
    ctx.note("using the existing demo project " + result.projectPath + " (rebuild with --rebuild)");
    return result;
  }

  ctx.note("writing the synthetic reef to " + result.dataDir);
  writeSynthDataset(options.synth, result.dataDir, ctx);

  const std::string tmp = dir + "/.demo-building.reef";
  removeProjectFiles(tmp);
  try {
    {
      auto project = Project::create(tmp);
      ImportOptions import;
      ctx.note("tracking patch sequences");
      runRecordedJob(*project, "track", import.toJson(), [&] {
        ImportReport r = importSource(*project, result.dataDir + "/reef.avi", import, ctx);
        ctx.note("tracked " + std::to_string(r.stats.sequences) + " sequences and " +
                 std::to_string(r.stats.randomSequences) + " random patches from " +
                 std::to_string(r.stats.framesSampled) + " frames");
      });
      project->db().exec("PRAGMA wal_checkpoint(TRUNCATE)");
    }
    removeProjectFiles(result.projectPath);
    if (::rename(tmp.c_str(), result.projectPath.c_str()) != 0)
      REEF_FAIL(result.projectPath, ": cannot move the demo project into place (", std::strerror(errno), ")");
  } catch (...) {
    removeProjectFiles(tmp);
    throw;
  }
  return result;
}

}  // namespace reef
