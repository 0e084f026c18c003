// train: triplet fine-tuning of a project's model (core/train).

#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>

#include "app/cli/args.h"
#include "app/cli/progress.h"
#include "core/project/project.h"
#include "core/project/train_service.h"
#include "core/util/error.h"

namespace reef::cli {

int cmdTrain(int argc, char** argv);

namespace {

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

}  // namespace

int cmdTrain(int argc, char** argv) {
  TrainOptions d;
  Args args("train",
            "PROJECT.reef [--mode weak|clusters|sequences] [--trainable all|last|head] [--epochs N] "
            "[--triplets-per-epoch N] [--from MODEL|--weights FILE] [--seed S] [--reembed] [--json]",
            "Fine-tunes a descriptor model with a triplet loss (cosine distance, margin 0.5, Adam 6e-4,\n"
            "semi-hard negatives in each batch) and stores it as a new model of the project.\n"
            "  weak:      anchor and positive from one of your classes, negative from another\n"
            "  clusters:  the same on the automatic over-clusters (before any merge)\n"
            "  sequences: anchor and positive from one tracked sequence, negative from another\n"
            "Validation: the last sequences of every source (by frame), never seen in training.\n"
            "A checkpoint is stored in the project after every epoch. Ctrl-C (or a crash) keeps it, and\n"
            "running the same command again resumes the run where it stopped, with the same result as\n"
            "an uninterrupted run; --restart starts it over.\n"
            "Starting point: --from an earlier model, --weights a resnet18 file ('random' = random init),\n"
            "default: the ImageNet file of 'reefsearch weights fetch' when present, else random init;\n"
            "--trainable head trains the classic backend's per-cell head instead: the 48 classic values\n"
            "standardised with the training patches' statistics, then a 1x1-convolution MLP (--head-widths,\n"
            "default 128,64). Without --trainable: the head for a classic start (and when no ImageNet\n"
            "weights are there), last for a resnet18 one.\n"
            "Before / after figures and the best epoch use eval classify's few-shot rule (mean cosine to\n"
            "N exemplars per class, 1/5/10 shots, mean +- std over --repeats) on the validation side.");
  args.positionals("PROJECT.reef", 1, 1, "the project");
  args.option("mode", "M", "weak, clusters or sequences", d.mode);
  args.option("trainable", "T", "all (whole resnet18 trunk), last (layer3 + layer4) or head (classic backend); "
              "default: what fits the start");
  args.intList("head-widths", "W[,W]", "layer widths of a new classic head (ReLU between)", "128,64", 1, 4096);
  args.option("select", "S", "what picks the best epoch: few-shot (validation few-shot accuracy), triplet "
              "(validation triplet accuracy) or auto (few-shot when the validation side has classes)", "auto");
  args.option("repeats", "R", "few-shot repeats of the before / after evaluation", std::to_string(d.fewShotEpisodes));
  args.option("epochs", "N", "maximum epochs (0 = what fits: 20 for the head, 10 for resnet18)", std::to_string(d.epochs));
  args.option("triplets-per-epoch", "N", "triplets per epoch", std::to_string(d.tripletsPerEpoch));
  args.option("batch", "N", "triplets per optimisation step", std::to_string(d.batch));
  args.option("from", "MODEL", "start from this model of the project");
  args.option("weights", "FILE", "start from this resnet18 weight file (.pth / .safetensors) or 'random'");
  args.option("seed", "S", "seed of sampling, augmentation and random init", "0");
  args.option("lr", "LR", "Adam learning rate (the paper's 6e-4)", "0.0006");
  args.option("margin", "M", "triplet margin on the cosine distance (the paper's 0.5)", "0.5");
  args.option("patience", "N", "stop after N epochs without a better validation accuracy (0 = 5 for the head, 3 for "
              "resnet18)", std::to_string(d.patience));
  args.option("val-fraction", "F", "fraction of each source's sequences (the last ones) for validation", "0.2");
  args.option("val-triplets", "N", "fixed validation triplets", std::to_string(d.valTriplets));
  args.option("size", "N", "patch input size in pixels", std::to_string(d.inputSize));
  args.option("threads", "T", "compute threads (0 = all cores)", "0");
  args.option("precision", "P",
              "resnet18 trunk arithmetic: auto (bf16 autocast where the CPU has bf16 instructions), fp32 or bf16 "
              "(fp32 master weights and Adam state either way; the classic head trains in fp32)",
              "auto");
  args.option("eval-folder", "DIR", "also report few-shot accuracy on labelled images DIR/<class>/<image>");
  args.option("eval-per-class", "N", "at most N images per class of --eval-folder (0 = all)", "0");
  args.option("name", "NAME", "name of the new model (default <mode>-<trainable>-run<id>)");
  args.option("no-augment", "", "train without augmentation (the head's default)");
  args.option("augment", "", "train with augmentation (flips, rotation, blur, colour jitter; resnet18's default)");
  args.option("colour-jitter", "on|off|auto", "colour jitter in the augmentation (auto: off for the classic head, on "
              "for resnet18)", "auto");
  args.option("restart", "", "discard an unfinished run with the same options instead of resuming it");
  args.option("reembed", "", "afterwards embed every sequence with the new model and re-cluster");
  args.option("json", "", "print the result as JSON");
  args.choices("mode", {"weak", "clusters", "sequences"})
      .choices("trainable", {"all", "last", "head"})
      .choices("select", {"few-shot", "triplet", "auto"})
      .choices("precision", {"auto", "fp32", "bf16"})
      .choices("colour-jitter", {"on", "off", "auto"})
      .excludes("from", "weights")
      .excludes("augment", "no-augment");
  if (!args.parse(argc, argv)) return 0;
  TrainOptions o;
  o.mode = args.get("mode");
  o.trainable = args.get("trainable");
  o.fewShotEpisodes = static_cast<int>(args.getInt("repeats"));
  o.select = args.get("select");
  o.headWidths = args.getInts("head-widths");
  o.epochs = static_cast<int>(args.getInt("epochs"));
  o.tripletsPerEpoch = static_cast<int>(args.getInt("triplets-per-epoch"));
  o.batch = static_cast<int>(args.getInt("batch"));
  o.from = args.get("from");
  o.weights = args.get("weights");
  o.seed = static_cast<std::uint64_t>(args.getInt("seed"));
  o.patience = static_cast<int>(args.getInt("patience"));
  o.lr = args.getDouble("lr");
  o.margin = args.getDouble("margin");
  o.valFraction = args.getDouble("val-fraction");
  o.valTriplets = static_cast<int>(args.getInt("val-triplets"));
  o.inputSize = static_cast<int>(args.getInt("size"));
  o.threads = static_cast<int>(args.getInt("threads"));
  o.precision = args.get("precision");
  o.evalFolder = args.get("eval-folder");
  o.evalPerClass = static_cast<int>(args.getInt("eval-per-class"));
  o.name = args.get("name");
  o.augment = args.has("augment") ? 1 : args.has("no-augment") ? 0 : -1;
  {
    const std::string cj = args.get("colour-jitter");
    o.colourJitter = cj == "auto" ? -1 : cj == "on" ? 1 : 0;
  }
  o.restart = args.has("restart");
  o.reembed = args.has("reembed");
  try {
    o.check();
  } catch (const Error& e) {
    throw UsageError(e.what());
  }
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
  if (const Json* notes = r.data.isObject() ? r.data.find("notes") : nullptr)
    for (const auto& n : notes->items()) std::printf("  note: %s\n", n.asString().c_str());
  if (!r.reembed.isNull())
    std::printf("  re-embedded %lld sequences and re-clustered into %lld clusters\n",
                static_cast<long long>(r.reembed["embed"]["embedded"].asInt()),
                static_cast<long long>(r.reembed["cluster"]["clusters"].asInt()));
  return 0;
}

}  // namespace reef::cli
