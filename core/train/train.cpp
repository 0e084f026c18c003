#include "core/embed/image_input.h"
#include "core/train/train.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <chrono>
#include <cmath>
#include <unordered_map>

#include "core/embed/classic.h"
#include "core/embed/classic_head.h"
#include "core/embed/model_blob.h"
#include "core/eval/classify.h"
#include "core/embed/resnet18.h"
#include "core/embed/sequence_embedding.h"
#include "core/embed/sha256.h"
#include "core/train/fewshot.h"
#include "core/train/train_data.h"
#include "core/train/triplet_net.h"
#include "core/util/error.h"
#include "core/util/options.h"
#include "core/util/job.h"

namespace reef {

// Every field of TrainOptions, bound once (core/util/options.h). The stored order and forms are the
// ones the run key has always been made of (TrainOptions::toJson), so unfinished runs still resume.
const OptionTable<TrainOptions>& TrainOptions::table() {
  using O = TrainOptions;
  static const OptionTable<O> t =
      OptionTable<O>()
          .text("mode", &O::mode, "weak, clusters or sequences", {"weak", "clusters", "sequences"})
          .metavar("M")
          .text("trainable", &O::trainable,
                "all (whole resnet18 trunk), last (layer3 + layer4) or head (classic backend); default: what fits the start",
                {"all", "last", "head"}, true)
          .metavar("T")
          .text("from", &O::from, "start from this model of the project")
          .metavar("MODEL")
          .text("weights", &O::weights, "start from this resnet18 weight file (.pth / .safetensors) or 'random'")
          .metavar("FILE")
          .also([](const O& o) -> std::string {
            if (!o.from.empty() && !o.weights.empty()) return "excludes from: one starting point";
            if (o.trainable == "head" && !o.weights.empty())
              return "is a resnet18 file; it does not go with trainable head (the classic backend's head)";
            return "";
          })
          .uint64("seed", &O::seed, "seed of sampling, augmentation and random init")
          .metavar("S")
          .integer("epochs", &O::epochs, "maximum epochs (0 = what fits: 20 for the head, 10 for resnet18)", 0, 10000)
          .integer("triplets_per_epoch", &O::tripletsPerEpoch, "triplets per epoch", 1, 10000000)
          .integer("batch", &O::batch, "triplets per optimisation step", 2, 1024)
          .real("lr", &O::lr, "Adam learning rate (the paper's 6e-4)", 0, 1, true, true)
          .metavar("LR")
          .real("margin", &O::margin, "triplet margin on the cosine distance (the paper's 0.5)", 0, 2, true, false)
          .metavar("M")
          .real("val_fraction", &O::valFraction,
                "fraction of each source's sequences (the last ones; of imported labels, whole groups) for validation", 0, 1,
                true, true)
          .metavar("F")
          .integer("val_triplets", &O::valTriplets, "fixed validation triplets", 10, 100000)
          .integer("patience", &O::patience,
                   "stop after N epochs without a better validation accuracy (0 = 5 for the head, 3 for resnet18)", 0,
                   kOptionUnbounded)
          .integer("input_size", &O::inputSize, "patch input size in pixels", 32, 512, 32)
          .cliFlag("size")
          // Stored resolved (withTrainDefaults): on or off.
          .custom("augment", "augmentation: 1 on, 0 off, -1 what fits (off for the head, on for resnet18)",
                  [](const O& o) { return Json(o.augment != 0); },
                  [](O& o, const Json& j) { o.augment = j.asBool("augment") ? 1 : 0; },
                  [](const O& o) { return o.augment >= -1 && o.augment <= 1 ? std::string() : "must be -1 (what fits), 0 or 1"; })
          .custom("colour_jitter", "colour jitter in the augmentation: 1 on, 0 off, -1 what fits (off for the head)",
                  [](const O& o) { return Json(o.colourJitter); },
                  [](O& o, const Json& j) { o.colourJitter = static_cast<int>(j.asInt("colour_jitter")); },
                  [](const O& o) {
                    return o.colourJitter >= -1 && o.colourJitter <= 1 ? std::string() : "must be -1 (what fits), 0 or 1";
                  })
          .constant("optimizer", "adam(0.9, 0.999, 1e-8)")
          .constant("distance", "cosine on L2-normalised flattened descriptors")
          .constant("mining", "semi-hard in batch")
          .constant("batchnorm", "eval mode: running statistics frozen, affine trained")
          .intList("head_widths", &O::headWidths, "layer widths of a new classic head (ReLU between)", 1, 4096, 1, 4)
          .metavar("W[,W]")
          .text("head_init", &O::headInit,
                "how a new classic head starts: identity (its output is about the standardised classic descriptor), random "
                "(PyTorch's default) or auto (identity where the widths allow it)",
                {"auto", "identity", "random"})
          .also([](const O& o) {
            return o.headInit == "identity" && !headCanStartAsIdentity(o.headWidths)
                       ? std::string("identity needs head widths that pass the 48 classic channels through "
                                     "(the last at least 48, the others at least 96)")
                       : std::string();
          })
          // A head run with the random start (all head runs before the identity start) stores none:
          // its record and run key keep their old form, so an unfinished one still resumes.
          .storedIf([](const O& o) { return o.trainable == "head" && o.headInit != "random"; })
          .real("centre_sigma", &O::centreSigma,
                "a new classic head's centre weighting: cells of a patch or window count by a Gaussian of their "
                "distance from its centre, sigma as a fraction of its side (0 = every cell the same)",
                0, kMaxCentreSigma, false, false)
          .metavar("S")
          .storedIf([](const O& o) { return o.trainable == "head" && o.centreSigma > 0; })
          .integer("few_shot_repeats", &O::fewShotEpisodes, "few-shot repeats of the before / after evaluation", 1,
                   kOptionUnbounded)
          .cliFlag("repeats")
          .metavar("R")
          .text("select", &O::select,
                "what picks the best epoch: few-shot (validation few-shot accuracy), triplet (validation triplet "
                "accuracy) or auto (few-shot when the validation side has classes)",
                {"auto", "few-shot", "triplet"})
          .constant("selection", "best validation few-shot accuracy (eval classify's rule), else triplet accuracy")
          // Not part of the stored record (nor of the run key).
          .integer("threads", &O::threads, "compute threads (0 = all cores)", 0, 256)
          .notStored()
          .metavar("T")
          .text("precision", &O::precision,
                "resnet18 trunk arithmetic: auto (bf16 autocast where the CPU has bf16 instructions), fp32 or bf16 "
                "(fp32 master weights and Adam state either way; the classic head trains in fp32)",
                {"auto", "fp32", "bf16"})
          .notStored()
          .cliFlag("")  // the CLI's default is auto, the library's fp32: cmd_train declares it
          .text("eval_folder", &O::evalFolder, "also report few-shot accuracy on labelled images DIR/<class>/<image>")
          .notStored()
          .metavar("DIR")
          .integer("eval_per_class", &O::evalPerClass, "at most N images per class of the evaluation folder (0 = all)", 0,
                   kOptionUnbounded)
          .notStored()
          .text("name", &O::name, "name of the new model (default <mode>-<trainable>-run<id>)")
          .notStored()
          .metavar("NAME")
          .flag("restart", &O::restart, "discard an unfinished run with the same options instead of resuming it")
          .notStored()
          .flag("reembed", &O::reembed, "afterwards embed every sequence with the new model and re-cluster")
          .notStored();
  return t;
}

Json TrainEvent::toJson() const {
  const char* k = kind == Kind::Resumed ? "resumed" : kind == Kind::Batch ? "batch" : "checkpoint";
  return Json::object()
      .set("kind", k)
      .set("run_id", runId)
      .set("epoch", epoch)
      .set("epochs", epochs)
      .set("best_epoch", bestEpoch)
      .set("loss", loss)
      .set("val_triplet_accuracy", valTripletAccuracy)
      .set("val_few_shot", valFewShot);
}

TrainEvent TrainEvent::fromJson(const Json& j) {
  TrainEvent e;
  const std::string& k = j["kind"].asString("train event kind");
  REEF_CHECK(k == "resumed" || k == "batch" || k == "checkpoint", "train event: unknown kind '", k, "'");
  e.kind = k == "resumed" ? Kind::Resumed : k == "batch" ? Kind::Batch : Kind::Checkpoint;
  e.runId = j["run_id"].asInt("train event run_id");
  e.epoch = static_cast<int>(j["epoch"].asInt("train event epoch"));
  e.epochs = static_cast<int>(j["epochs"].asInt("train event epochs"));
  e.bestEpoch = static_cast<int>(j["best_epoch"].asInt("train event best_epoch"));
  e.loss = j["loss"].asDouble("train event loss");
  e.valTripletAccuracy = j["val_triplet_accuracy"].asDouble("train event val_triplet_accuracy");
  e.valFewShot = j["val_few_shot"].asDouble("train event val_few_shot");
  return e;
}

void TrainOptions::check() const { table().check(*this); }

Json TrainOptions::toJson() const { return table().toJson(*this); }

TrainOptions TrainOptions::fromJson(const Json& j) { return fromJson(j, TrainOptions{}); }

TrainOptions TrainOptions::fromJson(const Json& j, TrainOptions base) {
  TrainOptions o = table().fromJson(j, std::move(base));
  if (o.trainable == "head" && !j.find("head_init")) o.headInit = "random";  // a record from before it, or random
  if (!j.find("centre_sigma")) o.centreSigma = 0;  // a record from before it, or none
  return o;
}

// bf16 runs say so; fp32 runs keep the keys they had before precision existed.
Json trainOptionsKeyJson(const TrainOptions& o) {
  Json j = o.toJson();
  if (o.precision == "bf16") j.set("precision", "bf16");
  return j;
}

Json TrainOptions::headWidthsJson() const {
  Json w = Json::array();
  for (int v : headWidths) w.push(v);
  return w;
}

Json TrainReport::toJson() const {
  Json j = Json::object()
               .set("run_id", runId)
               .set("model_id", modelId)
               .set("model", modelName)
               .set("parent_id", parentId)
               .set("start_model", startModel)
               .set("trainable", trainable)
               .set("device", device)
               .set("resumed", resumed)
               .set("resumed_from_epoch", resumedFromEpoch)
               .set("epochs_run", epochsRun)
               .set("best_epoch", bestEpoch)
               .set("stopped_early", stoppedEarly)
               .set("val_triplet_accuracy_before", valAccuracyBefore)
               .set("val_triplet_accuracy_after", valAccuracyAfter)
               .set("few_shot_before", fewShotBefore)
               .set("few_shot_after", fewShotAfter)
               .set("curve", curve)
               .set("data", data)
               .set("seconds", seconds)
               .set("train_seconds", trainSeconds)
               .set("triplets_trained", tripletsTrained)
               .set("triplets_per_second", tripletsPerSecond)
               .set("seconds_per_epoch", secondsPerEpoch)
               .set("trainable_parameters", trainableParameters);
  if (!reembed.isNull()) j.set("reembed", reembed);
  return j;
}

namespace {

std::string encodeDict(const StateDict& d) { return serializeSafetensors(d); }
StateDict decodeDict(const std::string& b, const std::string& what) { return parseSafetensors(b, what); }

struct Evaluator {
  const TrainData& data;
  const TrainOptions& opt;
  std::vector<ValTriplet> triplets;
  std::vector<std::int64_t> patches;  // distinct patch ids of the triplets
  std::vector<cv::Mat> folderImages;
  LabelledImages folder;
  std::vector<int> fewShotSeqs;       // val sequences with a class
  PatchSet fewShotSet;                // their classes and groups (paths are labels only)
  PatchSet folderSet;
  SequenceEmbeddingOptions rule = SequenceEmbeddingOptions::parse(kDefaultSequenceRule);

