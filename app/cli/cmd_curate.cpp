// export, simulate, synth-project: the labels out of a project, the simulated annotator, and
// synthetic large projects for benchmarks.

#include <cstdio>
#include <iostream>

#include "app/cli/args.h"
#include "app/cli/options_cli.h"
#include "app/cli/commands.h"
#include "app/cli/progress.h"
#include "core/project/export.h"
#include "core/project/project.h"
#include "core/project/simulate.h"
#include "core/project/synth_project.h"
#include "core/project/train_service.h"

namespace reef::cli {

// (Also to be declared in app/cli/commands.h.)
int cmdExport(int argc, char** argv);
int cmdSimulate(int argc, char** argv);
int cmdSynthProject(int argc, char** argv);

int cmdExport(int argc, char** argv) {
  Args args("export",
            "PROJECT.reef --format csv|imagefolder|coco|coralnet|viame|biigle --out PATH [--with-suggestions] "
            "[--frames-dir DIR] [--labelset FILE] [--json]",
            "Exports the labels of the current clustering: every patch of every sequence whose cluster\n"
            "has a class (junk clusters skipped).\n"
            "  csv          one row per patch: sequence_id, patch_id, class, cluster_id, source,\n"
            "               frame_index, x, y, w, h\n"
            "  imagefolder  PATH/<class>/<sequence>_<patch>.jpg|png, the stored image bytes as they are;\n"
            "               PATH must be new or an empty folder\n"
            "  coco         COCO detection JSON of the labelled boxes on their source frames\n"
            "  coralnet     CoralNet annotations CSV (Name,Row,Column,Label: a point at every patch centre)\n"
            "               and its labelset file (PATH's stem + _labelset.csv); --with-suggestions adds\n"
            "               Machine suggestion/confidence 1..5; --frames-dir DIR writes the frames named\n"
            "  viame        VIAME CSV for DIVE: every sequence a track (one file per source)\n"
            "  biigle       BIIGLE video annotation CSV (a rectangle per sequence, key frames in seconds);\n"
            "               image-folder sources as BIIGLE's image annotation CSV\n"
            "Files are written atomically: a failure leaves no half export.");
  args.positionals("PROJECT.reef", 1, 1, "the project");
  args.option("format", "F", "csv, imagefolder, coco, coralnet, viame or biigle", "csv");
  args.option("out", "PATH", "the file (csv, coco) or folder (imagefolder) to write");
  declareTable(args, ExportOptions::table());
  args.option("json", "", "print the results as JSON");
  args.required("out");
  if (!args.parse(argc, argv)) return 0;
  if (args.get("out").empty()) throw UsageError("--out PATH is required");
  ExportFormat format{};
  try {
    format = parseExportFormat(args.get("format"));
  } catch (const Error& e) {
    throw UsageError(e.what());
  }
  const ExportOptions options = readTable(args, ExportOptions::table());
  checkWith(ExportOptions::table(), [&] { options.checkFor(format); });
  auto project = Project::open(args.positional()[0], OpenMode::ReadOnly);
  const bool json = args.has("json");
  TerminalProgress progress(json);  // also routes Ctrl-C to cancel
  ExportReport r = exportLabels(*project, format, args.get("out"), options, progress);
  progress.finish();
  if (json) {
    std::cout << r.toJson().dump(2) << "\n";
    return 0;
  }
  std::printf("%s: %lld patches of %lld sequences in %lld clusters, %lld classes", r.path.c_str(),
              static_cast<long long>(r.patches), static_cast<long long>(r.sequences), static_cast<long long>(r.clusters),
              static_cast<long long>(r.classes));
  if (r.images) std::printf(", %lld images", static_cast<long long>(r.images));
  std::printf("\n  %.1f MB in %.2f s\n", static_cast<double>(r.bytes) / 1e6, r.seconds);
  if (r.files.size() > 1)
    for (const auto& f : r.files) std::printf("  wrote %s\n", f.c_str());
  if (r.framesWritten) std::printf("  %lld frames written to %s\n", static_cast<long long>(r.framesWritten), options.framesDir.c_str());
  if (r.noFrames)
    std::printf("  left out %lld patches of imported ImageFolders (they have no source frame)\n", static_cast<long long>(r.noFrames));
  return 0;
}

int cmdSimulate(int argc, char** argv) {
  Args args("simulate", "PROJECT.reef --labels FILE [--target C] [--page N] [--merge-review N] [--keep] [--json]",
            "Runs a scripted annotator who knows the true class of every sequence (FILE: a CSV\n"
            "sequence_id,class) through two flows, each on its own copy of the project, and counts\n"
            "the UI actions until the target share of sequences sits in a cluster of their class:\n"
            "  paper      one view and one key per cluster (view, class digit, next)\n"
            "  workbench  merge queue, novel-cluster seeding, pages of suggested classes\n"
            "Both then correct impure labelled clusters (the misplaced sequences moved out to their\n"
            "class; the workbench by cohesion, most atypical first). With --loop C the workbench flow\n"
            "is the label-train-recluster loop: pass 1 labels to coverage C, then 'train --mode weak\n"
            "--reembed' on the copy (the new clustering inherits every label), then pass 2 to the target.\n"
            "The project itself is only read.");
  args.positionals("PROJECT.reef", 1, 1, "the project (with a current clustering and embeddings)");
  args.option("labels", "FILE", "ground truth CSV: sequence_id,class");
  // SimulationOptions' table (core/util/options.h): --target, --page, --merge-review, --seed-per-class,
  // --loop, --work-dir, --keep.
  declareTable(args, SimulationOptions::table());
  args.option("no-corrections", "", "no correction phase (labelling whole clusters only)");
  args.option("loop-epochs", "N", "epochs of the loop's training (0 = what fits)", "0");
  args.option("loop-seed", "S", "seed of the loop's training", "0");
  args.option("threads", "T", "threads of the loop's training (0 = all cores)", "0");
  args.option("json", "", "print the results as JSON");
  args.required("labels");
  if (!args.parse(argc, argv)) return 0;
  if (args.get("labels").empty()) throw UsageError("--labels FILE is required");
  SimulationOptions o = readTable(args, SimulationOptions::table());
  o.corrections = !args.has("no-corrections");
  checkTable(SimulationOptions::table(), o);
  LoopStep step;
  if (o.loopPass1Coverage > 0) {
    TrainOptions to;
    to.mode = "weak";
    to.reembed = true;
    to.epochs = static_cast<int>(args.getInt("loop-epochs"));
    to.seed = static_cast<std::uint64_t>(args.getInt("loop-seed"));
    to.threads = static_cast<int>(args.getInt("threads"));
    try {
      to.check();
    } catch (const OptionError& e) {  // the loop's training options, worded with this command's flags
      const std::string flag = e.field() == "epochs" ? "loop-epochs" : e.field() == "seed" ? "loop-seed" : e.field();
      throw UsageError("--" + flag + " " + e.rest());
    }
    step = [to](Project& copy, JobContext& ctx) {
      const TrainReport tr = trainModel(copy, to, ctx);
      return Json::object()
          .set("model", tr.modelName)
          .set("trainable", tr.trainable)
          .set("best_epoch", tr.bestEpoch)
          .set("few_shot_before", tr.fewShotBefore)
          .set("few_shot_after", tr.fewShotAfter)
          .set("seconds", tr.seconds)
          .set("reembed", tr.reembed);
    };
  }
  const bool json = args.has("json");
  TerminalProgress progress(json);  // also routes Ctrl-C to cancel
  SimulationReport r = simulateAnnotator(args.positional()[0], args.get("labels"), o, progress, step);
  progress.finish();
  if (json) {
    std::cout << r.toJson().dump(2) << "\n";
    return 0;
  }
  std::printf("%lld sequences in %lld clusters, %lld classes; target coverage %.2f\n", static_cast<long long>(r.sequences),
              static_cast<long long>(r.clusters), static_cast<long long>(r.classes), o.targetCoverage);
  for (const FlowResult* f : {&r.paper, &r.ours}) {
    std::printf("%-10s %6lld actions (classes %lld, views %lld, keys %lld, clicks %lld), %lld edits, coverage %.3f%s\n",
                f->flow.c_str(), static_cast<long long>(f->actions), static_cast<long long>(f->classActions),
                static_cast<long long>(f->viewActions), static_cast<long long>(f->keyActions),
                static_cast<long long>(f->clickActions), static_cast<long long>(f->edits), f->coverage,
                f->reached ? "" : " (target not reached)");
    if (!f->copyPath.empty()) std::printf("           copy: %s\n", f->copyPath.c_str());
  }
  std::printf("workbench: %lld merges accepted, %lld rejected, %lld seeded, %lld pages, suggestions %lld/%lld right, "
              "%lld marked ? (%lld of them right)\n",
              static_cast<long long>(r.ours.mergesAccepted), static_cast<long long>(r.ours.mergesRejected),
              static_cast<long long>(r.ours.seeded), static_cast<long long>(r.ours.pages),
              static_cast<long long>(r.ours.tilesCorrect), static_cast<long long>(r.ours.tilesShown),
              static_cast<long long>(r.ours.tilesNoFit), static_cast<long long>(r.ours.tilesNoFitCorrect));
  if (!r.loop.isNull())
    std::printf("loop: pass 1 %lld actions to coverage %.3f; trained %s; re-clustered into %lld clusters at coverage "
                "%.3f (labels inherited); pass 2 %lld actions to coverage %.3f\n",
                static_cast<long long>(r.loop["pass1"]["actions"].asInt()), r.loop["pass1"]["coverage"].asDouble(),
                r.loop["between"]["model"].asString().c_str(),
                static_cast<long long>(r.loop["clusters_after_reclustering"].asInt()),
                r.loop["coverage_after_reclustering"].asDouble(), static_cast<long long>(r.loop["pass2"]["actions"].asInt()),
                r.loop["pass2"]["coverage"].asDouble());
  std::printf("ratio workbench/paper %.3f (goal <= 0.333), %.1f s\n", r.ratio, r.seconds);
  return 0;
}

int cmdSynthProject(int argc, char** argv) {
  Args args("synth-project", "PROJECT.reef --sequences N --clusters K [--seed S] [--json]",
            "Writes a synthetic project for benchmarks: one fake source, N tracked sequences of 2-4\n"
            "small JPEG patches, a model 'synthetic' with 64-d embeddings, and a current clustering of K\n"
            "clusters over 6 hidden classes. The true class of every sequence goes to\n"
            "PROJECT.reef.labels.csv (for reefsearch simulate).");
  args.positionals("PROJECT.reef", 1, 1, "the new project file");
  declareTable(args, SynthProjectOptions::table());
  args.option("json", "", "print the results as JSON");
  if (!args.parse(argc, argv)) return 0;
  const SynthProjectOptions o = readTable(args, SynthProjectOptions::table());
  checkTable(SynthProjectOptions::table(), o);
  const bool json = args.has("json");
  TerminalProgress progress(json);  // also routes Ctrl-C to cancel
  SynthProjectReport r = generateProject(args.positional()[0], o, progress);
  progress.finish();
  if (json) {
    std::cout << r.toJson().dump(2) << "\n";
    return 0;
  }
  std::printf("%s: %lld sequences, %lld patches (%.1f MB of JPEG, %lld encoded), %lld clusters, %lld classes\n",
              r.path.c_str(), static_cast<long long>(r.sequences), static_cast<long long>(r.patches),
              static_cast<double>(r.imageBytes) / 1e6, static_cast<long long>(r.distinctImages),
              static_cast<long long>(r.clusters), static_cast<long long>(r.classes));
  std::printf("  ground truth: %s\n  %.1f s\n", r.labelsPath.c_str(), r.seconds);
  return 0;
}

}  // namespace reef::cli
