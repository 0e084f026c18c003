#include "core/embed/descriptor.h"

#include <cstdlib>
#include <thread>

#include "core/embed/classic.h"
#include "core/embed/resnet18.h"
#include "core/util/error.h"
#include "core/util/fileio.h"
#include "core/util/job.h"

namespace reef {

void BackendOptions::check() const {
  REEF_CHECK(backend == "classic" || backend == "resnet18", "unknown backend '", backend,
             "' (use classic or resnet18)");
  REEF_CHECK(threads >= 0 && threads <= 256, "threads must be in [0, 256] (0 = all cores), got ", threads);
  REEF_CHECK(batchSize >= 1 && batchSize <= 4096, "batch size must be in [1, 4096], got ", batchSize);
  parseResNetMode(mode);
  REEF_CHECK(backend == "resnet18" || weights.empty(), "--weights applies to the resnet18 backend only");
}

Json BackendOptions::toJson() const {
  return Json::object()
      .set("backend", backend)
      .set("weights", weights)
      .set("random_seed", static_cast<std::int64_t>(randomSeed))
      .set("threads", threads)
      .set("batch", batchSize)
      .set("mode", mode);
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
             " is not a multiple of ", kCellSize, " (resize first, e.g. --size)");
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
  return backend;
}

}  // namespace reef
