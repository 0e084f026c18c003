// A stand-in for reefsearch's main with only the commands of app/cli/cmd_embed.cpp, so that their
// tests run whether or not app/cli/main.cpp lists them yet. Error handling as in main.cpp.

#include <cstdio>
#include <string>

#include "app/cli/args.h"
#include "core/util/error.h"

namespace reef::cli {
int cmdDescribe(int argc, char** argv);
int cmdEmbed(int argc, char** argv);
int cmdWeights(int argc, char** argv);
}  // namespace reef::cli

int main(int argc, char** argv) {
  if (argc < 2) return 2;
  const std::string name = argv[1];
  int (*run)(int, char**) = nullptr;
  if (name == "describe") run = reef::cli::cmdDescribe;
  if (name == "embed") run = reef::cli::cmdEmbed;
  if (name == "weights") run = reef::cli::cmdWeights;
  if (!run) return 2;
  try {
    return run(argc - 2, argv + 2);
  } catch (const reef::cli::UsageError& e) {
    std::fprintf(stderr, "reefsearch %s: %s\n", name.c_str(), e.what());
    return 2;
  } catch (const reef::Cancelled&) {
    std::fprintf(stderr, "error: cancelled; nothing of the unfinished step was written\n");
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
