// bench_train: triplet fine-tuning throughput (triplets/s) for trainable last / all / head, as a
// ratio against a bare LibTorch forward + backward + Adam step of the same batch in the same run
// (torch::nn ResNet18 trunk, eval-mode BatchNorm, the same parameters trainable, a plain triplet
// loss on fixed indices: no mining, no data pipeline), then a whole epoch through trainModel
// (decode, augmentation, mining, checkpoint) extrapolated to 10,000 triplets.
//
//   bench_train [--threads T] [--size N] [--batch B] [--steps S] [--epoch-triplets N] [--project P.reef]

#include <torch/torch.h>

#include <chrono>
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "core/embed/resnet18.h"
#include "core/project/project.h"
#include "core/project/train_service.h"
#include "core/train/train_data.h"
#include "core/train/triplet_net.h"
#include "core/util/job.h"
#include "tests/core/train/train_fixture.h"

using namespace reef;

namespace {

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
// Process CPU seconds (all threads): on a shared machine, triplets per CPU-second is the figure that
// does not depend on what else runs.
double cpu() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// torchvision's resnet18 trunk with torch::nn modules.
struct BasicBlockImpl : torch::nn::Module {
  torch::nn::Conv2d conv1{nullptr}, conv2{nullptr}, down{nullptr};
  torch::nn::BatchNorm2d bn1{nullptr}, bn2{nullptr}, downBn{nullptr};
  BasicBlockImpl(int in, int out, int stride) {
    conv1 = register_module("conv1", torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, 3).stride(stride).padding(1).bias(false)));
    bn1 = register_module("bn1", torch::nn::BatchNorm2d(out));
    conv2 = register_module("conv2", torch::nn::Conv2d(torch::nn::Conv2dOptions(out, out, 3).padding(1).bias(false)));
    bn2 = register_module("bn2", torch::nn::BatchNorm2d(out));
    if (stride != 1 || in != out) {
      down = register_module("down", torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, 1).stride(stride).bias(false)));
      downBn = register_module("downBn", torch::nn::BatchNorm2d(out));
    }
  }
  torch::Tensor forward(torch::Tensor x) {
    auto y = torch::relu(bn1(conv1(x)));
    y = bn2(conv2(y));
    if (down) x = downBn(down(x));
    return torch::relu(y + x);
  }
};
TORCH_MODULE(BasicBlock);

struct TrunkImpl : torch::nn::Module {
  torch::nn::Conv2d conv1{nullptr};
  torch::nn::BatchNorm2d bn1{nullptr};
  torch::nn::Sequential front, back;
  TrunkImpl() {
    conv1 = register_module("conv1", torch::nn::Conv2d(torch::nn::Conv2dOptions(3, 64, 7).stride(2).padding(3).bias(false)));
    bn1 = register_module("bn1", torch::nn::BatchNorm2d(64));
    front = register_module("front", torch::nn::Sequential(BasicBlock(64, 64, 1), BasicBlock(64, 64, 1), BasicBlock(64, 128, 2),
                                                           BasicBlock(128, 128, 1)));
    back = register_module("back", torch::nn::Sequential(BasicBlock(128, 256, 2), BasicBlock(256, 256, 1),
                                                         BasicBlock(256, 512, 2), BasicBlock(512, 512, 1)));
  }
  torch::Tensor forward(torch::Tensor x, bool frontGrad) {
    torch::Tensor h;
    {
      torch::AutoGradMode g(frontGrad);
      h = torch::max_pool2d(torch::relu(bn1(conv1(x))), 3, 2, 1);
      h = front->forward(h);
    }
    if (!frontGrad) h = h.detach();
    return back->forward(h);
  }
};
TORCH_MODULE(Trunk);

// Seconds per step of the bare reference for `images` (N x 3 x S x S) with 2T anchor/positive rows.
double bareStep(int threads, const torch::Tensor& input, int pairs, bool all, int steps, double* cpuPerStep) {
  torch::set_num_threads(threads);
  Trunk net;
  net->eval();  // BatchNorm with running statistics, as the trainer
  {
    torch::NoGradGuard g;  // NHWC weights, as the trainer (oneDNN forward and backward)
    for (auto& p : net->parameters())
      if (p.dim() == 4) p.set_data(p.contiguous(at::MemoryFormat::ChannelsLast));
  }
  std::vector<torch::Tensor> params;
  for (auto& p : net->named_parameters()) {
    const bool late = p.key().rfind("back.", 0) == 0;
    p.value().set_requires_grad(all || late);
    if (all || late) params.push_back(p.value());
  }
  torch::optim::Adam opt(params, torch::optim::AdamOptions(6e-4));
  std::vector<std::int64_t> a, p, n;
  for (int t = 0; t < pairs; ++t) {
    a.push_back(2 * t);
    p.push_back(2 * t + 1);
    n.push_back((2 * t + 2) % (2 * pairs));
  }
  auto ia = torch::tensor(a), ip = torch::tensor(p), in = torch::tensor(n);
  auto once = [&] {
    opt.zero_grad();
    auto e = net->forward(input, all).flatten(1);
    e = e / e.norm(2, {1}, true).clamp_min(1e-12);
    auto ea = e.index_select(0, ia), ep = e.index_select(0, ip), en = e.index_select(0, in);
    auto loss = torch::relu((1 - (ea * ep).sum(1)) - (1 - (ea * en).sum(1)) + 0.5).mean();
    loss.backward();
    opt.step();
  };
  once();  // warm-up
  const double t0 = now(), c0 = cpu();
  for (int s = 0; s < steps; ++s) once();
  *cpuPerStep = (cpu() - c0) / steps;
  return (now() - t0) / steps;
}