  Evaluator(const TrainData& d, const TrainOptions& o) : data(d), opt(o) {
    triplets = sampleValTriplets(d, o.valTriplets, o.seed);
    std::unordered_map<std::int64_t, int> seen;
    for (const auto& t : triplets)
      for (auto p : {t.anchor, t.positive, t.negative})
        if (seen.emplace(p, 0).second) patches.push_back(p);
    std::map<std::int64_t, int> classIndex;
    std::map<std::pair<std::int64_t, std::int64_t>, int> groupIndex;
    for (int i : d.val)
      if (d.sequences[static_cast<std::size_t>(i)].cls >= 0) classIndex.emplace(d.sequences[static_cast<std::size_t>(i)].cls, 0);
    for (auto& [cls, index] : classIndex) {
      index = static_cast<int>(fewShotSet.classes.size());
      auto it = d.classNames.find(cls);
      fewShotSet.classes.push_back(it != d.classNames.end() ? it->second : std::to_string(cls));
    }
    for (int i : d.val) {
      const auto& s = d.sequences[static_cast<std::size_t>(i)];
      if (s.cls < 0) continue;
      fewShotSeqs.push_back(i);
      fewShotSet.paths.push_back("sequence " + std::to_string(s.id));
      fewShotSet.labels.push_back(classIndex.at(s.cls));
      // An imported patch's group is its import group (source, frame); a tracked sequence is its own.
      const std::pair<std::int64_t, std::int64_t> key = s.imported ? std::make_pair(s.source, s.firstFrame)
                                                                   : std::make_pair(std::int64_t(-1), s.id);
      auto g = groupIndex.emplace(key, static_cast<int>(groupIndex.size())).first;
      fewShotSet.groups.push_back(g->second);
    }
    fewShotSet.groupNames.resize(groupIndex.size());
    if (!o.evalFolder.empty()) {
      folder = listImageFolder(o.evalFolder, o.evalPerClass);
      folderSet.root = o.evalFolder;
      folderSet.classes = folder.classNames;
      for (std::size_t i = 0; i < folder.paths.size(); ++i) {
        folderSet.paths.push_back(folder.paths[i]);
        folderSet.labels.push_back(static_cast<int>(folder.labels[i]));
        folderSet.groups.push_back(static_cast<int>(i));
        folderSet.groupNames.push_back(folder.paths[i]);
      }
      for (const auto& path : folder.paths) {
        folderImages.push_back(resizeForDescriptor(readImageFile(path), cv::Size(o.inputSize, o.inputSize)));
      }
    }
  }

