// Commands about the project file itself: new, info.

#include <cstdio>
#include <iostream>

#include "app/cli/args.h"
#include "app/cli/commands.h"
#include "core/project/project.h"

namespace reef::cli {

int cmdNew(int argc, char** argv) {
  Args args("new", "PROJECT.reef", "Creates an empty project file (one SQLite database holding all state).");
  args.positionals("PROJECT.reef", 1, 1, "the project file to create; it must not exist");
  args.option("json", "", "print the result as JSON");
  if (!args.parse(argc, argv)) return 0;
  auto project = Project::create(args.positional()[0]);
  if (args.has("json")) std::cout << project->info().toJson().dump(2) << "\n";
  else std::printf("created %s\n", project->path().c_str());
  return 0;
}

int cmdInfo(int argc, char** argv) {
  Args args("info", "PROJECT.reef [--json]", "Shows what a project holds. Opens the file read-only.");
  args.positionals("PROJECT.reef", 1, 1, "the project file");
  args.option("json", "", "print the counts as JSON");
  if (!args.parse(argc, argv)) return 0;
  auto project = Project::open(args.positional()[0], OpenMode::ReadOnly);
  ProjectInfo i = project->info();
  if (args.has("json")) {
    std::cout << i.toJson().dump(2) << "\n";
    return 0;
  }
  std::printf("project      %s (version %d)\n", i.path.c_str(), i.schemaVersion);
  std::printf("sources      %lld\n", static_cast<long long>(i.sources));
  std::printf("frames       %lld\n", static_cast<long long>(i.frames));
  std::printf("sequences    %lld (%lld tracked, %lld random, %lld imported with labels)\n",
              static_cast<long long>(i.sequences), static_cast<long long>(i.trackedSequences),
              static_cast<long long>(i.randomSequences), static_cast<long long>(i.importedSequences));
  std::printf("patches      %lld\n", static_cast<long long>(i.patches));
  std::printf("embeddings   %lld\n", static_cast<long long>(i.embeddings));
  std::printf("models       %lld\n", static_cast<long long>(i.models));
  std::printf("clusterings  %lld\n", static_cast<long long>(i.clusterings));
  std::printf("clusters     %lld\n", static_cast<long long>(i.clusters));
  std::printf("classes      %lld\n", static_cast<long long>(i.classes));
  std::printf("exemplars    %lld\n", static_cast<long long>(i.exemplars));
  std::printf("journal      %lld entries\n", static_cast<long long>(i.journal));
  std::printf("jobs         %lld\n", static_cast<long long>(i.jobs));
  if (i.currentClustering) {
    std::printf("current      clustering %lld: %lld clusters, %lld reviewed, %lld discarded, %lld with a class\n",
                static_cast<long long>(i.currentClustering), static_cast<long long>(i.currentClusters),
                static_cast<long long>(i.reviewedClusters), static_cast<long long>(i.junkClusters),
                static_cast<long long>(i.labelledClusters));
    std::printf("             %lld of %lld sequences in a class\n", static_cast<long long>(i.labelledSequences),
                static_cast<long long>(i.currentSequences));
    for (const auto& c : i.perClass)
      std::printf("  %-24s %lld clusters, %lld sequences\n", c.name.c_str(), static_cast<long long>(c.clusters),
                  static_cast<long long>(c.sequences));
  }
  return 0;
}

}  // namespace reef::cli