torch::Tensor toInput(const std::vector<cv::Mat>& images) {
  const int h = images[0].rows, w = images[0].cols;
  auto t = torch::empty({static_cast<std::int64_t>(images.size()), 3, h, w});
  for (size_t i = 0; i < images.size(); ++i)
    for (int c = 0; c < 3; ++c)
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
          t[static_cast<std::int64_t>(i)][c][y][x] = images[i].at<cv::Vec3b>(y, x)[2 - c] / 255.0f;
  return t;
}

}  // namespace

int main(int argc, char** argv) {
  int threads = 2, size = 128, batch = 16, steps = 5, epochTriplets = 480;
  std::string project;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&] { return i + 1 < argc ? std::string(argv[++i]) : std::string(); };
    if (a == "--threads") threads = std::atoi(next().c_str());
    else if (a == "--size") size = std::atoi(next().c_str());
    else if (a == "--batch") batch = std::atoi(next().c_str());
    else if (a == "--steps") steps = std::atoi(next().c_str());
    else if (a == "--epoch-triplets") epochTriplets = std::atoi(next().c_str());
    else if (a == "--project") project = next();
    else {
      std::fprintf(stderr, "usage: bench_train [--threads T] [--size N] [--batch B] [--steps S] [--epoch-triplets N] "
                           "[--project P.reef]\n");
      return 2;
    }
  }
  try {
    const std::string dir = testing::makeTempDir("bench-train");
    if (project.empty()) {
      std::printf("building the labelled synthetic reef project...\n");
      project = testing::labelledReefCopy(dir);
    }
    auto p = Project::open(project);
    TrainData data = loadTrainData(p->db(), "weak", 0.2);
    // One fixed batch: T pairs from the first epoch, augmented as in training.
    TrainOptions to;
    to.inputSize = size;
    const auto pairs = sampleEpochPairs(data, batch, 0, 1);
    std::vector<cv::Mat> images;
    std::vector<std::int64_t> labels;
    for (size_t i = 0; i < pairs.size(); ++i)
      for (int k = 0; k < 2; ++k) {
        auto rng = derivedRng(0, 4, 1, i * 2 + static_cast<size_t>(k));
        images.push_back(augmentPatch(decodeTrainPatch(data, k ? pairs[i].positive : pairs[i].anchor, size), rng));
        labels.push_back(pairs[i].group);
      }
    std::printf("batch: %d triplets (%zu images of %dx%d), %d threads, %d timed steps, torch threads %d, mkldnn %d\n",
                batch, images.size(), size, size, threads, steps, threads, static_cast<int>(at::hasMKLDNN()));
    const torch::Tensor input = toInput(images).contiguous(at::MemoryFormat::ChannelsLast);
    std::printf("%-9s %9s %9s %7s %8s | per CPU-second: %9s %9s %7s\n", "trainable", "ours t/s", "bare t/s", "ratio",
                "ms/step", "ours", "bare", "ratio");
    for (const char* trainable : {"last", "all", "head"}) {
      TripletNetOptions no;
      no.backend = std::string(trainable) == "head" ? "classic" : "resnet18";
      no.trainable = trainable;
      if (no.backend == "resnet18") no.start = resnet18RandomInit(0);
      no.threads = threads;
      auto net = createTripletNet(no);
      net->step(images, labels, batch);  // warm-up
      const double t0 = now(), c0 = cpu();
      for (int s = 0; s < steps; ++s) net->step(images, labels, batch);
      const double ours = (now() - t0) / steps, oursCpu = (cpu() - c0) / steps;
      if (no.backend == "resnet18") {
        double bareCpu = 0;
        const double bare = bareStep(threads, input, batch, std::string(trainable) == "all", steps, &bareCpu);
        std::printf("%-9s %9.1f %9.1f %7.2f %8.0f | %25.1f %9.1f %7.2f\n", trainable, batch / ours, batch / bare,
                    bare / ours, 1000 * ours, batch / oursCpu, batch / bareCpu, bareCpu / oursCpu);
      } else {
        std::printf("%-9s %9.1f %9s %7s %8.0f | %25.1f\n", trainable, batch / ours, "-", "-", 1000 * ours, batch / oursCpu);
      }
      std::fflush(stdout);
    }
    // A whole epoch through the job (decode, augmentation, mining, validation, checkpoint).
    for (const char* trainable : {"last", "head"}) {
      TrainOptions o;
      o.mode = "weak";
      o.trainable = trainable;
      if (std::string(trainable) != "head") o.weights = "random";
      o.epochs = 1;
      o.tripletsPerEpoch = epochTriplets;
      o.batch = batch;
      o.inputSize = size;
      o.threads = threads;
      o.valTriplets = 100;
      o.fewShotEpisodes = 1;
      o.name = std::string("bench-") + trainable;
      SilentJobContext ctx;
      auto q = Project::open(testing::labelledReefCopy(dir));
      TrainReport r = trainModel(*q, o, ctx);
      const double epochSec = r.curve[1]["seconds"].asDouble();
      std::printf("epoch (%s): %d triplets in %.1f s training = %.1f triplets/s; a 10,000-triplet epoch ~ %.1f min\n",
                  trainable, epochTriplets, epochSec, epochTriplets / epochSec, 10000.0 / (epochTriplets / epochSec) / 60);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_train: %s\n", e.what());
    return 1;
  }
  return 0;
}
