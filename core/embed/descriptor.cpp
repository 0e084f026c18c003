#include "core/embed/descriptor.h"

#include <cmath>
#include <cstdlib>
#include <thread>

#if defined(__x86_64__) || defined(__i386__)
#include <cpuid.h>
#endif

#include "core/embed/classic.h"
#include "core/embed/resnet18.h"
#include "core/util/error.h"
#include "core/util/fileio.h"
#include "core/util/job.h"

namespace reef {

const OptionTable<BackendOptions>& BackendOptions::table() {
  using O = BackendOptions;
  static const OptionTable<O> t =
      OptionTable<O>()
          .text("backend", &O::backend, "descriptor backend: classic (no download) or resnet18 (ImageNet ResNet18 layer4)",
                {"classic", "resnet18"})
          .metavar("B")
          .text("weights", &O::weights,
                "resnet18 weights (.pth state dict or .safetensors); 'random' for random initialisation; default: the "
                "file 'reefsearch weights fetch' wrote when present, else random")
          .metavar("FILE")
          .cliFlag("")  // the CLI says where that file is
          .also([](const O& o) -> std::string {
            return o.backend == "resnet18" || o.weights.empty() ? "" : "applies to the resnet18 backend only";
          })
          .uint64("random_seed", &O::randomSeed, "random-initialisation seed (resnet18 without weights)")
          .cliFlag("seed")
          .metavar("S")
          .integer("threads", &O::threads, "compute threads (0 = all cores)", 0, 256)
          .metavar("T")
          .integer("batch", &O::batchSize, "images per forward pass", 1, 4096)
          .text("mode", &O::mode, "resnet18 execution: script (fastest), channels_last or eager",
                {"script", "channels_last", "eager"})
          .metavar("M")
          .text("precision", &O::precision, "resnet18 arithmetic: auto (bf16 where the CPU has bf16 instructions), fp32 or bf16",
                {"auto", "fp32", "bf16"})
          .cliFlag("");  // the CLI's default is auto, and it says what auto is here
  return t;
}

void BackendOptions::check() const { table().check(*this); }

Json BackendOptions::toJson() const { return table().toJson(*this); }

const char* precisionName(Precision p) { return p == Precision::BF16 ? "bf16" : "fp32"; }

Precision resolvePrecision(const std::string& name) {
  if (name == "fp32") return Precision::FP32;
  if (name == "bf16") return Precision::BF16;
  if (name == "auto") return cpuHasBf16() ? Precision::BF16 : Precision::FP32;
  REEF_FAIL("unknown precision '", name, "' (auto, fp32 or bf16)");
}

bool cpuHasBf16() {
  if (const char* e = std::getenv("REEF_CPU_BF16"); e && (*e == '0' || *e == '1') && !e[1]) return *e == '1';
#if defined(__x86_64__) || defined(__i386__)
  unsigned a = 0, b = 0, c = 0, d = 0;
  if (!__get_cpuid_count(7, 0, &a, &b, &c, &d)) return false;
  const bool avx512f = (b >> 16) & 1u, amxBf16 = (d >> 22) & 1u;
  unsigned a1 = 0, b1 = 0, c1 = 0, d1 = 0;
  const bool avx512Bf16 = __get_cpuid_count(7, 1, &a1, &b1, &c1, &d1) && ((a1 >> 5) & 1u);
  // The OS must save the AVX-512 state (XCR0 bits 5-7, with SSE/AVX 1-2) for either to be usable.
  unsigned xlo = 0, xhi = 0;
  if (__get_cpuid(1, &a, &b, &c, &d) && ((c >> 27) & 1u)) __asm__("xgetbv" : "=a"(xlo), "=d"(xhi) : "c"(0));
  const bool osAvx512 = (xlo & 0xE6u) == 0xE6u;
  return osAvx512 && avx512f && (avx512Bf16 || amxBf16);
#else
  return false;
#endif
}

int resolveThreads(int threads) {
  if (threads > 0) return threads;
  unsigned n = std::thread::hardware_concurrency();
  return n > 0 ? static_cast<int>(n) : 1;
}

std::string defaultWeightsPath() {
  std::string dir;
  if (const char* d = std::getenv("REEF_WEIGHTS_DIR"); d && *d) {
    dir = d;
  } else if (const char* x = std::getenv("XDG_DATA_HOME"); x && *x) {
    dir = std::string(x) + "/reefsearch/weights";
  } else if (const char* h = std::getenv("HOME"); h && *h) {
    dir = std::string(h) + "/.local/share/reefsearch/weights";
  } else {
    dir = ".";
  }
  return dir + "/resnet18-" + kResNet18ImageNetSha256Prefix + ".pth";
}

std::vector<float> centreWeights(double sigma, int rows, int cols) {
  std::vector<float> a;
  if (!(sigma > 0) || rows <= 0 || cols <= 0) return a;
  a.resize(static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols));
  // Relative to the cells nearest the centre (weight 1): a common factor leaves every weighted cosine
  // as it is, and a small sigma cannot underflow the centre cells to 0.
  auto d2 = [&](int y, int x) {
    const double dy = (y + 0.5) / rows - 0.5, dx = (x + 0.5) / cols - 0.5;
    return dy * dy + dx * dx;
  };
  const double nearest = d2(rows / 2, cols / 2);
  for (int y = 0; y < rows; ++y)
    for (int x = 0; x < cols; ++x)
      a[static_cast<std::size_t>(y) * static_cast<std::size_t>(cols) + static_cast<std::size_t>(x)] =
          static_cast<float>(std::exp(-(d2(y, x) - nearest) / (2.0 * sigma * sigma)));
  return a;
}

