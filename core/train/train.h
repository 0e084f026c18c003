#pragma once
// Triplet fine-tuning (the paper's learning step), as a project job: `reefsearch train`, the GUI's
// Pipeline > Train. See core/train/README.md for the method, the defaults and measured figures.
//
// A run: read and split the data (train_data.h), build the network from the starting model
// (triplet_net.h), evaluate it (validation triplet accuracy, few-shot nearest-class-mean accuracy
// on the validation sequences' classes and optionally on a labelled image folder), train epoch by
// epoch with a checkpoint in the project after each (train_runs row: weights, Adam state, best
// weights, curve), stop early when validation accuracy has not improved for `patience` epochs, and
// store the best epoch's weights as a new models row (parent_id = the starting model when it is a
// row of the project; params: mode, data, hyperparameters, curve, before/after figures).
//
// Resume: a run is identified by its options, its starting weights and its data; a later call with
// the same ones continues an unfinished run from its last checkpoint (after a cancel, a crash or a
// kill), and gives the same model as an uninterrupted run (same seed => same batches, same
// augmentation, same Adam state). `restart` discards the unfinished run instead.

#include <cstdint>
#include <string>
#include <vector>

#include "core/util/json.h"

namespace reef {

class JobContext;
class Project;

struct TrainOptions {
  std::string mode = "weak";        // weak | clusters | sequences (train_data.h)
  std::string trainable;            // all | last (resnet18) | head (classic); "" = what fits the start
                                    // (train.cpp resolveTrainable)
  std::string from;                 // an earlier model of the project to start from (name)
  std::string weights;              // or a resnet18 weight file ("random" = random init); "" = default
  std::uint64_t seed = 0;           // sampling, augmentation, random init, few-shot episodes
  int epochs = 0;                   // 0 = what fits: 20 for the classic head, 10 for resnet18
  int tripletsPerEpoch = 2000;
  int batch = 16;                   // triplets (anchor/positive pairs) per step
  double lr = 6e-4;                 // Adam, as the paper
  double margin = 0.5;              // cosine-distance margin, as the paper
  double valFraction = 0.2;         // of each source's sequences (the last ones)
  int valTriplets = 300;            // fixed validation triplets
  int patience = 0;                 // early stopping (epochs without a better val accuracy); 0 = 5 for
                                    // the head, 3 for resnet18
  int inputSize = 128;              // patch size fed to the network
  int threads = 0;                  // 0 = all cores
  // Augmentation: 1 on, 0 off, -1 = what fits (off for the classic head: its descriptor is colour
  // and texture statistics that flips, rotation and jitter hardly change or blur; measured in
  // core/train/README.md; on for resnet18).
  int augment = -1;
  // Colour jitter in the augmentation: 1 on, 0 off, -1 = what fits (off for the head, on for resnet18).
  int colourJitter = -1;
  bool restart = false;             // discard an unfinished run with the same options
  bool reembed = false;             // afterwards: embed every sequence with the model and re-cluster
  std::string evalFolder;           // optional DIR/<class>/<image> for few-shot before / after
  int evalPerClass = 0;             // at most this many images per class of evalFolder (0 = all)
  int fewShotEpisodes = 10;         // repeats of the few-shot classification (as eval classify)
  // What picks the best epoch: "few-shot" (validation few-shot accuracy by eval classify's rule),
  // "triplet" (validation triplet accuracy), "auto" = few-shot when the validation side has classes.
  std::string select = "auto";
  std::vector<int> headWidths = {128, 64};  // a new classic head's layers (ReLU between)
  std::string name;                 // the new model's name; "" = "<mode>-<trainable>-run<id>"

  void check() const;  // reef::Error naming the bad field
  Json toJson() const;
  Json headWidthsJson() const;
};

struct TrainReport {
  std::int64_t runId = 0, modelId = 0, parentId = 0;
  std::string modelName, startModel, device, trainable;
  bool resumed = false;
  int resumedFromEpoch = 0;
  int epochsRun = 0, bestEpoch = 0;
  bool stoppedEarly = false;
  double valAccuracyBefore = 0, valAccuracyAfter = 0;
  Json fewShotBefore = Json::object(), fewShotAfter = Json::object();
  Json curve = Json::array();
  Json data = Json::object();
  double seconds = 0, trainSeconds = 0, tripletsPerSecond = 0, secondsPerEpoch = 0;
  std::int64_t tripletsTrained = 0, trainableParameters = 0;
  Json reembed;  // embed + cluster reports when options.reembed
  Json toJson() const;
};

// Runs (or resumes) a training run; see the file comment. Bad input (training.h's list) is refused
// with reef::Error before any work; cancel (ctx) keeps the last checkpoint and throws reef::Cancelled.
// Progress: ctx.report(triplets done, triplets in all epochs, "epoch E/N: loss L, val triplet
// accuracy A"); ctx.note() after every checkpoint ("epoch E: ... checkpoint stored").
TrainReport trainModel(Project& project, const TrainOptions& options, JobContext& ctx);

}  // namespace reef
