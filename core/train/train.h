#pragma once
// Triplet fine-tuning (the paper's learning step): the algorithm. The project job around it
// (`reefsearch train`, the GUI's Pipeline > Train: resolving the starting model, reading the data,
// the train_runs / models rows, --reembed) is core/project/train_service.h; this module never
// reaches the project. See core/train/README.md for the method, the defaults and measured figures.
//
// A run: read and split the data (train_data.h), build the network from the starting model
// (triplet_net.h), evaluate it (validation triplet accuracy, few-shot nearest-class-mean accuracy
// on the validation sequences' classes and optionally on a labelled image folder), train epoch by
// epoch with a checkpoint in the TrainStore after each (the project's train_runs row: weights, Adam state, best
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

#include "core/embed/model_blob.h"
#include "core/embed/weights.h"
#include "core/util/json.h"
#include "core/util/options.h"

namespace reef {

class JobContext;
struct TrainData;

// The default centre sigma of a new classic head (measured in core/train/README.md, "Centre weighting").
constexpr double kDefaultCentreSigma = 0.375;

struct TrainOptions {
  std::string mode = "weak";        // weak | clusters | sequences (train_data.h)
  std::string trainable;            // all | last (resnet18) | head (classic); "" = what fits the start
                                    // (core/project/train_service.h resolveTrainable)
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
  // The trunk's arithmetic (resnet18): "fp32", "bf16" (autocast: bf16 convolutions, fp32 master
  // weights, loss and Adam state) or "auto" (bf16 where the CPU has it). withTrainDefaults resolves
  // it; the classic head always trains in fp32. Part of the run's key: a bf16 run resumes as bf16.
  std::string precision = "fp32";
  std::vector<int> headWidths = {128, 64};  // a new classic head's layers (ReLU between)
  // How a new classic head starts: "identity" (its output is the standardised classic descriptor,
  // so epoch 0 is the standardised operator; the spare units small and random), "random" (PyTorch's
  // default initialisation) or "auto" (identity where head_widths can pass 48 channels through,
  // else random). withTrainDefaults resolves auto; a head run stores it, a resnet18 run does not.
  std::string headInit = "auto";
  // A new classic head's centre weighting (core/embed/descriptor.h, centreWeights): the Gaussian's
  // sigma as a fraction of a patch's or window's side; 0 = every cell counts the same (all heads
  // before it). Stored in the head's weights, so searches, embeddings and eval classify with the
  // model use it; a head run with 0 stores no field (its record and key keep their old form). A
  // continued head keeps its own.
  double centreSigma = kDefaultCentreSigma;
  std::string name;                 // the new model's name; "" = "<mode>-<trainable>-run<id>"

  // Each field bound once to its key, help, range and check (core/util/options.h); the CLI, the
  // train dialog and the stored record read it.
  static const OptionTable<TrainOptions>& table();
  void check() const;  // the first bad field, as an OptionError whose message starts with its key
  Json toJson() const;  // the stored record (part of the run key)
  // The options of a stored record (a train_runs row's "options"); fields it lacks keep their
  // defaults, the fields it never stores (threads, name, ...) too.
  // A head record without head_init (written before it existed, or a random start) reads as random.
  static TrainOptions fromJson(const Json& j);
  static TrainOptions fromJson(const Json& j, TrainOptions base);  // the fields j lacks keep base's
  Json headWidthsJson() const;
};

// What a run reports as it goes, for a front end that draws it: JobContext::event("train",
// TrainEvent::toJson()). The text of report() / note() stays what people read (the CLI prints it).
struct TrainEvent {
  enum class Kind {
    Resumed,     // an unfinished run continues: runId, epoch = the last checkpointed epoch
    Batch,       // within an epoch: epoch, epochs, loss so far, the latest validation accuracy
    Checkpoint,  // an epoch ended and was stored: epoch, loss, valTripletAccuracy, valFewShot, bestEpoch
  };
  Kind kind = Kind::Batch;
  std::int64_t runId = 0;
  int epoch = 0, epochs = 0, bestEpoch = 0;
  double loss = -1, valTripletAccuracy = -1, valFewShot = -1;  // -1: not known
  Json toJson() const;
  static TrainEvent fromJson(const Json& j);  // reef::Error naming what is missing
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

// Where the job starts: the model blob (a row of the project, or a backend's own) with its tensors.
struct TrainStart {
  ModelBlob blob;
  std::int64_t modelId = 0;  // a row of the project, 0 when it is not one
  StateDict tensors;         // what the network starts from (parsed from blob, or a random init)
  std::string identity;      // sha256 of the starting weights (part of the run key)
};

// Checks that the start fits `o.trainable` (reef::Error naming --trainable) and fills tensors and
// identity. `o` must have its trainable resolved.
TrainStart prepareStart(ModelBlob blob, std::int64_t modelId, const TrainOptions& o);

// The options with what fits the trainable part filled in (epochs, patience, augmentation, jitter).
TrainOptions withTrainDefaults(TrainOptions o);

// A run's state between epochs, as safetensors bytes.
struct TrainCheckpoint {
  std::int64_t runId = 0;
  int epoch = 0, bestEpoch = 0;
  std::string weights, optimizer, best;
  Json curve = Json::array();
  Json before = Json::object();  // the starting model's figures
};

// Where a run keeps its checkpoints and its result (core/project/train_service.cpp: the project's
// train_runs and models tables, each call one transaction).
class TrainStore {
 public:
  virtual ~TrainStore() = default;
  virtual std::string where() const = 0;  // for messages (the project's path)
  virtual void discardUnfinished(const std::string& key) = 0;
  // The newest unfinished run with this key, if any.
  virtual bool loadUnfinished(const std::string& key, TrainCheckpoint* out) = 0;
  // A new unfinished run (params: options, start, data, before); returns its id.
  virtual std::int64_t begin(const std::string& key, const Json& params, const TrainCheckpoint& first) = 0;
  virtual void checkpoint(const TrainCheckpoint& c) = 0;
  virtual bool modelExists(const std::string& name) = 0;
  // Stores the model and marks the run done, in one transaction; returns the model's id.
  virtual std::int64_t storeModel(std::int64_t runId, const ModelBlob& blob, std::int64_t parentId, const Json& params) = 0;
};

// Runs (or resumes) a training run of `data` from `start` with resolved options (withTrainDefaults,
// trainable set); see the file comment. Cancel (ctx) keeps the last checkpoint and throws
// reef::Cancelled. Progress: ctx.report(triplets done, triplets in all epochs, "epoch E/N: loss L so
// far; val triplet accuracy A after epoch E-1"); ctx.note() after every checkpoint ("epoch E: ...
// checkpoint stored").
// Leaves report.reembed empty (the job's). A start that is not a bare classic backend builds no new
// head, so its run takes the default head widths and start whatever `o` says.
TrainReport runTraining(const TrainOptions& o, const TrainStart& start, const TrainData& data, TrainStore& store,
                        JobContext& ctx);

}  // namespace reef
