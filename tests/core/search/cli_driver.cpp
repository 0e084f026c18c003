// A stand-in for reefsearch's main with only the commands of app/cli/cmd_search.cpp (exemplar,
// heatmap, pack, steer), so their tests link without the other stages (tests/common/cli_driver.h).

#include "app/cli/commands.h"
#include "tests/common/cli_driver.h"

int main(int argc, char** argv) {
  return reef::test::runCliDriver(argc, argv,
                                  {{"exemplar", reef::cli::cmdExemplar},
                                   {"heatmap", reef::cli::cmdHeatmap},
                                   {"pack", reef::cli::cmdPack},
                                   {"steer", reef::cli::cmdSteer}});
}
