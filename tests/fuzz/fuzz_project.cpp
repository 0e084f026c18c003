// libFuzzer target: opening a project file read-only. The bytes are written to a temporary .reef
// file, opened with reef::Database(path, OpenMode::ReadOnly), checked with reef::checkSchema, a
// few count queries are run, then the same file goes through reef::Project::open(ReadOnly) and
// Project::info(). The file (and any -wal/-shm/-journal SQLite made) is removed afterwards.
#include <cstdint>
#include <cstdio>
#include <string>

#include "core/project/project.h"
#include "core/store/database.h"
#include "core/store/schema.h"
#include "core/util/error.h"
#include "fuzz_common.h"

namespace {
void removeAll(const std::string& path) {
  for (const char* suffix : {"", "-wal", "-shm", "-journal"}) std::remove((path + suffix).c_str());
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = reef_fuzz::tempDir() + "/fuzz.reef";
  removeAll(path);
  reef_fuzz::writeBytes(path, data, size);
  try {
    reef::Database db(path, reef::OpenMode::ReadOnly);
    reef::checkSchema(db);
    for (const char* table : {"sources", "sequences", "patches", "embeddings", "clusters", "journal"}) {
      try {
        (void)db.queryInt(std::string("SELECT count(*) FROM ") + table);
      } catch (const reef::Error&) {
      }
    }
  } catch (const reef::Error&) {
  }
  try {
    auto project = reef::Project::open(path, reef::OpenMode::ReadOnly);
    reef::ProjectInfo info = project->info();
    (void)info.toJson().dump();
  } catch (const reef::Error&) {
  }
  removeAll(path);
  return 0;
}
