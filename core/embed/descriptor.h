#pragma once
// Descriptor backends: one interface for everything that turns images into dense grids of
// per-cell descriptors. A backend takes a batch of images of one size (each side a positive multiple
// of kCellSize) and returns N x C x H x W floats with H = height / 32, W = width / 32: cell (y, x)
// describes pixels [32y, 32y + 32) x [32x, 32x + 32). A 128x128 patch gives a 4x4 grid, a 512x512
// frame 16x16, so patch descriptors slide over frame descriptors (heatmaps), and clustering, search
// and evaluation work the same on every backend.
//
// Backends (createBackend):
//  - "resnet18": ImageNet ResNet18 cut after layer4 (the paper's conv5), C = 512; LibTorch, see
//    core/embed/resnet18.h.
//  - "classic":  colour and texture statistics from OpenCV, C = kClassicChannels, no download; see
//    core/embed/classic.h.
// Images are BGR CV_8UC3 (OpenCV's convention); backends convert to what their model expects.
// Results are deterministic: the same images and options give bit-identical output.

#include <opencv2/core.hpp>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/util/json.h"
#include "core/util/options.h"

namespace reef {

class JobContext;

constexpr int kCellSize = 32;  // pixels per descriptor cell (the stride of ResNet18's layer4)

// N descriptor grids of C x H x W floats, C order (the layout of a torch NCHW tensor).
struct DescriptorBatch {
  int n = 0, channels = 0, rows = 0, cols = 0;
  std::vector<float> data;

  std::size_t imageSize() const { return static_cast<std::size_t>(channels) * rows * cols; }
  const float* image(int i) const { return data.data() + static_cast<std::size_t>(i) * imageSize(); }
  float* image(int i) { return data.data() + static_cast<std::size_t>(i) * imageSize(); }
};

class DescriptorBackend {
 public:
  virtual ~DescriptorBackend() = default;
  // "resnet18" or "classic".
  virtual std::string backendName() const = 0;
  // The model this backend is, as stored in a project's models table: "resnet18-imagenet",
  // "resnet18-random-seed0", "resnet18-<hash>", "classic-v1".
  virtual std::string modelName() const = 0;
  // Everything that determines the numbers (backend, weights file and sha256, normalisation...),
  // for the model's params record.
  virtual Json params() const = 0;
  // Descriptor channels C.
  virtual int channels() const = 0;
  // Non-empty when results will be poor for a reason the user must know (random weights).
  virtual std::string warning() const { return {}; }

  // Centre weighting (see centreWeights below): how much a patch's or window's cells count by
  // their distance from its centre, as the Gaussian's sigma in units of the window's side; 0 (every
  // backend but a trained classic head that has it): every cell counts the same.
  virtual double centreSigma() const { return 0; }

