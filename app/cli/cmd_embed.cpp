// describe, embed and weights: descriptors of images, sequence embeddings of a project, and the
// ResNet18 weight file.

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "app/cli/args.h"
#include "app/cli/model_arg.h"
#include "app/cli/options_cli.h"
#include "app/cli/progress.h"
#include "core/embed/image_input.h"
#include "core/embed/descriptor.h"
#include "core/embed/fetch.h"
#include "core/embed/resnet18.h"
#include "core/embed/sequence_embedding.h"
#include "core/embed/weights.h"
#include "core/project/embed_service.h"
#include "core/project/project.h"
#include "core/util/error.h"
#include "core/util/npy.h"

namespace reef::cli {

int cmdDescribe(int argc, char** argv);
int cmdEmbed(int argc, char** argv);
int cmdWeights(int argc, char** argv);

namespace {

// BackendOptions' table, plus --weights (its help says where the fetched file is) and --precision
// (auto by default here, and the help says what auto is on this CPU).
void declareBackendOptions(Args& args) {
  declareTable(args, BackendOptions::table());
  args.option("weights", "FILE",
              "resnet18 weights (.pth state dict or .safetensors); 'random' for random initialisation; default: the "
              "file 'reefsearch weights fetch' wrote (" + defaultWeightsPath() + ") when present, else random");
  args.option("precision", "P",
              std::string("resnet18 arithmetic: auto (bf16 where the CPU has bf16 instructions; here ") +
                  (cpuHasBf16() ? "bf16" : "fp32") + "), fp32 or bf16",
              "auto");
  args.choices("precision", {"auto", "fp32", "bf16"});
}

BackendOptions backendOptionsFrom(const Args& args) {
  BackendOptions o = readTable(args, BackendOptions::table());
  o.weights = args.get("weights");
  o.precision = args.get("precision");
  checkTable(BackendOptions::table(), o, {{"weights", "weights"}, {"precision", "precision"}});
  return o;
}

// "N" (square) or "WxH"; each a positive multiple of 32.
cv::Size descriptorSize(const Args& args) {
  const auto [w, h] = args.getSize("size", true);
  if (w % kCellSize || h % kCellSize || w > 8192 || h > 8192)
    throw UsageError("--size " + args.get("size") + ": sides must be positive multiples of 32 (one descriptor cell per 32x32 pixels)");
  return {w, h};
}

}  // namespace

int cmdDescribe(int argc, char** argv) {
  Args args("describe",
            "IMAGE... --out OUT.npy [--backend resnet18|classic] [--weights FILE] [--model PROJECT.reef[:NAME]] "
            "[--size N] [--raw] [--json]",
            "Writes the dense descriptors of each image as float32 N x C x H x W in .npy format, one cell\n"
            "per 32x32 pixels (a 128x128 patch gives 4x4, a 512x512 frame 16x16; resnet18 C = 512,\n"
            "classic C = 48, a trained classic head its output width). Without --size the images are used\n"
            "as they are: they must share one size whose sides are multiples of 32. With --model the\n"
            "descriptor is a model of a project (a trained one too), as eval classify --model computes it:\n"
            "each image is a patch, so a centre-weighted model's cells carry the square roots of its\n"
            "weights (core/embed/descriptor.h); --raw writes the unweighted grid instead, the one a heatmap\n"
            "slides exemplars over. Nothing is written when any image fails.");
  args.positionals("IMAGE...", 1, -1, "image files (anything OpenCV decodes)");
  args.option("out", "OUT.npy", "output file");
  args.option("size", "N|WxH", "resize every image to NxN (or WxH) first; multiples of 32");
  args.option("raw", "", "write the per-cell grids without a model's centre weighting (frames to slide over)");
  declareBackendOptions(args);
  args.option("model", "PROJECT.reef[:NAME]",
              "a model of a project instead of --backend (NAME: a model's name; default: the model of the "
              "current clustering); the project is only read");
  args.option("json", "", "print the result as JSON");
  args.required("out");
  if (!args.parse(argc, argv)) return 0;
  const std::string out = args.get("out");
  BackendOptions bo = backendOptionsFrom(args);
  const EvalModelSpec spec = descriptorSpec(args, bo);
  cv::Size size;
  const bool resize = args.has("size");
  if (resize) size = descriptorSize(args);

  std::vector<cv::Mat> images;
  for (const auto& path : args.positional()) {
    cv::Mat img;
    try {
      img = readImageFile(path);
    } catch (const Error& e) {
      REEF_FAIL(e.what(), "; nothing was written");
    }
    if (resize) img = resizeForDescriptor(img, size);
    if (!images.empty() && img.size() != images[0].size())
      REEF_FAIL(path, ": ", img.cols, "x", img.rows, " differs from ", args.positional()[0], " (", images[0].cols, "x",
                images[0].rows, "); pass --size to describe images of different sizes");
    REEF_CHECK(img.cols % kCellSize == 0 && img.rows % kCellSize == 0, path, ": ", img.cols, "x", img.rows,
               " is not a multiple of 32; pass --size N or WxH (e.g. --size ", std::max(32, img.cols / 32 * 32), "x",
               std::max(32, img.rows / 32 * 32), ")");
    images.push_back(img);
  }

  DescriptorBatch all;
  std::unique_ptr<DescriptorBackend> backend;
  double seconds = 0;
  {
    TerminalProgress progress;
    // Notes (weights used, random-weights warning) go to stderr.
    backend = openEvalBackend(spec, &progress);
    const auto t0 = std::chrono::steady_clock::now();
    const std::size_t step = static_cast<std::size_t>(bo.batchSize);
    for (std::size_t b = 0; b < images.size(); b += step) {
      progress.checkCancelled();
      std::vector<cv::Mat> chunk(images.begin() + static_cast<std::ptrdiff_t>(b),
                                 images.begin() + static_cast<std::ptrdiff_t>(std::min(images.size(), b + step)));
      DescriptorBatch d = backend->describe(chunk);
      if (!args.has("raw")) weightPatchCells(d, backend->centreSigma());  // patch descriptors: a model's centre weighting
      if (all.n == 0) {
        all.channels = d.channels;
        all.rows = d.rows;
        all.cols = d.cols;
      }
      all.n += d.n;
      all.data.insert(all.data.end(), d.data.begin(), d.data.end());
      progress.report(static_cast<std::int64_t>(b + chunk.size()), static_cast<std::int64_t>(images.size()),
                      "describing");
    }
    seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  writeNpyF32(out, {all.n, all.channels, all.rows, all.cols}, all.data.data());
  if (args.has("json")) {
    Json shape = Json::array().push(all.n).push(all.channels).push(all.rows).push(all.cols);
    std::cout << Json::object()
                     .set("out", out)
                     .set("shape", shape)
                     .set("model", backend->modelName())
                     .set("params", backend->params())
                     .set("seconds", seconds)
                     .dump(2)
              << "\n";
  } else {
    std::printf("%s: %d x %d x %d x %d float32 (%s), %.1f ms per image\n", out.c_str(), all.n, all.channels, all.rows,
                all.cols, backend->modelName().c_str(), all.n ? 1000.0 * seconds / all.n : 0.0);
  }
  return 0;
}

int cmdEmbed(int argc, char** argv) {
  Args args("embed", "PROJECT.reef [--backend B] [--weights FILE] [--rule R] [--json]",
            "Embeds every patch sequence of the project that has no embedding yet for the chosen model\n"
            "(backend + weights), for clustering. Each sequence becomes one L2-normalised vector made\n"
            "from its patches' descriptors (--rule). Resumable: Ctrl-C or a failure keeps what was\n"
            "written (in chunks of 256 sequences); run it again to continue.");
  args.positionals("PROJECT.reef", 1, 1, "the project");
  declareBackendOptions(args);
  declareTable(args, EmbedOptions::table());  // --rule, --size
  args.option("json", "", "print the result as JSON");
  if (!args.parse(argc, argv)) return 0;
  EmbedOptions o = readTable(args, EmbedOptions::table());
  o.backend = backendOptionsFrom(args);
  o.ruleSeed = o.backend.randomSeed;
  checkTable(EmbedOptions::table(), o);
  auto project = Project::open(args.positional()[0], OpenMode::ReadWrite);
  EmbedReport r;
  {
    TerminalProgress progress;
    auto backend = createBackend(o.backend, &progress);  // notes (weights used, random-weights warning) go to stderr
    runRecordedJob(*project, "embed", o.toJson(), [&] { r = embedSequences(*project, *backend, o, progress); });
  }
  if (args.has("json")) {
    std::cout << r.toJson().dump(2) << "\n";
    return 0;
  }
  std::printf("model %s (id %lld%s): %lld sequences embedded, %lld already had one, %lld total\n",
              r.modelName.c_str(), static_cast<long long>(r.modelId), r.modelCreated ? ", new" : "",
              static_cast<long long>(r.embedded), static_cast<long long>(r.skipped),
              static_cast<long long>(r.sequences));
  std::printf("  %lld patches described in %.1f s (%.0f patches/s), %lld floats per sequence\n",
              static_cast<long long>(r.patches), r.seconds, r.seconds > 0 ? r.patches / r.seconds : 0.0,
              static_cast<long long>(r.dim));
  return 0;
}

int cmdWeights(int argc, char** argv) {
  Args args("weights", "fetch [--url U] [--out FILE] [--sha256 HEX] | check FILE [--json]",
            "fetch: downloads the official torchvision resnet18 ImageNet weights (with curl or wget; file://\n"
            "       URLs are copied) and keeps them only when the SHA-256 matches the prefix in the file name\n"
            "       (torchvision's own check; or --sha256 in full) and the file is a valid resnet18 state dict.\n"
            "check: reads a weight file and checks it as resnet18 (names, shapes, finite values).");
  args.positionals("fetch | check FILE", 1, 2, "the action");
  declareTable(args, FetchOptions::table());
  args.option("json", "", "print the result as JSON");
  if (!args.parse(argc, argv)) return 0;
  const auto& pos = args.positional();
  const bool json = args.has("json");
  if (pos[0] == "fetch") {
    if (pos.size() != 1) throw UsageError("fetch takes no file argument (use --out)");
    const FetchOptions o = readTable(args, FetchOptions::table());
    checkTable(FetchOptions::table(), o);
    FetchReport r;
    {
      TerminalProgress progress;
      r = fetchWeights(o, progress);
    }
    if (json) {
      std::cout << r.toJson().dump(2) << "\n";
    } else {
      std::printf("%s: %s (%lld bytes, sha256 %s)\n  verified: %s\n", r.path.c_str(),
                  r.alreadyPresent ? "already present" : "downloaded", static_cast<long long>(r.bytes),
                  r.sha256.c_str(), r.verified.c_str());
    }
    return 0;
  }
  if (pos[0] == "check") {
    if (pos.size() != 2) throw UsageError("check needs the weight FILE");
    WeightFile f = readWeightFile(pos[1]);
    checkResNet18Weights(f.tensors, pos[1]);
    const std::string sha = resnet18WeightsSha256(f.tensors);
    if (json) {
      std::cout << Json::object()
                       .set("path", f.path)
                       .set("format", f.format)
                       .set("tensors", static_cast<std::int64_t>(f.tensors.size()))
                       .set("file_sha256", f.sha256)
                       .set("weights_sha256", sha)
                       .set("official_imagenet", f.sha256.rfind(kResNet18ImageNetSha256Prefix, 0) == 0)
                       .dump(2)
                << "\n";
    } else {
      std::printf("%s: a valid resnet18 state dict (%s, %zu tensors)\n  file sha256    %s\n  weights sha256 %s\n",
                  f.path.c_str(), f.format.c_str(), f.tensors.size(), f.sha256.c_str(), sha.c_str());
    }
    return 0;
  }
  throw UsageError("unknown action '" + pos[0] + "' (use fetch or check)");
}

}  // namespace reef::cli