  // Validation triplet accuracy and loss.
  std::pair<double, double> triplet(TripletNet& net) const {
    std::vector<cv::Mat> imgs;
    imgs.reserve(patches.size());
    for (auto p : patches) imgs.push_back(decodeTrainPatch(data, p, opt.inputSize));
    const std::vector<float> e = net.embed(imgs);
    const std::size_t dim = e.size() / patches.size();
    std::unordered_map<std::int64_t, const float*> row;
    for (std::size_t i = 0; i < patches.size(); ++i) row[patches[i]] = e.data() + i * dim;
    auto dist = [&](std::int64_t a, std::int64_t b) {
      double s = 0;
      const float* x = row.at(a);
      const float* y = row.at(b);
      for (std::size_t k = 0; k < dim; ++k) s += double(x[k]) * y[k];
      return 1.0 - s;
    };
    std::int64_t right = 0;
    double loss = 0;
    for (const auto& t : triplets) {
      const double dap = dist(t.anchor, t.positive), dan = dist(t.anchor, t.negative);
      right += dap < dan;
      loss += std::max(0.0, dap - dan + opt.margin);
    }
    const double n = static_cast<double>(triplets.size());
    return {static_cast<double>(right) / n, loss / n};
  }

  // Few-shot classification with exactly the rule and exclusions of `eval classify`
  // (core/eval/classify.h: mean cosine to N random exemplars per class, every other item a query,
  // queries never share a group with an exemplar; mean and std over repeats), on the validation
  // sequences' classes (sequence embeddings as `embed` makes them; an imported sequence's group is
  // its import group, a tracked one is its own) and on the --eval-folder images.
  Json fewShot(TripletNet& net, bool withFolder = true) const {
    Json j = Json::object();
    auto table = [&](const PatchSet& set, const PatchDescriptors& desc) {
      Json r = Json::object();
      for (int shots : {1, 5, 10}) {
        ClassifyOptions co;
        co.shots = {shots};
        co.repeats = opt.fewShotEpisodes;
        co.seed = opt.seed;
        std::vector<int> skipped;
        Split probe = drawSplit(set, shots, co.seed, 0, &skipped);
        if (probe.keptClasses.size() < 2 || probe.queries.empty()) {
          r.set(std::to_string(shots) + "-shot-skipped",
                probe.keptClasses.size() < 2
                    ? "fewer than two classes have " + std::to_string(shots + 1) + " items in two or more groups"
                    : std::string("no item is left outside the exemplars' groups to classify"));
          continue;
        }
        SilentJobContext quiet;
        ShotResult sr;
        try {
          sr = classifyPatches(set, desc, co, quiet).at(0);
        } catch (const Error& e) {
          // E.g. a validation side of few groups (images): at this shot count some repeat's
          // exemplars cover every group, which eval classify refuses as well.
          std::string why = e.what();
          if (why.rfind("classify: ", 0) == 0) why.erase(0, 10);  // eval classify's prefix
          r.set(std::to_string(shots) + "-shot-skipped", why);
          continue;
        }
        r.set(std::to_string(shots) + "-shot", Json::object()
                                                   .set("shots", shots)
                                                   .set("classes", static_cast<std::int64_t>(sr.keptClasses.size()))
                                                   .set("queries", sr.queriesPerRepeat)
                                                   .set("repeats", opt.fewShotEpisodes)
                                                   .set("accuracy", sr.accuracy.mean)
                                                   .set("std", sr.accuracy.std));
      }
      return r;
    };
    if (!fewShotSet.paths.empty()) {
      std::vector<cv::Mat> imgs;
      std::vector<std::vector<int>> rows(fewShotSeqs.size());
      for (std::size_t k = 0; k < fewShotSeqs.size(); ++k) {
        const auto& s = data.sequences[static_cast<std::size_t>(fewShotSeqs[k])];
        for (int c : selectPatches(static_cast<int>(s.patches.size()), s.id, rule)) {
          rows[k].push_back(static_cast<int>(imgs.size()));
          imgs.push_back(decodeTrainPatch(data, s.patches[static_cast<std::size_t>(c)], opt.inputSize));
        }
      }
      const std::vector<float> e = net.embed(imgs);
      const std::size_t dim = e.size() / imgs.size();
      PatchDescriptors desc;
      desc.n = static_cast<int>(fewShotSeqs.size());
      desc.dim = static_cast<int>(dim);
      desc.data.assign(fewShotSeqs.size() * dim, 0.0f);
      for (std::size_t k = 0; k < fewShotSeqs.size(); ++k) {
        std::vector<const float*> ptrs;
        for (int r : rows[k]) ptrs.push_back(e.data() + static_cast<std::size_t>(r) * dim);
        aggregateSequence(ptrs, dim, desc.data.data() + k * dim);
      }
      Json r = table(fewShotSet, desc);
      r.set("items", static_cast<std::int64_t>(fewShotSeqs.size())).set("on", "validation sequences, by class");
      j.set("val_sequences", r);
    }
    if (withFolder && !folderImages.empty()) {
      const std::vector<float> e = net.embed(folderImages);
      PatchDescriptors desc;
      desc.n = static_cast<int>(folderImages.size());
      desc.dim = static_cast<int>(e.size() / folderImages.size());
      desc.data = e;
      Json r = table(folderSet, desc);
      r.set("items", static_cast<std::int64_t>(folderImages.size())).set("on", opt.evalFolder);
      j.set("folder", r);
    }
    return j;
  }