  // Describes `images` (BGR CV_8UC3, all the same size, sides positive multiples of kCellSize).
  // Processes them in batches internally. Throws reef::Error for bad input (naming the index).
  // Not thread-safe: use one backend from one thread at a time.
  virtual DescriptorBatch describe(const std::vector<cv::Mat>& images) = 0;
};

// Centre weighting. A patch's label (a CoralNet point, a drawn box) belongs to its centre, and its
// border cells often show something else, so a model may weight the cosine of two grids of h x w
// cells by cell: cos_a(u, v) = sum_i a_i <u_i, v_i> / sqrt(sum_i a_i |u_i|^2 * sum_i a_i |v_i|^2),
// a_i = exp(-d_i^2 / (2 sigma^2)) with d_i the distance of cell i's centre from the grid's centre in
// units of the grid's side (rows and columns each), sigma = centreSigma(). Patch descriptors
// (embeddings, eval classify, describe) carry sqrt(a_i) in their cells (weightPatchCells), so a
// plain cosine of two of them is cos_a; a heatmap slides the unweighted exemplar grid over the
// frame grid with a as the window's weights (core/search/heatmap.h, GridView::weights).
constexpr double kMaxCentreSigma = 10.0;
// a_i for an h x w grid, row-major (h * w values), divided by the largest (the cells nearest the
// centre weigh 1: a common factor changes no cosine, and a small sigma cannot underflow them); empty
// when sigma <= 0.
std::vector<float> centreWeights(double sigma, int rows, int cols);
// Scales every cell of every image of `d` by sqrt(a_i) (nothing when sigma <= 0).
void weightPatchCells(DescriptorBatch& d, double sigma);

// The arithmetic of the resnet18 backend (the classic backend always computes in fp32). bf16: the
// trunk's weights and activations in bfloat16 on NHWC tensors (oneDNN's bf16 kernels, fp32
// accumulation), the layer4 output returned as fp32; cosine >= 0.999 to fp32 per cell
// (tests/core/search/precision_test.cpp), about 1.5x faster where the CPU has bf16 instructions.
enum class Precision { FP32, BF16 };
const char* precisionName(Precision p);  // "fp32" or "bf16"
// "auto" (bf16 where cpuHasBf16(), else fp32), "fp32" or "bf16"; reef::Error otherwise.
Precision resolvePrecision(const std::string& name);
// Whether this CPU has native bf16 arithmetic that oneDNN uses: AVX512_BF16, or AMX-BF16 (with
// AVX-512 enabled by the OS). $REEF_CPU_BF16=0 or 1 overrides it (tests, and a CPU it misjudges).
bool cpuHasBf16();

struct BackendOptions {
  std::string backend = "classic";  // "classic" or "resnet18"
  // resnet18 only: a .pth / .safetensors file; "" = the file `reefsearch weights fetch` writes
  // (defaultWeightsPath()) when it exists, else random initialisation; "random" = random
  // initialisation (deterministic from randomSeed, torchvision's init scheme).
  std::string weights;
  std::uint64_t randomSeed = 0;
  int threads = 0;     // compute threads; 0 = all cores (std::thread::hardware_concurrency)
  int batchSize = 16;  // images per forward pass, >= 1
  // resnet18 only: "script" (TorchScript, frozen and optimised for inference; fastest),
  // "channels_last" (eager, NHWC) or "eager" (eager, NCHW; the plain reference).
  std::string mode = "script";
  // resnet18 only: "auto", "fp32" or "bf16" (resolvePrecision). The library's default is fp32;
  // the CLI's and the GUI's is auto.
  std::string precision = "fp32";

  // Each field bound once (core/util/options.h): the CLI's options, the stored record, the checks.
  static const OptionTable<BackendOptions>& table();
  void check() const;  // the first bad field, as an OptionError whose message starts with its key
  Json toJson() const;
};

// Creates a backend. Loads and checks weights (reef::Error naming the file for a truncated,
// foreign, wrong-architecture or NaN file). A backend's warning() is also sent to ctx->note().
std::unique_ptr<DescriptorBackend> createBackend(const BackendOptions& options, JobContext* ctx = nullptr);

// Whether a model of this backend can describe images (classic, resnet18), rather than hold stored
// embeddings only (such as a synthetic project's).
inline bool describableBackend(const std::string& backend) { return backend == "classic" || backend == "resnet18"; }

// Where `reefsearch weights fetch` puts the official file by default:
// $REEF_WEIGHTS_DIR, else $XDG_DATA_HOME/reefsearch/weights, else ~/.local/share/reefsearch/weights,
// followed by /resnet18-f37072fd.pth.
std::string defaultWeightsPath();

// Resolved number of threads for an option value (0 = hardware concurrency, at least 1).
int resolveThreads(int threads);

// Checks a batch: non-empty, all BGR CV_8UC3 of one size with sides positive multiples of 32.
// Throws reef::Error naming the offending image index.
void checkDescriptorInput(const std::vector<cv::Mat>& images);

}  // namespace reef
