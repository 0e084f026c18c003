// eval classify / eval segment: the paper's two tables on any labelled data, for any backend or
// project model (core/eval, descriptors through core/project/eval_service).

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "app/cli/args.h"
#include "app/cli/model_arg.h"
#include "app/cli/options_cli.h"
#include "app/cli/commands.h"
#include "app/cli/progress.h"
#include "core/eval/classify.h"
#include "core/eval/segment.h"
#include "core/project/eval_service.h"
#include "core/util/error.h"

namespace reef::cli {

int cmdEval(int argc, char** argv);

namespace {

const char* kEvalUsage =
    "usage: reefsearch eval classify --patches DIR [options]   few-shot classification table\n"
    "       reefsearch eval segment --images DIR --masks DIR [options]   heatmap segmentation table\n"
    "run 'reefsearch eval classify --help' or 'reefsearch eval segment --help' for the options.\n";

std::vector<std::string> splitList(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string part;
  while (std::getline(in, part, ','))
    if (!part.empty()) out.push_back(part);
  return out;
}

const std::set<std::string> kOwnBackendFields = {"backend", "weights", "random_seed", "precision"};

void declareDescriptorOptions(Args& args) {
  BackendOptions d;
  args.option("backend", "B[,B...]",
              "descriptor backend(s): classic and/or resnet18; several give one table row each per shot count",
              d.backend);
  args.option("weights", "FILE",
              "resnet18 weights (.pth or .safetensors) or 'random'; default: the file 'reefsearch weights fetch' "
              "wrote when present, else random initialisation");
  args.option("init-seed", "S", "resnet18 random-initialisation seed", "0");
  args.option("model", "PROJECT.reef[:NAME]",
              "a model of a project instead of --backend (NAME: a model's name; default: the model of the "
              "current clustering)");
  // --threads, --batch, --mode from BackendOptions' table (--backend takes a list here, and the
  // initialisation seed is --init-seed: --seed is the exemplar draws').
  declareTable(args, BackendOptions::table(), kOwnBackendFields);
  args.option("precision", "P", "resnet18 arithmetic: auto (bf16 where the CPU has it), fp32 or bf16", "auto");
  args.choices("precision", {"auto", "fp32", "bf16"});
  args.option("json", "", "print the results as JSON");
}

std::vector<EvalModelSpec> descriptorSpecs(const Args& args) {
  BackendOptions runtime = readTable(args, BackendOptions::table(), BackendOptions(), kOwnBackendFields);
  runtime.precision = args.get("precision");
  runtime.weights = args.get("weights");
  runtime.randomSeed = static_cast<std::uint64_t>(args.getInt("init-seed"));
  std::vector<EvalModelSpec> specs;
  if (args.has("model")) {
    specs.push_back(descriptorSpec(args, runtime));
    return specs;
  }
  const auto backends = splitList(args.get("backend"));
  if (args.has("weights") && std::find(backends.begin(), backends.end(), "resnet18") == backends.end())
    throw UsageError("--weights applies to the resnet18 backend only");
  for (const auto& b : backends) {
    EvalModelSpec s;
    s.backend = runtime;
    s.backend.backend = b;
    if (b != "resnet18") s.backend.weights.clear();  // --weights belongs to the resnet18 rows
    checkTable(BackendOptions::table(), s.backend,
               {{"weights", "weights"}, {"precision", "precision"}, {"random_seed", "init-seed"}});
    specs.push_back(s);
  }
  if (specs.empty()) throw UsageError("--backend names no backend");
  return specs;
}

std::string pm(const MeanStd& m) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.3f ± %.3f", m.mean, m.std);
  return buf;
}

// Runs `evaluate(backend, progress)` for each descriptor of `specs` under one progress display.
template <typename Result, typename Evaluate>
std::vector<Result> evaluateEach(const std::vector<EvalModelSpec>& specs, bool json, Evaluate evaluate) {
  std::vector<Result> results;
  TerminalProgress progress(json);
  for (const auto& spec : specs) {
    auto backend = openEvalBackend(spec, &progress);
    results.push_back(evaluate(*backend, progress));
  }
  progress.finish();
  return results;
}

// The --json output: one result's object, or an array of them when several descriptors ran.
template <typename Result>
void printJsonResults(const std::vector<Result>& results) {
  Json all = Json::array();
  for (const auto& r : results) all.push(r.toJson());
  std::cout << (all.items().size() == 1 ? all[0] : all).dump(2) << "\n";
}

void printConfusion(const std::vector<std::string>& classes, const std::vector<std::vector<std::int64_t>>& m) {
  std::size_t w = 6;
  for (const auto& c : classes) w = std::max(w, c.size() + 1);
  std::printf("    %-*s", static_cast<int>(w), "true\\pred");
  for (const auto& c : classes) std::printf(" %*s", static_cast<int>(w), c.c_str());
  std::printf("\n");
  for (std::size_t i = 0; i < m.size(); ++i) {
    std::printf("    %-*s", static_cast<int>(w), classes[i].c_str());
    for (auto v : m[i]) std::printf(" %*lld", static_cast<int>(w), static_cast<long long>(v));
    std::printf("\n");
  }
}

int runClassify(int argc, char** argv) {
  Args args("eval classify", "--patches DIR [--shots 1,5,10] [--backend B] [--weights FILE] [--model PROJECT.reef[:NAME]] "
                             "[--repeats R] [--seed S] [--group-by REGEX] [--json]",
            "Few-shot classification, the paper's Table 'Classification evaluation'. DIR is an ImageFolder\n"
            "(DIR/<class>/<image>). Every patch is resized to 128x128 and described once (4x4 cells,\n"
            "flattened, L2-normalised). For every repeat and class N exemplars are drawn at random; every\n"
            "other patch gets the class whose exemplars have the highest mean cosine similarity. A patch is\n"
            "never its own exemplar; with --group-by no patch is classified against an exemplar of its\n"
            "group. Accuracy and weighted (P, R, F1 columns, as the paper) and macro precision, recall and F1\n"
            "are scikit-learn's classification_report, mean ± std (population) over the repeats; the\n"
            "confusion matrix is summed over the repeats. Classes with fewer than N + 1 patches are skipped\n"
            "at that shot count.");
  args.option("patches", "DIR", "the ImageFolder of labelled patches");
  declareTable(args, ClassifyOptions::table());  // --shots, --repeats, --seed
  args.option("group-by", "REGEX",
              "group id from each patch's path relative to DIR (capture group 1, else the whole match), e.g. "
              "'^[^/]+/([^_]+)_' for <class>/<source>_<n>.jpg: queries never share a group with an exemplar");
  declareDescriptorOptions(args);
  args.required("patches");
  if (!args.parse(argc, argv)) return 0;
  if (args.get("patches").empty()) throw UsageError("--patches DIR is empty");
  const ClassifyOptions o = readTable(args, ClassifyOptions::table());
  checkTable(ClassifyOptions::table(), o);
  const auto specs = descriptorSpecs(args);
  const bool json = args.has("json");
  const auto results = evaluateEach<ClassifyResult>(specs, json, [&](DescriptorBackend& backend, TerminalProgress& progress) {
    return evaluateClassification(args.get("patches"), args.get("group-by"), backend, o, progress);
  });
  if (json) {
    printJsonResults(results);
    return 0;
  }
  const ClassifyResult& first = results.front();
  std::printf("classification: %s, %zu classes, %lld patches (128x128), %d repeats, seed %llu\n", first.dataset.c_str(),
              first.classes.size(), static_cast<long long>(first.patches), o.repeats,
              static_cast<unsigned long long>(o.seed));
  std::printf("  classes:");
  for (std::size_t i = 0; i < first.classes.size(); ++i)
    std::printf(" %s %lld%s", first.classes[i].c_str(), static_cast<long long>(first.classCounts[i]),
                i + 1 < first.classes.size() ? "," : "\n");
  std::printf("\n%-28s %5s  %-13s  %-13s  %-13s  %-13s  %7s %7s %8s %7s\n", "model", "shots", "Acc", "P (weighted)",
              "R (weighted)", "F1 (weighted)", "P macro", "R macro", "F1 macro", "queries");
  for (const auto& r : results)
    for (const auto& s : r.results)
      std::printf("%-28s %5d  %-13s  %-13s  %-13s  %-13s  %7.3f %7.3f %8.3f %7lld\n", r.model.c_str(), s.shots,
                  pm(s.accuracy).c_str(), pm(s.weightedPrecision).c_str(), pm(s.weightedRecall).c_str(),
                  pm(s.weightedF1).c_str(), s.macroPrecision.mean, s.macroRecall.mean, s.macroF1.mean,
                  static_cast<long long>(s.queriesPerRepeat));
  for (const auto& r : results) {
    std::printf("\n%s: descriptors %d-D, %.2f s for %lld patches (%.2f ms each)", r.model.c_str(), r.dim,
                r.describeSeconds, static_cast<long long>(r.patches),
                r.patches ? 1000.0 * r.describeSeconds / static_cast<double>(r.patches) : 0.0);
    double cls = 0;
    for (const auto& s : r.results) cls += s.seconds;
    std::printf("; classification %.2f s\n", cls);
    for (const auto& s : r.results) {
      std::printf("  %d shots, confusion summed over %zu repeats (rows true, columns predicted)%s\n", s.shots,
                  s.repeats.size(), s.skippedClasses.empty() ? "" : ":");
      for (const auto& c : s.skippedClasses) std::printf("    skipped: %s (too few patches)\n", c.c_str());
      printConfusion(r.classes, s.confusion);
    }
  }
  return 0;
}

int runSegment(int argc, char** argv) {
  Args args("eval segment", "--images DIR --masks DIR [--palette suim|index|FILE] [--train-images DIR --train-masks DIR] "
                            "[--shots 1,5,10] [--backend B] [--weights FILE] [--model PROJECT.reef[:NAME]] [--json]",
            "Segmentation by heatmaps, the paper's Table 'Segmentation evaluation'. Images and masks pair by\n"
            "file stem. Exemplars are 128x128 windows (on the 32-px cell grid of the 512x512 letterboxed\n"
            "image) of the training images whose mask is >= --purity one class; without --train-images,\n"
            "leave-one-image-out on the evaluation images. Per class one heatmap (sliding cosine, mean of\n"
            "the class's shots, upsampled through the true window centres), each pixel gets the class of the\n"
            "highest heatmap. Mean accuracy, mean IoU and frequency-weighted IoU (the FCN definitions, on the\n"
            "confusion summed over all images), mean ± std over the repeats, plus per-class IoU.\n"
            "Masks: index PNGs (value = class, 255 = ignore), or colours: --palette suim (SUIM's 3-bit code,\n"
            "channels thresholded at 128) or --palette FILE with lines 'NAME R G B' (NAME 'ignore' = ignored).");
  args.option("images", "DIR", "evaluation images");
  args.option("masks", "DIR", "their masks (same file stems)");
  args.option("palette", "suim|index|FILE", "how mask pixels map to classes", "index");
  args.option("train-images", "DIR", "images to draw exemplar windows from (default: leave-one-image-out)");
  args.option("train-masks", "DIR", "their masks");
  declareTable(args, SegmentOptions::table());  // --shots, --repeats, --seed, --size, --purity, --centre
  declareDescriptorOptions(args);
  args.required("images").required("masks").together("train-images", "train-masks");
  if (!args.parse(argc, argv)) return 0;
  SegmentOptions o = readTable(args, SegmentOptions::table());
  checkTable(SegmentOptions::table(), o);
  const auto specs = descriptorSpecs(args);
  const Palette palette = Palette::load(args.get("palette"));
  const SegmentationImages eval = pairImagesAndMasks(args.get("images"), args.get("masks"));
  SegmentationImages train;
  if (args.has("train-images")) train = pairImagesAndMasks(args.get("train-images"), args.get("train-masks"));
  const bool json = args.has("json");
  const auto results = evaluateEach<SegmentResult>(specs, json, [&](DescriptorBackend& backend, TerminalProgress& progress) {
    return evaluateSegmentation(eval, train, palette, backend, o, progress);
  });
  if (json) {
    printJsonResults(results);
    return 0;
  }
  const SegmentResult& first = results.front();
  std::printf("segmentation: %s, %lld images, %s, exemplars from %s, %d repeats, seed %llu\n", first.dataset.c_str(),
              static_cast<long long>(first.images), first.palette.c_str(),
              first.leaveOneOut ? "the other images (leave-one-out)" : "the training images", o.repeats,
              static_cast<unsigned long long>(o.seed));
  std::printf("  candidate windows:");
  for (std::size_t c = 0; c < first.classes.size(); ++c)
    std::printf(" %s %lld%s", first.classes[c].c_str(), static_cast<long long>(first.windowsPerClass[c]),
                c + 1 < first.classes.size() ? "," : "\n");
  std::printf("\n%-28s %5s  %-13s  %-13s  %-13s  %-13s\n", "model", "shots", "Mean Acc", "Mean IoU", "Weighted IoU",
              "Pixel Acc");
  for (const auto& r : results)
    for (const auto& s : r.results)
      std::printf("%-28s %5d  %-13s  %-13s  %-13s  %-13s\n", r.model.c_str(), s.shots, pm(s.meanAccuracy).c_str(),
                  pm(s.meanIoU).c_str(), pm(s.frequencyWeightedIoU).c_str(), pm(s.pixelAccuracy).c_str());
  for (const auto& r : results) {
    std::printf("\n%s: frames described in %.2f s\n  per-class IoU (mean over repeats; - = class absent)\n",
                r.model.c_str(), r.describeSeconds);
    std::printf("    %-6s", "shots");
    for (const auto& c : r.classes) std::printf(" %9s", c.c_str());
    std::printf(" %8s\n", "seconds");
    for (const auto& s : r.results) {
      std::printf("    %-6d", s.shots);
      for (double v : s.classIoU) {
        if (std::isfinite(v)) std::printf(" %9.3f", v);
        else std::printf(" %9s", "-");
      }
      std::printf(" %8.2f\n", s.seconds);
    }
  }
  return 0;
}

}  // namespace

int cmdEval(int argc, char** argv) {
  if (argc < 1) {
    std::fputs(kEvalUsage, stderr);
    return 2;
  }
  const std::string what = argv[0];
  if (what == "--help" || what == "-h") {
    std::fputs(kEvalUsage, stdout);
    return 0;
  }
  if (what == "classify") return runClassify(argc - 1, argv + 1);
  if (what == "segment") return runSegment(argc - 1, argv + 1);
  throw UsageError("unknown evaluation '" + what + "' (classify or segment)");
}

}  // namespace reef::cli
