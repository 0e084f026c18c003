// A stand-in for reefsearch's main (app/cli/main.cpp) with only some commands, so that the tests of
// those commands link without the other stages. Error handling and exit codes are main.cpp's
// (reef::cli::runCommand): 2 on a usage error or an unknown command, 1 on a failure or cancellation.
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
    if (std::strcmp(name, c.name) == 0) return reef::cli::runCommand(name, c.run, argc - 2, argv + 2);
  }
  return 2;
}

}  // namespace reef::test
