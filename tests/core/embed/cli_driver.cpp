// A stand-in for reefsearch's main with only the commands of app/cli/cmd_embed.cpp, so that their
// tests run whether or not app/cli/main.cpp lists them yet (tests/common/cli_driver.h).

#include "tests/common/cli_driver.h"

namespace reef::cli {
int cmdDescribe(int argc, char** argv);
int cmdEmbed(int argc, char** argv);
int cmdWeights(int argc, char** argv);
}  // namespace reef::cli

int main(int argc, char** argv) {
  return reef::test::runCliDriver(argc, argv,
                                  {{"describe", reef::cli::cmdDescribe},
                                   {"embed", reef::cli::cmdEmbed},
                                   {"weights", reef::cli::cmdWeights}});
}
