// bench_embed: speed of the descriptor backends and of embedding a project end to end.
//
//  1. The speed table: resnet18 in each mode (eager NCHW, channels_last, TorchScript frozen and
//     optimised for inference) with 1 and 2 threads: one 512x512 frame (batch 1, ms) and 128x128
//     patches in batches of 16 (patches/s); the classic backend alike. Medians after a warm-up.
//  2. End to end: embedSequences on a project file (given, or a synthetic reef tracked into a
//     temporary project) against the bare batched forward of the same backend on the same patches,
//     already decoded in memory, in the same run, alternating which goes first. Reported: patches/s
//     of each and their ratio (the goal: >= 200 patches/s and >= 0.85x the bare forward).
// Speed does not depend on the weights' values, so resnet18 runs from random initialisation unless
// --weights is given.
//
// usage: bench_embed [--repeats N] [--project P.reef] [--weights FILE] [--no-table] [--no-e2e]
//                    [--rule R] [--threads T] [--batch B]

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "core/embed/classic.h"
#include "core/embed/descriptor.h"
#include "core/embed/resnet18.h"
#include "core/project/embed_service.h"
#include "core/project/import.h"
#include "core/project/project.h"
#include "core/synth/synth.h"
#include "core/util/job.h"

using namespace reef;

namespace {

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

std::vector<cv::Mat> images(int n, int size, int seed) {
  cv::RNG rng(static_cast<std::uint64_t>(seed));
  std::vector<cv::Mat> out;
  for (int i = 0; i < n; ++i) {
    cv::Mat m(size, size, CV_8UC3);
    rng.fill(m, cv::RNG::UNIFORM, 0, 256);
    out.push_back(m);
  }
  return out;
}

// Median seconds of describe(batch) over `repeats` runs after 2 warm-ups.
double timeDescribe(DescriptorBackend& b, const std::vector<cv::Mat>& batch, int repeats) {
  for (int i = 0; i < 2; ++i) b.describe(batch);
  std::vector<double> t;
  for (int i = 0; i < repeats; ++i) {
    double t0 = now();
    b.describe(batch);
    t.push_back(now() - t0);
  }
  return median(t);
}

// Removes the temporary project folder when the benchmark ends.
struct TempDir {
  std::string path;
  ~TempDir() {
    std::error_code ec;
    if (!path.empty()) std::filesystem::remove_all(path, ec);
  }
};
TempDir g_tempDir;

std::string makeSyntheticProject() {
  char tmpl[] = "/tmp/reef_bench_embed_XXXXXX";
  std::string dir = mkdtemp(tmpl);
  g_tempDir.path = dir;
  SynthOptions so;  // 150 frames of 640x480
  SilentJobContext ctx;
  writeSynthDataset(so, dir + "/synth", ctx);
  auto p = Project::create(dir + "/bench.reef");
  importSource(*p, dir + "/synth/reef.avi", ImportOptions{}, ctx);
  return dir + "/bench.reef";
}

}  // namespace

