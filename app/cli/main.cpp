// reefsearch: the command-line front end. Wiring only: every command calls core/project services.
//
// Built twice (app/CMakeLists.txt). `reefsearch` runs the light commands itself (help, new, info,
// linkage, cluster: SQLite, Eigen and OpenCV's core only, so they start at once and Ward keeps its
// memory) and hands every other command to `reefsearch-engine` with execv (the same process, its
// arguments, its exit code); REEF_CLI_LIGHT marks that build. The engine runs every command.

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <string>
#include <vector>

#include "app/cli/args.h"
#include "app/cli/commands.h"
#include "core/util/error.h"
#include "core/util/memory.h"

namespace {

struct Command {
  const char* name;
  int (*run)(int, char**);  // nullptr: the engine runs it
  const char* summary;
};

#ifdef REEF_CLI_LIGHT
#define REEF_ENGINE(fn) nullptr
#else
#define REEF_ENGINE(fn) fn
#endif

const Command kCommands[] = {
    {"new", reef::cli::cmdNew, "create an empty project file"},
    {"info", reef::cli::cmdInfo, "show what a project holds"},
    {"synth", REEF_ENGINE(reef::cli::cmdSynth), "write a synthetic reef video with ground truth"},
    {"demo", REEF_ENGINE(reef::cli::cmdDemo), "build the demo project (synthetic reef through every stage)"},
    {"track", REEF_ENGINE(reef::cli::cmdTrack), "extract ORB-tracked patch sequences from videos or image folders"},
    {"import", REEF_ENGINE(reef::cli::cmdImport), "import labels: an ImageFolder, CoralNet points, VIAME (DIVE) tracks, BIIGLE annotations"},
    {"combine", REEF_ENGINE(reef::cli::cmdCombine), "combine shard projects (one per video, tracked anywhere) into one"},
    {"describe", REEF_ENGINE(reef::cli::cmdDescribe), "descriptor grids of images (resnet18, classic or a project's model) as .npy"},
    {"embed", REEF_ENGINE(reef::cli::cmdEmbed), "embed every sequence that lacks an embedding for a model"},
    {"weights", REEF_ENGINE(reef::cli::cmdWeights), "fetch and check the official ResNet18 weights (needs internet)"},
    {"linkage", reef::cli::cmdLinkage, "Ward linkage of an .npy matrix (scipy format out)"},
    {"cluster", reef::cli::cmdCluster, "Ward over-clustering of a project's sequence embeddings"},
    {"export", REEF_ENGINE(reef::cli::cmdExport), "export the labels (csv, imagefolder, coco, coralnet, viame, biigle)"},
    {"simulate", REEF_ENGINE(reef::cli::cmdSimulate), "count a simulated annotator's actions: paper flow vs workbench"},
    {"synth-project", REEF_ENGINE(reef::cli::cmdSynthProject), "write a large synthetic project (benchmarks, simulate)"},
    {"train", REEF_ENGINE(reef::cli::cmdTrain), "triplet fine-tuning of a model (weak, clusters or sequences mode)"},
    {"eval", REEF_ENGINE(reef::cli::cmdEval), "the paper's tables: few-shot classification and heatmap segmentation"},
    {"exemplar", REEF_ENGINE(reef::cli::cmdExemplar), "add, list, reorder, weight and remove the exemplars of a search"},
    {"heatmap", REEF_ENGINE(reef::cli::cmdHeatmap), "similarity heatmap of an image for a search or exemplar images"},
    {"pack", REEF_ENGINE(reef::cli::cmdPack), "write a dive pack (model, exemplar descriptors, parameters) for the robot"},
    {"steer", REEF_ENGINE(reef::cli::cmdSteer), "replay the steering decisions of a dive pack over a video or image folder"},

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

std::string directoryOf(const std::string& path) {
  const auto slash = path.rfind('/');
  return slash == std::string::npos ? std::string(".") : path.substr(0, slash);
}

// The engine next to this program (the build tree, or a relocated copy), then where `install` puts
// it (<prefix>/lib/reefsearch/). Without /proc, only the configured install location is tried (never
// the current folder). Replaces this process; returns only when it could not.
int runEngine(const char* command, char** argv) {
  std::vector<char> buf(4096);
  const ssize_t n = ::readlink("/proc/self/exe", buf.data(), buf.size() - 1);
  std::vector<std::string> where;
  if (n > 0) {
    const std::string dir = directoryOf(std::string(buf.data(), static_cast<std::size_t>(n)));
    where = {dir + "/reefsearch-engine", dir + "/../lib/reefsearch/reefsearch-engine"};
  } else {
    where = {std::string(REEF_INSTALL_PREFIX) + "/lib/reefsearch/reefsearch-engine"};
  }
  int err = ENOENT;
  for (const auto& path : where) {
    if (::access(path.c_str(), X_OK) != 0) {
      if (errno != ENOENT) err = errno;  // there, but not runnable (permissions)
      continue;
    }
    ::execv(path.c_str(), argv);
    err = errno;  // found but could not run it
  }
  std::string looked;
  for (const auto& w : where) looked += (looked.empty() ? "" : ", ") + w;
  std::fprintf(stderr, "reefsearch %s: the engine that runs this command could not be started (%s; looked at %s); "
                       "reinstall ReefSearch\n", command, std::strerror(err), looked.c_str());
  return 1;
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
    if (!c.run) return runEngine(c.name, argv);
#ifndef REEF_CLI_LIGHT
    reef::keepFreedMemory();  // per-frame and per-batch buffers are reused (core/util/memory.h)
#endif
    return reef::cli::runCommand(c.name, c.run, argc - 2, argv + 2);
  }
  std::fprintf(stderr, "reefsearch: unknown command '%s'\n\n", name.c_str());
  usage(stderr);
  return 2;
}
