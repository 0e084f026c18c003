// train: triplet fine-tuning of a project's model (core/train).

#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>

#include "app/cli/args.h"
#include "app/cli/options_cli.h"
#include "app/cli/progress.h"
#include "core/project/project.h"
#include "core/project/train_service.h"
#include "core/util/error.h"

namespace reef::cli {

int cmdTrain(int argc, char** argv);

namespace {

// Text as one POSIX shell word: in single quotes, each ' written as '\''.
std::string shellQuoted(const std::string& text) {
  std::string out = "'";
  for (char c : text) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

std::string fewShotLine(const Json& fs) {
  std::string out;
  for (const char* where : {"val_sequences", "folder"}) {
    const Json* w = fs.find(where);
    if (!w) continue;
    for (const char* k : {"1-shot", "5-shot", "10-shot"}) {
      const Json* s = w->find(k);
      if (!s) continue;
      char buf[128];
      const Json* sd = s->find("std");
      std::snprintf(buf, sizeof buf, "%s%s %s %.3f +- %.3f", out.empty() ? "" : ", ", where, k,
                    (*s)["accuracy"].asDouble(), sd ? sd->asDouble() : 0.0);
      out += buf;
    }
  }
  return out.empty() ? std::string("n/a (no labelled validation data)") : out;
}

// The shot counts a side could not score (eval classify refuses them), with the reason: one line
// per side, empty when every count was scored.
std::string fewShotSkipped(const Json& fs) {
  std::string out;
  for (const char* where : {"val_sequences", "folder"}) {
    const Json* w = fs.find(where);
    if (!w) continue;
    for (const char* k : {"1-shot", "5-shot", "10-shot"})
      if (const Json* why = w->find(std::string(k) + "-skipped"); why && why->isString())
        out += std::string("  few-shot not scored: ") + where + " " + k + ": " + why->asString() + "\n";
  }
  return out;
}

}  // namespace

int cmdTrain(int argc, char** argv) {
  Args args("train",
            "PROJECT.reef [--mode weak|clusters|sequences] [--trainable all|last|head] [--epochs N] "
            "[--triplets-per-epoch N] [--from MODEL|--weights FILE] [--seed S] [--reembed] [--json]",
            "Fine-tunes a descriptor model with a triplet loss (cosine distance, margin 0.5, Adam 6e-4,\n"
            "semi-hard negatives in each batch) and stores it as a new model of the project.\n"
            "  weak:      anchor and positive from one of your classes, negative from another\n"
            "  clusters:  the same on the automatic over-clusters (before any merge)\n"
            "  sequences: anchor and positive from one tracked sequence, negative from another\n"
            "Validation: the last sequences of every source (by frame; of imported labels, whole images or\n"
            "groups), never seen in training.\n"
            "A checkpoint is stored in the project after every epoch. Ctrl-C (or a crash) keeps it, and\n"
            "running the same command again resumes the run where it stopped, with the same result as\n"
            "an uninterrupted run; --restart starts it over (a head run begun before centre weighting\n"
            "existed resumes with --centre-sigma 0).\n"
            "Starting point: --from an earlier model, --weights a resnet18 file ('random' = random init),\n"
            "default: the ImageNet file of 'reefsearch weights fetch' when present, else random init;\n"
            "--trainable head trains the classic backend's per-cell head instead: the 48 classic values\n"
            "standardised with the statistics of the run's patches, then a 1x1-convolution MLP (--head-widths,\n"
            "default 128,64) that starts as the identity (--head-init): before any step its output is the\n"
            "standardised descriptor plus small random units (cosine > 0.98 to it). Its patches and windows\n"
            "weight their cells by a Gaussian of the distance from the centre, where the label belongs\n"
            "(--centre-sigma, default 0.375 of the side; 0 = off). Without --trainable: the\n"
            "head for a classic start (and when no ImageNet\n"
            "weights are there), last for a resnet18 one.\n"
            "Before / after figures and the best epoch use eval classify's few-shot rule (mean cosine to\n"
            "N exemplars per class, 1/5/10 shots, mean +- std over --repeats) on the validation side.");
  args.positionals("PROJECT.reef", 1, 1, "the project");
  // Every TrainOptions field from its table (core/util/options.h): flag, help, default, choices.
  declareTable(args, TrainOptions::table());
  args.option("precision", "P", TrainOptions::table().at("precision").help, "auto");  // the library's default is fp32
  args.option("no-augment", "", "train without augmentation (the head's default)");
  args.option("augment", "", "train with augmentation (flips, rotation, blur, colour jitter; resnet18's default)");
  args.option("colour-jitter", "on|off|auto", "colour jitter in the augmentation (auto: off for the classic head, on "
              "for resnet18)", "auto");
  args.option("json", "", "print the result as JSON");
  args.choices("precision", {"auto", "fp32", "bf16"})
      .choices("colour-jitter", {"on", "off", "auto"})
      .excludes("from", "weights")
      .excludes("augment", "no-augment");
  if (!args.parse(argc, argv)) return 0;
  TrainOptions o = readTable(args, TrainOptions::table());
  o.precision = args.get("precision");
  o.augment = args.has("augment") ? 1 : args.has("no-augment") ? 0 : -1;
  {
    const std::string cj = args.get("colour-jitter");
    o.colourJitter = cj == "auto" ? -1 : cj == "on" ? 1 : 0;
  }
  checkTable(TrainOptions::table(), o, {{"precision", "precision"}, {"colour_jitter", "colour-jitter"}});
  auto project = Project::open(args.positional()[0], OpenMode::ReadWrite);
  TrainReport r;
  {
    TerminalProgress progress;
    runRecordedJob(*project, "train", o.toJson(), [&] { r = trainModel(*project, o, progress); });
  }
  if (args.has("json")) {
    std::cout << r.toJson().dump(2) << "\n";
    return 0;
  }
  std::printf("model %s (id %lld) from %s, %s mode, trainable %s, on %s%s\n", r.modelName.c_str(),
              static_cast<long long>(r.modelId), r.startModel.c_str(), o.mode.c_str(), r.trainable.c_str(),
              r.device.c_str(), r.resumed ? (", resumed after epoch " + std::to_string(r.resumedFromEpoch)).c_str() : "");
  std::printf("  epochs %d (best %d%s), %.1f triplets/s, %.1f s per epoch\n", r.epochsRun, r.bestEpoch,
              r.stoppedEarly ? ", stopped early" : "", r.tripletsPerSecond, r.secondsPerEpoch);
  std::printf("  validation triplet accuracy %.3f -> %.3f\n", r.valAccuracyBefore, r.valAccuracyAfter);
  std::printf("  few-shot before: %s\n  few-shot after:  %s\n", fewShotLine(r.fewShotBefore).c_str(),
              fewShotLine(r.fewShotAfter).c_str());
  std::fputs(fewShotSkipped(r.fewShotAfter.isNull() ? r.fewShotBefore : r.fewShotAfter).c_str(), stdout);
  if (const Json* notes = r.data.isObject() ? r.data.find("notes") : nullptr)
    for (const auto& n : notes->items()) std::printf("  note: %s\n", n.asString().c_str());
  if (!r.reembed.isNull())
    std::printf("  re-embedded %lld sequences and re-clustered into %lld clusters\n",
                static_cast<long long>(r.reembed["embed"]["embedded"].asInt()),
                static_cast<long long>(r.reembed["cluster"]["clusters"].asInt()));
  // Searches use the clustering's model unless they name one: say how this one reaches them.
  if (r.reembed.isNull())
    std::printf("  searches keep their model; to search with this one (add --search NAME for another search than "
                "'default'):\n    reefsearch exemplar settings %s --model %s\n",
                shellQuoted(args.positional()[0]).c_str(), shellQuoted(r.modelName).c_str());
  else
    std::printf("  searches that use the clustering's model now search with %s\n", r.modelName.c_str());
  return 0;
}

}  // namespace reef::cli