int main(int argc, char** argv) {
  int repeats = 5, threads = 2, batch = 16;
  std::string project, weights = "random", rule = kDefaultSequenceRule;
  bool table = true, e2e = true;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto next = [&] { return i + 1 < argc ? std::string(argv[++i]) : std::string(); };
    if (a == "--repeats") repeats = std::atoi(next().c_str());
    else if (a == "--project") project = next();
    else if (a == "--weights") weights = next();
    else if (a == "--rule") rule = next();
    else if (a == "--threads") threads = std::atoi(next().c_str());
    else if (a == "--batch") batch = std::atoi(next().c_str());
    else if (a == "--no-table") table = false;
    else if (a == "--no-e2e") e2e = false;
    else {
      std::fprintf(stderr, "usage: bench_embed [--repeats N] [--project P.reef] [--weights FILE] [--no-table] "
                           "[--no-e2e] [--rule R] [--threads T] [--batch B]\n");
      return 2;
    }
  }
  try {
    if (table) {
      const auto frame = images(1, 512, 1), patches = images(16, 128, 2);
      std::printf("speed table (%d repeats, medians)\n", repeats);
      std::printf("%-22s %7s %14s %14s\n", "backend", "threads", "512x512 ms", "128 patches/s");
      if (torchAvailable()) {
        for (const char* mode : {"eager", "channels_last", "script"}) {
          for (int t : {1, 2}) {
            ResNet18Options o;
            o.weightsPath = weights == "random" ? "" : weights;
            o.mode = parseResNetMode(mode);
            o.threads = t;
            o.batchSize = 16;
            ResNet18Backend net(o);
            double f = timeDescribe(net, frame, repeats);
            double p = timeDescribe(net, patches, repeats);
            std::printf("resnet18 %-13s %7d %14.1f %14.0f\n", mode, t, 1000 * f, 16 / p);
            std::fflush(stdout);
          }
        }
      }
      for (int t : {1, 2}) {
        ClassicBackend c({t});
        double f = timeDescribe(c, frame, repeats);
        double p = timeDescribe(c, patches, repeats);
        std::printf("%-22s %7d %14.1f %14.0f\n", "classic", t, 1000 * f, 16 / p);
      }
    }
    if (e2e) {
      if (project.empty()) {
        std::printf("building a synthetic project (150 frames 640x480)...\n");
        project = makeSyntheticProject();
      }
      auto p = Project::open(project, OpenMode::ReadWrite);
      std::printf("project %s: %lld sequences, %lld patches\n", project.c_str(),
                  static_cast<long long>(p->db().queryInt("SELECT count(*) FROM sequences")),
                  static_cast<long long>(p->db().queryInt("SELECT count(*) FROM patches")));
      for (const char* backendName : {"resnet18", "classic"}) {
        if (std::string(backendName) == "resnet18" && !torchAvailable()) continue;
        EmbedOptions o;
        o.backend.backend = backendName;
        o.backend.weights = std::string(backendName) == "resnet18" ? weights : "";
        o.backend.threads = threads;
        o.backend.batchSize = batch;
        o.rule = rule;
        auto backend = createBackend(o.backend);
        // The bare forward: the same kind of patches, decoded beforehand.
        std::vector<cv::Mat> bare;
        {
          auto& s = p->db().prepare("SELECT image FROM patches ORDER BY id LIMIT 1024");
          while (s.step()) bare.push_back(cv::imdecode(s.blob(0), cv::IMREAD_COLOR));
          s.reset();
        }
        std::vector<double> e2eRate, bareRate;
        for (int r = 0; r < repeats; ++r) {
          auto runBare = [&] {
            double t0 = now();
            for (std::size_t b = 0; b < bare.size(); b += static_cast<std::size_t>(batch)) {
              std::vector<cv::Mat> chunk(bare.begin() + static_cast<std::ptrdiff_t>(b),
                                         bare.begin() + static_cast<std::ptrdiff_t>(std::min(bare.size(), b + batch)));
              backend->describe(chunk);
            }
            bareRate.push_back(static_cast<double>(bare.size()) / (now() - t0));
          };
          auto runE2e = [&] {
            p->db().exec("DELETE FROM embeddings; DELETE FROM models;");
            SilentJobContext ctx;
            EmbedReport rep = embedSequences(*p, *backend, o, ctx);
            e2eRate.push_back(static_cast<double>(rep.patches) / rep.seconds);
          };
          if (r % 2) {
            runE2e();
            runBare();
          } else {
            runBare();
            runE2e();
          }
          std::printf("  %s run %d: end to end %.0f patches/s, bare forward %.0f patches/s\n", backendName, r,
                      e2eRate.back(), bareRate.back());
          std::fflush(stdout);
        }
        const double e = median(e2eRate), b = median(bareRate);
        std::printf("%s (%s, rule %s, %d threads, batch %d): end to end %.0f patches/s, bare %.0f patches/s, ratio %.3f\n",
                    backendName, backend->modelName().c_str(), rule.c_str(), threads, batch, e, b, e / b);
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
