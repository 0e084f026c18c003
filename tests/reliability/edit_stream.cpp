// reef_edit_stream PROJECT.reef LOG SEED STEPS
//
// The crash-safety harness's writer: applies STEPS random merge / split / move / assign / review /
// undo / redo / delete-class steps to the project's current clustering through reef::Curation (the
// same mix as the random test in tests/core/project/curation_test.cpp) and, after each call has
// returned, appends one line to LOG and fsyncs it:
//
//   <step> <journal max id> <journal entries with undone = 0> <snapshot hash>
//
// Line 0 is the state before the first step. A step that makes two calls (create a class, then
// assign it) writes a line after each, both with the step's number. A line on disk therefore means that the edit had
// returned before the process was killed; kill_harness.py checks that the project holds it. The
// choice of steps depends only on SEED and the project's state, so a run on a fresh copy of the
// same project with the same SEED retraces it (the harness uses that to know the one step that may
// have committed after the last line). The hash is FNV-1a 64 of the snapshot text below;
// kill_harness.py computes the same text in Python.
//
// Exit codes: 0 done, 1 an unexpected error (message on stderr), 2 usage.

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "core/project/curation.h"
#include "core/project/project.h"
#include "core/store/database.h"
#include "core/util/error.h"
#include "tests/common/curation_fixture.h"

using namespace reef;

namespace {

// Everything a curation edit can change, one row per line, one "--" line after each table.
// Keep in step with snapshot_text() in kill_harness.py.
std::string snapshotText(Database& db, std::int64_t clustering) {
  const std::string c = std::to_string(clustering);
  const std::pair<std::string, int> queries[] = {
      {"SELECT id, name, coalesce(class_id, 0), reviewed, junk, label FROM clusters WHERE clustering_id = " + c +
           " ORDER BY id", 6},
      {"SELECT sequence_id, cluster_id FROM cluster_members WHERE clustering_id = " + c + " ORDER BY sequence_id", 2},
      {"SELECT id, name, color FROM classes ORDER BY id", 3},
      {"SELECT a, b, kind FROM cluster_links WHERE clustering_id = " + c + " ORDER BY a, b, kind", 3},
  };
  std::ostringstream out;
  ReadTransaction rt(db);
  for (const auto& [sql, columns] : queries) {
    auto& q = db.prepare(sql);
    while (q.step()) {
      out << q.text(0);
      for (int i = 1; i < columns; ++i) out << "," << q.text(i);
      out << "\n";
    }
    q.reset();
    out << "--\n";
  }
  return out.str();
}

std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char ch : s) {
    h ^= ch;
    h *= 1099511628211ull;
  }
  return h;
}

void appendLine(int fd, const std::string& line) {
  const char* p = line.data();
  size_t left = line.size();
  while (left > 0) {
    ssize_t n = ::write(fd, p, left);
    if (n < 0 && errno == EINTR) continue;
    REEF_CHECK(n > 0, "log: write failed (", std::strerror(errno), ")");
    p += n;
    left -= static_cast<size_t>(n);
  }
  REEF_CHECK(::fsync(fd) == 0, "log: fsync failed (", std::strerror(errno), ")");
}

std::string stateLine(Project& p, std::int64_t clustering, long step) {
  Database& db = p.db();
  std::int64_t maxId, done;
  std::string text;
  {
    ReadTransaction rt(db);  // the three reads see one state
    maxId = db.queryInt("SELECT coalesce(max(id), 0) FROM journal");
    done = db.queryInt("SELECT count(*) FROM journal WHERE undone = 0");
    text = snapshotText(db, clustering);
  }
  char buf[128];
  std::snprintf(buf, sizeof buf, "%ld %" PRId64 " %" PRId64 " %016" PRIx64 "\n", step, maxId, done, fnv1a(text));
  return buf;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: reef_edit_stream PROJECT.reef LOG SEED STEPS\n");
    return 2;
  }
  const std::string path = argv[1], logPath = argv[2];
  const unsigned long seed = std::strtoul(argv[3], nullptr, 10);
  const long steps = std::strtol(argv[4], nullptr, 10);
  try {
    int fd = ::open(logPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_APPEND | O_CLOEXEC, 0644);
    REEF_CHECK(fd >= 0, logPath, ": cannot open the log (", std::strerror(errno), ")");
    auto p = Project::open(path, OpenMode::ReadWrite);
    Curation c(*p);
    std::mt19937 rng(static_cast<std::mt19937::result_type>(seed));
    appendLine(fd, stateLine(*p, c.clusteringId(), 0));
    for (long step = 1; step <= steps; ++step) {
      // One line per call that returned (a step may make two calls).
      reef::testing::randomEditStep(c, rng, step, [&] { appendLine(fd, stateLine(*p, c.clusteringId(), step)); });
      appendLine(fd, stateLine(*p, c.clusteringId(), step));
    }
    ::close(fd);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "reef_edit_stream: %s\n", e.what());
    return 1;
  }
  return 0;
}