void weightPatchCells(DescriptorBatch& d, double sigma) {
  const std::vector<float> a = centreWeights(sigma, d.rows, d.cols);
  if (a.empty()) return;
  const std::size_t cells = a.size();
  std::vector<float> root(cells);
  for (std::size_t i = 0; i < cells; ++i) root[i] = std::sqrt(a[i]);
  for (int n = 0; n < d.n; ++n) {
    float* img = d.image(n);
    for (int c = 0; c < d.channels; ++c)
      for (std::size_t i = 0; i < cells; ++i) img[static_cast<std::size_t>(c) * cells + i] *= root[i];
  }
}

void checkDescriptorInput(const std::vector<cv::Mat>& images) {
  REEF_CHECK(!images.empty(), "no images to describe");
  const cv::Size size = images[0].size();
  for (size_t i = 0; i < images.size(); ++i) {
    const cv::Mat& m = images[i];
    REEF_CHECK(!m.empty() && m.type() == CV_8UC3, "image ", i, ": expected an 8-bit 3-channel (BGR) image");
    REEF_CHECK(m.size() == size, "image ", i, ": size ", m.cols, "x", m.rows, " differs from the batch's ", size.width,
               "x", size.height);
  }
  REEF_CHECK(size.width % kCellSize == 0 && size.height % kCellSize == 0, "image size ", size.width, "x", size.height,
             " is not a multiple of ", kCellSize, " (resize it first)");
}

std::unique_ptr<DescriptorBackend> createBackend(const BackendOptions& options, JobContext* ctx) {
  options.check();
  std::unique_ptr<DescriptorBackend> backend;
  if (options.backend == "classic") {
    ClassicOptions o;
    o.threads = options.threads;
    backend = std::make_unique<ClassicBackend>(o);
  } else {
    ResNet18Options o;
    o.threads = options.threads;
    o.batchSize = options.batchSize;
    o.mode = parseResNetMode(options.mode);
    o.precision = resolvePrecision(options.precision);
    o.randomSeed = options.randomSeed;
    if (options.weights == "random") {
      o.weightsPath.clear();
    } else if (!options.weights.empty()) {
      o.weightsPath = options.weights;
    } else if (pathExists(defaultWeightsPath())) {
      o.weightsPath = defaultWeightsPath();
      if (ctx) ctx->note("resnet18: using " + o.weightsPath);
    }
    backend = std::make_unique<ResNet18Backend>(o);
  }
  if (ctx && !backend->warning().empty()) ctx->note(backend->warning());
  if (ctx && options.backend == "resnet18" && options.precision == "bf16" && !cpuHasBf16())
    ctx->note("resnet18: bf16 was asked for on a CPU without bf16 instructions (avx512_bf16 or AMX); LibTorch "
              "emulates it, slower than fp32 (precision auto picks fp32 here)");
  return backend;
}

}  // namespace reef