  // The figure that picks the best epoch: validation 5-shot accuracy (10-shot, 1-shot when 5 is
  // not possible) by the classify rule; negative when the validation side has no two classes.
  static double selectionScore(const Json& fewShot) {
    const Json* v = fewShot.find("val_sequences");
    if (!v) return -1;
    for (const char* k : {"5-shot", "10-shot", "1-shot"})
      if (const Json* r = v->find(k)) return (*r)["accuracy"].asDouble();
    return -1;
  }
};

std::string runKey(const TrainOptions& o, const TrainStart& s, const TrainData& d) {
  Json k = trainOptionsKeyJson(o);
  // What does not change the result stays out of the key (threads, reembed, evaluation folder, name).
  k.set("start", s.identity).set("start_backend", s.blob.backend).set("data", d.summary());
  return sha256Hex(k.dump());
}

std::vector<cv::Mat> batchImages(const TrainData& d, const TrainOptions& o, const std::vector<TrainPair>& pairs,
                                 std::size_t begin, std::size_t end, int epoch, std::vector<std::int64_t>* labels) {
  std::vector<cv::Mat> imgs;
  labels->clear();
  for (std::size_t i = begin; i < end; ++i) {
    for (int k = 0; k < 2; ++k) {
      cv::Mat img = decodeTrainPatch(d, k == 0 ? pairs[i].anchor : pairs[i].positive, o.inputSize);
      if (o.augment > 0) {
        std::mt19937_64 rng = derivedRng(o.seed, 4, static_cast<std::uint64_t>(epoch), i * 2 + static_cast<std::size_t>(k));
        img = augmentPatch(img, rng, o.colourJitter != 0);
      }
      imgs.push_back(img);
      labels->push_back(pairs[i].group);
    }
  }
  // Random (sand / water) patches as negatives only, a quarter of the pairs.
  if (!d.trainNegatives.empty()) {
    std::mt19937_64 rng = derivedRng(o.seed, 5, static_cast<std::uint64_t>(epoch), begin);
    const std::size_t n = std::max<std::size_t>(1, (end - begin) / 4);
    for (std::size_t j = 0; j < n; ++j) {
      const auto& s = d.sequences[static_cast<std::size_t>(d.trainNegatives[uniformIndex(rng, d.trainNegatives.size())])];
      cv::Mat img = decodeTrainPatch(d, s.patches[uniformIndex(rng, s.patches.size())], o.inputSize);
      if (o.augment > 0) img = augmentPatch(img, rng, o.colourJitter != 0);
      imgs.push_back(img);
      labels->push_back(-1 - s.id);
    }
  }
  return imgs;
}

}  // namespace

TrainStart prepareStart(ModelBlob blob, std::int64_t modelId, const TrainOptions& o) {
  TrainStart s;
  s.blob = std::move(blob);
  s.modelId = modelId;
  if (o.trainable == "head" && s.blob.backend != "classic")
    throw OptionError::relation({"", "trainable", " head trains a classic model's head; the starting model '" + s.blob.name +
                                                      "' is " + s.blob.backend + " (use ", "trainable", " last or all)"});
  if (o.trainable != "head" && s.blob.backend != "resnet18")
    throw OptionError::relation({"", "trainable", " " + o.trainable + " trains a resnet18 trunk; the starting model '" +
                                                      s.blob.name + "' is " + s.blob.backend + " (use ", "trainable",
                                 " head for classic)"});
  if (s.blob.backend == "resnet18") {
    if (s.blob.weights.empty()) {
      const Json* seed = s.blob.params.find("random_seed");
      s.tensors = resnet18RandomInit(seed ? static_cast<std::uint64_t>(seed->asInt("random_seed")) : 0);
    } else {
      s.tensors = parseSafetensors(s.blob.weights, "model '" + s.blob.name + "'");
    }
    s.identity = resnet18WeightsSha256(s.tensors);
  } else {
    if (!s.blob.weights.empty()) s.tensors = parseSafetensors(s.blob.weights, "model '" + s.blob.name + "'");
    s.identity = s.blob.weights.empty() ? std::string("classic-identity") : sha256Hex(s.blob.weights);
  }
  return s;
}

namespace {

// What head_init "auto" means for these widths: the identity where they allow it.
std::string resolvedHeadInit(const std::vector<int>& widths) {
  return headCanStartAsIdentity(widths) ? "identity" : "random";
}

}  // namespace

TrainOptions withTrainDefaults(TrainOptions o) {
  REEF_CHECK(!o.trainable.empty(), "training: the trainable part must be resolved first");
  const bool head = o.trainable == "head";
  if (o.colourJitter < 0) o.colourJitter = head ? 0 : 1;
  if (o.augment < 0) o.augment = head ? 0 : 1;
  if (o.epochs == 0) o.epochs = head ? 20 : 10;
  if (o.patience == 0) o.patience = head ? 5 : 3;
  o.precision = head ? "fp32" : precisionName(resolvePrecision(o.precision));
  if (o.headInit == "auto") o.headInit = resolvedHeadInit(o.headWidths);
  return o;
}

TrainReport runTraining(const TrainOptions& given, const TrainStart& start, const TrainData& data, TrainStore& store,
                        JobContext& ctx) {
  given.check();
  // Only a classic start without a head builds a new one: for any other start (a trained head, a
  // ResNet18 trunk) the new head's widths and start take no part in the run, its key or its record,
  // whatever was asked (so they cannot keep an unfinished run from resuming).
  const bool newHead = start.blob.backend == "classic" && start.tensors.empty();
  TrainOptions o = given;
  if (!newHead) {
    const TrainOptions d;
    o.headWidths = d.headWidths;
    if (o.headInit != "auto") o.headInit = resolvedHeadInit(d.headWidths);  // as withTrainDefaults resolves it
    // A continued head keeps its own centre weighting (its tensors'), and the record says which.
    const WeightTensor* cs = start.blob.backend == "classic" ? start.tensors.find("centre_sigma") : nullptr;
    o.centreSigma = cs && !cs->data.empty() ? cs->data[0] : 0.0;
  }
  REEF_CHECK(!o.trainable.empty() && o.epochs > 0 && o.patience > 0 && o.augment >= 0 && o.colourJitter >= 0,
             "training: options must be resolved (withTrainDefaults) first");
  const auto t0 = std::chrono::steady_clock::now();
  Evaluator eval(data, o);
  const std::string key = runKey(o, start, data);
  // A run begun with those unused fields in its key (before they were set aside, or a record that
  // reads back without head_init) still resumes under the key of the options as given.
  const std::string givenKey = newHead ? key : runKey(given, start, data);

  TripletNetOptions no;
  no.backend = start.blob.backend;
  no.trainable = o.trainable;
  no.start = start.tensors;
  no.lr = o.lr;
  no.margin = o.margin;
  no.threads = o.threads;
  no.precision = start.blob.backend == "resnet18" ? resolvePrecision(o.precision) : Precision::FP32;
  if (newHead) {
    inputStatistics(data, o.inputSize, o.threads, &no.inputMean, &no.inputInvStd);
    no.headWidths = o.headWidths;
    no.identityStart = o.headInit == "identity";
    no.initSeed = o.seed;
    no.centreSigma = o.centreSigma;
  }
  auto net = createTripletNet(no);

  TrainReport r;
  r.startModel = start.blob.name;
  r.trainable = o.trainable;
  r.parentId = start.modelId;
  r.device = net->device();
  r.trainableParameters = net->trainableParameters();
  r.data = data.summary();

  if (o.restart) {
    store.discardUnfinished(key);
    if (givenKey != key) store.discardUnfinished(givenKey);
  }
  int epoch = 0, bestEpoch = 0;
  // A typed progress event (TrainEvent) for a front end; sent before the matching text line.
  auto sendEvent = [&](TrainEvent::Kind kind, int at, double loss = -1, double acc = -1, double fewShot = -1) {
    TrainEvent ev;
    ev.kind = kind;
    ev.runId = r.runId;
    ev.epoch = at;
    ev.epochs = o.epochs;
    ev.bestEpoch = bestEpoch;
    ev.loss = loss;
    ev.valTripletAccuracy = acc;
    ev.valFewShot = fewShot;
    ctx.event("train", ev.toJson());
  };
  Json curve = Json::array();
  Json before = Json::object();
  StateDict best;
  TrainCheckpoint saved;
  if (store.loadUnfinished(key, &saved) || (givenKey != key && store.loadUnfinished(givenKey, &saved))) {
    r.runId = saved.runId;
    epoch = saved.epoch;
    bestEpoch = saved.bestEpoch;
    curve = saved.curve;
    const std::string what = "training run " + std::to_string(r.runId) + " checkpoint";
    net->load(decodeDict(saved.weights, what + " weights"), decodeDict(saved.optimizer, what + " optimizer state"));
    best = decodeDict(saved.best, what + " best weights");
    before = saved.before;
    r.resumed = true;
    r.resumedFromEpoch = epoch;
    // The event first, then the text: a front end has drawn it by the time the line arrives.
    sendEvent(TrainEvent::Kind::Resumed, epoch);
    ctx.note("resuming training run " + std::to_string(r.runId) + " after epoch " + std::to_string(epoch));
  }
  if (!r.resumed) {
    ctx.report(0, 0, "evaluating the starting model " + start.blob.name);
    const auto [acc, loss] = eval.triplet(*net);
    const Json fs = eval.fewShot(*net);
    before = Json::object().set("val_triplet_accuracy", acc).set("val_loss", loss).set("few_shot", fs);
    curve.push(Json::object()
                   .set("epoch", 0)
                   .set("val_triplet_accuracy", acc)
                   .set("val_loss", loss)
                   .set("val_few_shot", Evaluator::selectionScore(fs)));
    best = net->weights();
    Json params = Json::object()
                      .set("options", o.toJson().set("precision", o.precision))
                      .set("start", Json::object().set("name", start.blob.name).set("model_id", start.modelId).set("sha256", start.identity))
                      .set("data", data.summary())
                      .set("before", before);
    TrainCheckpoint first;
    first.weights = encodeDict(best);
    first.optimizer = encodeDict(net->optimizerState());
    first.best = first.weights;
    first.curve = curve;
    first.before = before;
    r.runId = store.begin(key, params, first);
  }
  r.valAccuracyBefore = before["val_triplet_accuracy"].asDouble();
  r.fewShotBefore = before["few_shot"];
  auto lastAcc = [&] {
    return curve.items().back()["val_triplet_accuracy"].asDouble();
  };
  auto bestOf = [&](const char* field) {
    for (const auto& c : curve.items())
      if (c["epoch"].asInt() == bestEpoch) {
        const Json* v = c.find(field);
        return v ? v->asDouble() : -1.0;
      }
    return -1.0;
  };
  auto bestAcc = [&] { return bestOf("val_triplet_accuracy"); };

  const std::int64_t total = static_cast<std::int64_t>(o.epochs) * o.tripletsPerEpoch;
  const auto tTrain = std::chrono::steady_clock::now();
  for (int e = epoch + 1; e <= o.epochs && (e - 1) - bestEpoch < o.patience; ++e) {
    const auto te = std::chrono::steady_clock::now();
    const std::vector<TrainPair> pairs = sampleEpochPairs(data, o.tripletsPerEpoch, o.seed, e);
    double lossSum = 0;
    std::int64_t steps = 0, semi = 0;
    std::vector<std::int64_t> labels;
    for (std::size_t b = 0; b < pairs.size(); b += static_cast<std::size_t>(o.batch)) {
      ctx.checkCancelled();
      const std::size_t end = std::min(pairs.size(), b + static_cast<std::size_t>(o.batch));
      if (end - b < 2 && data.trainNegatives.empty() && b > 0) break;  // a lone pair has no negative
      std::vector<cv::Mat> imgs = batchImages(data, o, pairs, b, end, e, &labels);
      TripletStepStats st = net->step(imgs, labels, static_cast<int>(end - b));
      lossSum += st.loss;
      semi += st.semiHard;
      ++steps;
      r.tripletsTrained += st.triplets;
      const std::int64_t done = static_cast<std::int64_t>(e - 1) * o.tripletsPerEpoch + static_cast<std::int64_t>(end);
      char text[160];
      // The loss is this epoch's so far; the validation figure is the last epoch's (the start's in epoch 1).
      std::snprintf(text, sizeof text, "epoch %d/%d: loss %.4f so far; val triplet accuracy %.3f after epoch %d", e,
                    o.epochs, lossSum / static_cast<double>(steps), lastAcc(), e - 1);
      sendEvent(TrainEvent::Kind::Batch, e, lossSum / static_cast<double>(steps), lastAcc());
      ctx.report(done, total, text);
    }
    const double epochSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - te).count();
    ctx.checkCancelled();
    const auto [acc, vloss] = eval.triplet(*net);
    const double score = o.select == "triplet" ? -1.0 : Evaluator::selectionScore(eval.fewShot(*net, false));
    if (o.select == "few-shot" && score < 0)
      throw OptionError::relation({"", "select", " few-shot: the validation side has no two classes to classify; use ",
                                   "select", " triplet"});
    const double prevBest = bestAcc(), prevBestLoss = bestOf("val_loss"), prevBestScore = bestOf("val_few_shot");
    curve.push(Json::object()
                   .set("epoch", e)
                   .set("loss", steps ? lossSum / static_cast<double>(steps) : 0.0)
                   .set("semi_hard_fraction",
                        steps ? static_cast<double>(semi) / static_cast<double>(pairs.size()) : 0.0)
                   .set("val_triplet_accuracy", acc)
                   .set("val_loss", vloss)
                   .set("val_few_shot", score)
                   .set("seconds", epochSeconds));
    // Better: a higher validation few-shot accuracy (what the operator is for) when the validation
    // side has classes; else a higher validation triplet accuracy, or the same with a lower
    // validation loss (the accuracy saturates on easy validation sets, e.g. sequences mode).
    const bool better = score >= 0 ? score > prevBestScore || (score == prevBestScore && acc > prevBest)
                                   : acc > prevBest || (acc == prevBest && vloss < prevBestLoss);
    if (better) {
      bestEpoch = e;
      best = net->weights();
    }
    {
      TrainCheckpoint c;
      c.runId = r.runId;
      c.epoch = e;
      c.bestEpoch = bestEpoch;
      c.weights = encodeDict(net->weights());
      c.optimizer = encodeDict(net->optimizerState());
      c.best = encodeDict(best);
      c.curve = curve;
      c.before = before;
      store.checkpoint(c);
    }
    char text[240];
    if (score >= 0)
      std::snprintf(text, sizeof text,
                    "epoch %d: loss %.4f, val triplet accuracy %.3f, val few-shot %.3f (best %.3f at epoch %d); checkpoint "
                    "stored",
                    e, steps ? lossSum / static_cast<double>(steps) : 0.0, acc, score, bestOf("val_few_shot"), bestEpoch);
    else
      std::snprintf(text, sizeof text, "epoch %d: loss %.4f, val triplet accuracy %.3f (best %.3f at epoch %d); checkpoint stored",
                    e, steps ? lossSum / static_cast<double>(steps) : 0.0, acc, bestAcc(), bestEpoch);
    sendEvent(TrainEvent::Kind::Checkpoint, e, steps ? lossSum / static_cast<double>(steps) : 0.0, acc, score);
    ctx.note(text);
    epoch = e;
  }
  r.trainSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - tTrain).count();
  r.epochsRun = epoch;
  r.bestEpoch = bestEpoch;
  r.stoppedEarly = epoch < o.epochs;
  r.curve = curve;
  double epochSum = 0;
  int epochCount = 0;
  for (const auto& c : curve.items())
    if (const Json* s = c.find("seconds")) {
      epochSum += s->asDouble();
      ++epochCount;
    }
  r.secondsPerEpoch = epochCount ? epochSum / epochCount : 0.0;
  r.tripletsPerSecond = r.trainSeconds > 0 ? static_cast<double>(r.tripletsTrained) / r.trainSeconds : 0.0;

  // The best epoch becomes the model.
  net->loadWeights(best);
  ctx.report(total, total, "evaluating the trained model");
  r.valAccuracyAfter = bestAcc();
  r.fewShotAfter = eval.fewShot(*net);

  std::string name = o.name;
  if (name.empty()) name = o.mode + "-" + o.trainable + "-run" + std::to_string(r.runId);
  if (store.modelExists(name))
    throw OptionError::relation({store.where() + ": a model named '" + name + "' exists already; choose another ", "name"});
  ModelBlob blob;
  blob.name = name;
  blob.backend = start.blob.backend;
  if (blob.backend == "resnet18") {
    blob = blobFromResNet18Weights(name, best, Json::object());
  } else {
    blob.weights = serializeSafetensors(parseClassicHead(best, "the trained classic head").toStateDict());
  }
  BackendOptions rt;
  rt.threads = o.threads;
  const Json backendParams = createBackendFromBlob(blob, rt)->params();
  const std::string sha = backendParams["weights_sha256"].asString();
  const int grid = o.inputSize / kCellSize;
  const int channels = net->dim(o.inputSize) / (grid * grid);
  Json params = backendParams;
  params.set("key", blob.backend + ":" + sha)
      .set("purpose", "triplet fine-tuned descriptors")
      .set("input_size", o.inputSize)
      .set("descriptor_shape", Json::array().push(channels).push(grid).push(grid))
      .set("embedding_dim", static_cast<std::int64_t>(net->dim(o.inputSize)))
      .set("flatten", "CHW")
      .set("sequence_rule", SequenceEmbeddingOptions::parse(kDefaultSequenceRule).name())
      .set("sequence_normalisation", "each patch descriptor flattened and L2-normalised; mean; L2-normalised")
      .set("training", Json::object()
                           .set("run_id", r.runId)
                           .set("options", o.toJson().set("precision", o.precision))
                           .set("start", Json::object().set("name", start.blob.name).set("model_id", start.modelId))
                           .set("data", data.summary())
                           .set("best_epoch", bestEpoch)
                           .set("stopped_early", r.stoppedEarly)
                           .set("curve", curve)
                           .set("before", before)
                           .set("after", Json::object()
                                             .set("val_triplet_accuracy", r.valAccuracyAfter)
                                             .set("few_shot", r.fewShotAfter)));
  r.modelId = store.storeModel(r.runId, blob, start.modelId, params);
  r.modelName = name;
  ctx.note("stored model '" + name + "' (id " + std::to_string(r.modelId) + ")");

  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace reef
