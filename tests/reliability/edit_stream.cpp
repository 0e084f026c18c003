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
#include "tests/reliability/state_line.h"

using namespace reef;

using reef::testing::appendLine;
using reef::testing::stateLine;


int main(int argc, char** argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: reef_edit_stream PROJECT.reef LOG SEED STEPS\n");
    return 2;
  }
  const std::string path = argv[1], logPath = argv[2];
  const unsigned long seed = std::strtoul(argv[3], nullptr, 10);
  const long steps = std::strtol(argv[4], nullptr, 10);
  try {
    int fd = reef::testing::openLog(logPath);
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
