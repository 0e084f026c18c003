// A stand-in for reefsearch's main (app/cli/main.cpp) with only some commands, so that the tests of
// those commands link without the other stages. Error handling and exit codes as in main.cpp:
// 2 on a usage error or an unknown command, 1 on a failure or cancellation.
#pragma once

#include <cstdio>
#include <cstring>
#include <exception>
#include <initializer_list>

#include "app/cli/args.h"
#include "core/util/error.h"

namespace reef::test {

struct CliCommand {
  const char* name;
  int (*run)(int argc, char** argv);
};

// Runs the command named by argv[1] with the arguments after it.
inline int runCliDriver(int argc, char** argv, std::initializer_list<CliCommand> commands) {
  if (argc < 2) return 2;
  const char* name = argv[1];
  for (const CliCommand& c : commands) {
    if (std::strcmp(name, c.name) != 0) continue;
    try {
      return c.run(argc - 2, argv + 2);
    } catch (const reef::cli::UsageError& e) {
      std::fprintf(stderr, "reefsearch %s: %s\n", name, e.what());
      return 2;
    } catch (const reef::Cancelled&) {
      std::fprintf(stderr, "error: cancelled; nothing of the unfinished step was written\n");
      return 1;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "error: %s\n", e.what());
      return 1;
    }
  }
  return 2;
}

}  // namespace reef::test
