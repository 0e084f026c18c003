// reefsearch: the command-line front end. Wiring only: every command calls core/project services.

#include <cstdio>
#include <cstring>
#include <iostream>
#include <string>

#include "app/cli/args.h"
#include "app/cli/commands.h"
#include "core/util/error.h"

namespace {

struct Command {
  const char* name;
  int (*run)(int, char**);
  const char* summary;
};

const Command kCommands[] = {
    {"new", reef::cli::cmdNew, "create an empty project file"},
    {"info", reef::cli::cmdInfo, "show what a project holds"},
    {"synth", reef::cli::cmdSynth, "write a synthetic reef video with ground truth"},
    {"demo", reef::cli::cmdDemo, "build the demo project (synthetic reef through every stage)"},
    {"track", reef::cli::cmdTrack, "extract ORB-tracked patch sequences from videos or image folders"},
    {"import", reef::cli::cmdImport, "import labelled patches: an ImageFolder or a CoralNet point export"},
    {"describe", reef::cli::cmdDescribe, "raw descriptor grids of images (resnet18 or classic) as .npy"},
    {"embed", reef::cli::cmdEmbed, "embed every sequence that lacks an embedding for a model"},
    {"weights", reef::cli::cmdWeights, "fetch and check the official ResNet18 weights (needs internet)"},
    {"linkage", reef::cli::cmdLinkage, "Ward linkage of an .npy matrix (scipy format out)"},
    {"cluster", reef::cli::cmdCluster, "Ward over-clustering of a project's sequence embeddings"},
    {"export", reef::cli::cmdExport, "export the labels of the current clustering (csv, imagefolder, coco)"},
    {"simulate", reef::cli::cmdSimulate, "count a simulated annotator's actions: paper flow vs workbench"},
    {"synth-project", reef::cli::cmdSynthProject, "write a large synthetic project (benchmarks, simulate)"},
    {"train", reef::cli::cmdTrain, "triplet fine-tuning of a model (weak, clusters or sequences mode)"},
    {"eval", reef::cli::cmdEval, "the paper's tables: few-shot classification and heatmap segmentation"},
    {"exemplar", reef::cli::cmdExemplar, "add, list, reorder, weight and remove the exemplars of a search"},
    {"heatmap", reef::cli::cmdHeatmap, "similarity heatmap of an image for a search or exemplar images"},
    {"pack", reef::cli::cmdPack, "write a dive pack (model, exemplar descriptors, parameters) for the robot"},
    {"steer", reef::cli::cmdSteer, "replay the steering decisions of a dive pack over a video or image folder"},

};

void usage(FILE* out) {
  std::fprintf(out,
               "usage: reefsearch COMMAND [ARGS...]\n\n"
               "ReefSearch turns unlabelled reef video into a visual similarity operator for a robot.\n\n"
               "commands:\n");
  for (const auto& c : kCommands) std::fprintf(out, "  %-14s %s\n", c.name, c.summary);
  std::fprintf(out, "\nrun 'reefsearch COMMAND --help' for the options of a command.\n"
                    "exit codes: 0 success, 1 failure (reason on stderr), 2 usage error.\n");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    usage(stderr);
    return 2;
  }
  std::string name = argv[1];
  if (name == "--help" || name == "-h" || name == "help") {
    usage(stdout);
    return 0;
  }
  if (name == "--version") {
    std::printf("reefsearch 0.1.0\n");
    return 0;
  }
  for (const auto& c : kCommands) {
    if (name != c.name) continue;
    try {
      return c.run(argc - 2, argv + 2);
    } catch (const reef::cli::UsageError& e) {
      std::fprintf(stderr, "reefsearch %s: %s\n", c.name, e.what());
      return 2;
    } catch (const reef::Cancelled&) {
      std::fprintf(stderr, "error: cancelled; nothing of the unfinished step was written\n");
      return 1;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "error: %s\n", e.what());
      return 1;
    }
  }
  std::fprintf(stderr, "reefsearch: unknown command '%s'\n\n", name.c_str());
  usage(stderr);
  return 2;
}
