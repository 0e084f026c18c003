// bench_heatmap: heatmap frames per second at 512x512 with 1, 5 and 10 exemplars, against the bare
// trunk forward (DescriptorBackend::describe of the same 512x512 frame) in the same run.
//
// For each backend (resnet18 TorchScript from random initialisation — speed does not depend on the
// weights' values — and classic) and each exemplar count, the frames (synthetic seabed, 512x512, so
// the letterbox fit is the identity) are processed alternately by the bare forward and by the full
// SearchEngine::heatmap (fit + descriptor + sliding cosine + fusion + upsampling), so both see the
// same machine load. Exemplar descriptors are computed once, before timing. Reported: median ms,
// frames per second, the ratio heatmap / bare forward (medians), the in-call ratio (median over
// heatmap calls of total / that call's own descriptor time: the engine's overhead, insensitive to
// the load swings of a shared machine), and the median split of the heatmap's stages.
// Goal of the issue: >= 15 Hz with 10 exemplars on 2 cores, and <= 1.15x the bare forward.
//
// usage: bench_heatmap [--threads T] [--frames N] [--rounds R] [--backend resnet18|classic|both] [--json]

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "core/embed/classic.h"
#include "core/embed/descriptor.h"
#include "core/embed/resnet18.h"
#include "core/search/engine.h"
#include "core/search/exemplars.h"
#include "core/synth/synth_world.h"
#include "core/util/json.h"
#include "tests/bench/search/bench_args.h"

using namespace reef;

namespace {

using Clock = std::chrono::steady_clock;
double ms(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double, std::milli>(b - a).count(); }

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

cv::Mat seabed(cv::Point origin, cv::Size size) {
  cv::Mat cls, albedo;
  synth_detail::renderWorld(7, origin, size, cls, albedo);
  return albedo;
}

}  // namespace

int main(int argc, char** argv) {
  int threads = 2, frames = 8, rounds = 5;
  std::string which = "both";
  bool json = false;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto next = [&] { return bench::nextArg(argc, argv, i); };
    if (a == "--threads") threads = std::atoi(next().c_str());
    else if (a == "--frames") frames = std::atoi(next().c_str());
    else if (a == "--rounds") rounds = std::atoi(next().c_str());
    else if (a == "--backend") which = next();
    else if (a == "--json") json = true;
    else {
      std::fprintf(stderr, "usage: bench_heatmap [--threads T] [--frames N] [--rounds R] [--backend resnet18|classic|both] [--json]\n");
      return 2;
    }
  }
  std::vector<cv::Mat> frameSet;
  for (int i = 0; i < frames; ++i) frameSet.push_back(seabed({i * 700, i * 311}, {512, 512}));
  std::vector<ExemplarInput> pool;
  for (int k = 0; k < 10; ++k)
    pool.push_back({seabed({5000 + 400 * k, -3000}, {128, 128}), 1.0 / (k + 1), k == 9, "ex" + std::to_string(k)});

  std::vector<std::string> backends;
  if (which == "both" || which == "resnet18") backends.push_back("resnet18");
  if (which == "both" || which == "classic") backends.push_back("classic");
  Json out = Json::array();
  if (!json)
    std::printf("threads %d, %d frames 512x512 x %d rounds, bare forward and heatmap alternating per frame\n\n"
                "| backend | exemplars | bare forward ms | heatmap ms | heatmap Hz | ratio | in-call ratio | fit | descriptor | "
                "sliding | fusion | upsample |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n",
                threads, frames, rounds);
  for (const auto& name : backends) {
    BackendOptions bo;
    bo.backend = name;
    bo.weights = name == "resnet18" ? "random" : "";
    bo.threads = threads;
    bo.batchSize = 1;
    bo.mode = "script";
    if (name == "resnet18" && !torchAvailable()) {
      std::fprintf(stderr, "resnet18: this build has no LibTorch; skipped\n");
      continue;
    }
    std::shared_ptr<DescriptorBackend> backend = createBackend(bo);
    for (int n : {1, 5, 10}) {
      std::vector<ExemplarInput> in(pool.begin(), pool.begin() + n);
      if (n < 10) in.back().negative = false;
      SearchEngine engine(backend, describeExemplars(*backend, in));
      // Warm-up (TorchScript specialises on the first calls).
      for (int w = 0; w < 3; ++w) {
        backend->describe({frameSet[0]});
        engine.heatmap(frameSet[0]);
      }
      std::vector<double> bare, heat, fit, desc, slide, fuse, up, inCall;
      for (int r = 0; r < rounds; ++r) {
        for (int f = 0; f < frames; ++f) {
          const bool bareFirst = (r + f) % 2 == 0;
          for (int pass = 0; pass < 2; ++pass) {
            if ((pass == 0) == bareFirst) {
              auto t0 = Clock::now();
              DescriptorBatch d = backend->describe({frameSet[f]});
              auto t1 = Clock::now();
              if (d.n != 1) return 1;
              bare.push_back(ms(t0, t1));
            } else {
              auto t0 = Clock::now();
              HeatmapResult h = engine.heatmap(frameSet[f]);
              auto t1 = Clock::now();
              if (h.map.empty()) return 1;
              heat.push_back(ms(t0, t1));
              fit.push_back(h.timings.fitMs);
              desc.push_back(h.timings.descriptorMs);
              slide.push_back(h.timings.slidingMs);
              fuse.push_back(h.timings.fusionMs);
              up.push_back(h.timings.upsampleMs);
              inCall.push_back(h.timings.totalMs() / h.timings.descriptorMs);
            }
          }
        }
      }
      const double b = median(bare), h = median(heat);
      Json j = Json::object();
      j.set("backend", name).set("model", backend->modelName()).set("threads", threads).set("exemplars", n);
      j.set("bare_ms", b).set("heatmap_ms", h).set("heatmap_hz", 1000.0 / h).set("bare_hz", 1000.0 / b);
      j.set("ratio", h / b).set("in_call_ratio", median(inCall));
      j.set("fit_ms", median(fit)).set("descriptor_ms", median(desc)).set("sliding_ms", median(slide));
      j.set("fusion_ms", median(fuse)).set("upsample_ms", median(up));
      out.push(j);
      if (!json)
        std::printf("| %s | %d | %.1f | %.1f | %.1f | %.3f | %.3f | %.2f | %.1f | %.2f | %.3f | %.2f |\n", name.c_str(),
                    n, b, h, 1000.0 / h, h / b, median(inCall), median(fit), median(desc), median(slide), median(fuse), median(up));
      std::fflush(stdout);
    }
  }
  if (json) std::printf("%s\n", out.dump(2).c_str());
  return 0;
}
