// track: ORB patch sequences from videos and image folders, into the project.

#include <cstdio>
#include <iostream>

#include "app/cli/args.h"
#include "app/cli/options_cli.h"
#include "app/cli/commands.h"
#include "app/cli/progress.h"
#include "core/project/combine.h"
#include "core/project/import.h"
#include "core/project/label_import.h"
#include "core/project/project.h"

namespace reef::cli {

int cmdTrack(int argc, char** argv) {
  Args args("track",
            "PROJECT.reef SOURCE... [--fps F] [--scale S] [--features N] [--best K] [--max-distance D]\n"
            "       [--random-per-frame R] [--max-frames M] [--replace] [--json]",
            "Tracks ORB keypoints through each video file or image folder and stores 128x128 patch\n"
            "sequences (plus random patches where keypoints are sparse) in the project. One\n"
            "transaction per source: Ctrl-C or a failure keeps the sources already finished.");
  args.positionals("PROJECT.reef SOURCE...", 2, -1, "the project, then video files or image folders");
  // ImportOptions' table (core/util/options.h): the frame source's, the tracker's and the encoding.
  declareTable(args, ImportOptions::table());
  args.option("no-ransac", "", "keep matches inconsistent with the frame-to-frame motion (as the paper did)");
  args.option("json", "", "print the results as JSON");
  if (!args.parse(argc, argv)) return 0;

  ImportOptions o = readTable(args, ImportOptions::table());
  o.track.ransac = !args.has("no-ransac");
  checkTable(ImportOptions::table(), o);

  const auto& pos = args.positional();
  auto project = Project::open(pos[0], OpenMode::ReadWrite);
  Json results = Json::array();
  bool json = args.has("json");
  int failures = 0;
  for (size_t i = 1; i < pos.size(); ++i) {
    ImportReport r;
    try {
      TerminalProgress progress;
      runRecordedJob(*project, "track", o.toJson().set("source", pos[i]),
                     [&] { r = importSource(*project, pos[i], o, progress); });
    } catch (const Cancelled&) {
      throw;
    } catch (const std::exception& e) {
      // A bad source never stops the others; report it and exit 1 at the end.
      std::fprintf(stderr, "error: %s\n", e.what());
      ++failures;
      continue;
    }
    results.push(r.toJson());
    if (json) continue;
    if (r.skipped) {
      std::printf("%s: already in the project, skipped (use --replace)\n", r.path.c_str());
      continue;
    }
    const double videoSeconds = r.info.fps > 0 ? r.stats.framesRead / r.info.fps : 0;
    std::printf("%s%s\n", r.path.c_str(), r.replaced ? " (replaced)" : "");
    std::printf("  frames read %lld, sampled %lld%s\n", static_cast<long long>(r.stats.framesRead),
                static_cast<long long>(r.stats.framesSampled), r.truncated ? " (video ended early)" : "");
    std::printf("  sequences %lld tracked + %lld random, patches %lld\n", static_cast<long long>(r.stats.sequences),
                static_cast<long long>(r.stats.randomSequences), static_cast<long long>(r.stats.patches));
    std::printf("  length histogram:");
    for (auto& [len, count] : r.stats.lengthHistogram) std::printf(" %d:%lld", len, static_cast<long long>(count));
    std::printf("\n  %.1f s, %.1f sampled frames/s, %.1fx real time\n", r.stats.seconds,
                r.stats.seconds > 0 ? r.stats.framesSampled / r.stats.seconds : 0.0,
                r.stats.seconds > 0 ? videoSeconds / r.stats.seconds : 0.0);
  }
  if (json) std::cout << Json::object().set("sources", results).set("info", project->info().toJson()).dump(2) << "\n";
  return failures ? 1 : 0;
}

int cmdImport(int argc, char** argv) {
  Args args("import",
            "PROJECT.reef (--imagefolder DIR [--group-by REGEX] | --coralnet annotations.csv --images DIR "
            "[--patch-size N] [--border skip|pad] | --viame tracks.csv --media VIDEO|DIR | --biigle report.csv "
            "--media VIDEO|DIR) [--encoding jpg|png] [--json]",
            "Imports labels you already have as labelled one-patch sequences, their classes and a new current\n"
            "clustering (the previous one's clusters carried over, plus one reviewed cluster per class), so the\n"
            "workbench shows them and 'train --mode weak' trains on them.\n"
            "  --imagefolder DIR: every image of DIR/<class>/; --group-by REGEX (searched in the path below\n"
            "    DIR, capture group 1 or the whole match) names the group, e.g. the quadrat image a patch was\n"
            "    cut from; a group is kept whole on one side of the training split. Default: each image alone.\n"
            "  --coralnet CSV --images DIR: CoralNet's annotation export (Name, Row = pixel y, Column =\n"
            "    pixel x, Label or Label code; other columns ignored): a patch centred on every point.\n"
            "  --viame CSV --media VIDEO|DIR: the tracks of a VIAME CSV (DIVE), each a labelled sequence of\n"
            "    its boxes cut from the video's frames or the folder's images; class = best-scoring species.\n"
            "  --biigle CSV --media VIDEO|DIR: a BIIGLE video annotation report (rectangles and circles,\n"
            "    key frames at their times) or image annotation report (one patch per annotation).\n"
            "Bad input (a missing column, a missing or unreadable image, a point or box outside its image, a\n"
            "malformed row, no labels) is refused with the file and line named and nothing stored.");
  args.positionals("PROJECT.reef", 1, 1, "the project");
  declareTable(args, LabelImportOptions::table());
  args.option("json", "", "print the report as JSON");
  if (!args.parse(argc, argv)) return 0;
  const LabelImportOptions o = readTable(args, LabelImportOptions::table());
  checkTable(LabelImportOptions::table(), o);
  auto project = Project::open(args.positional()[0], OpenMode::ReadWrite);
  LabelImportReport r;
  {
    TerminalProgress progress;
    runRecordedJob(*project, "import", o.toJson(), [&] { r = importLabelledPatches(*project, o, progress); });
  }
  if (args.has("json")) {
    std::cout << r.toJson().dump(2) << "\n";
    return 0;
  }
  std::printf("imported %lld labelled patches (%lld groups) from %s into clustering %lld\n",
              static_cast<long long>(r.patches), static_cast<long long>(r.groups), r.sourcePath.c_str(),
              static_cast<long long>(r.clusteringId));
  for (const auto& [name, n] : r.perClass) std::printf("  %-24s %lld\n", name.c_str(), static_cast<long long>(n));
  if (r.skippedBorder) std::printf("  skipped %lld points too close to the border (--border pad keeps them)\n", static_cast<long long>(r.skippedBorder));
  if (r.tracks) std::printf("  %lld tracks over %lld frames\n", static_cast<long long>(r.tracks), static_cast<long long>(r.groups));
  if (r.clipped) std::printf("  clipped %lld boxes to their frame\n", static_cast<long long>(r.clipped));
  if (r.unlabelledTracks) std::printf("  skipped %lld tracks without a species\n", static_cast<long long>(r.unlabelledTracks));
  if (r.skippedShapes) std::printf("  skipped %lld annotations that are neither rectangles nor circles\n", static_cast<long long>(r.skippedShapes));
  if (r.extraLabels) std::printf("  %lld further labels of annotations ignored (each takes its first)\n", static_cast<long long>(r.extraLabels));
  if (r.otherMedia) std::printf("  skipped %lld annotations on other videos\n", static_cast<long long>(r.otherMedia));
  if (r.padded) std::printf("  padded %lld patches at the border\n", static_cast<long long>(r.padded));
  std::printf("  classes: %zu new, %zu reused; %lld clusters carried over\n", r.newClasses.size(), r.reusedClasses.size(),
              static_cast<long long>(r.keptClusters));
  return 0;
}

int cmdCombine(int argc, char** argv) {
  Args args("combine", "OUT.reef SHARD.reef... [--skip-duplicates] [--no-clusterings] [--json]",
            "Combines projects (shards: e.g. one per video, tracked and embedded on many machines) into a new\n"
            "project OUT: their sources, sequences, patches, models with their embeddings (an identical model\n"
            "in two shards is one model; nothing is recomputed), classes (merged by name), exemplars and\n"
            "searches, and their jobs as provenance. Ids are renumbered. OUT is written atomically: complete\n"
            "or absent. Refused with nothing written: a newer schema, the same source in two shards (unless\n"
            "--skip-duplicates), a shard with clusterings (unless --no-clusterings), a shard given twice.\n"
            "Then: reefsearch embed OUT (what is not embedded yet), reefsearch cluster OUT.");
  args.positionals("OUT.reef SHARD.reef...", 2, -1, "the new project, then the shards");
  declareTable(args, CombineOptions::table());
  args.option("json", "", "print the report as JSON");
  if (!args.parse(argc, argv)) return 0;
  const CombineOptions o = readTable(args, CombineOptions::table());
  const auto& pos = args.positional();
  const std::vector<std::string> shards(pos.begin() + 1, pos.end());
  const bool json = args.has("json");
  CombineReport r;
  {
    TerminalProgress progress(json);
    r = combineProjects(pos[0], shards, o, progress);
    progress.finish();
  }
  if (json) {
    std::cout << r.toJson().dump(2) << "\n";
    return 0;
  }
  std::printf("%s: %zu shards combined in %.1f s\n  %lld sources, %lld frames, %lld sequences, %lld patches\n", r.out.c_str(),
              r.shards.size(), r.seconds, static_cast<long long>(r.sources), static_cast<long long>(r.frames),
              static_cast<long long>(r.sequences), static_cast<long long>(r.patches));
  std::printf("  %lld models (%lld shard models recognised as one already there), %lld embeddings, %lld classes, %lld jobs\n",
              static_cast<long long>(r.models), static_cast<long long>(r.modelsReused), static_cast<long long>(r.embeddings),
              static_cast<long long>(r.classes), static_cast<long long>(r.jobs));
  if (r.skippedSources) std::printf("  left out %lld duplicate sources\n", static_cast<long long>(r.skippedSources));
  if (r.droppedClusterings) std::printf("  left out %lld clusterings\n", static_cast<long long>(r.droppedClusterings));
  if (r.skippedTrainRuns) std::printf("  %lld training checkpoints not copied (the trained models are)\n", static_cast<long long>(r.skippedTrainRuns));
  return 0;
}

}  // namespace reef::cli
