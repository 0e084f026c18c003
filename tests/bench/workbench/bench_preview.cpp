// The live preview's worker (ui/heatmap_worker.h) stepping through a video frame by frame, as the
// preview does while it plays at a rate the backend keeps up with: each frame is asked for when the
// last one has come back. Run with reading ahead on and off, alternately, and beside them, in the
// same process, the bare loop the worker is built on: VideoFrameReader::read + SearchEngine::heatmap
// of the frame (decode, fit, descriptor, sliding, fusion, upsample one after the other).
//
//   QT_QPA_PLATFORM=offscreen bench_preview PROJECT.reef SEARCH VIDEO [--frames 60] [--rounds 3]
//
// Prints one JSON object: ms per frame (median over rounds) of each, and the worker's stage means.

#include <QCoreApplication>
#include <QEventLoop>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "core/project/project.h"
#include "core/project/search_service.h"
#include "core/search/engine.h"
#include "core/video/frame_source.h"
#include "ui/heatmap_worker.h"

using namespace reef;
using namespace reef::ui;
using Clock = std::chrono::steady_clock;

namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

struct WorkerRun {
  double msPerFrame = 0;
  int readAhead = 0;
  StageTimings mean;
};

WorkerRun runWorker(const QString& project, const QString& search, const QString& video, int frames, bool ahead) {
  HeatmapWorker worker;
  worker.setProject(project);
  worker.setSearch(search);
  worker.setReadAhead(ahead);
  PreviewSource src;
  src.path = video;
  src.kind = QStringLiteral("video");
  int results = 0;
  WorkerRun r;
  QEventLoop loop;  // quits on each result (no polling between frames)
  QObject::connect(&worker, &HeatmapWorker::ready, &worker, [&](const HeatmapFrame& f) {
    ++results;
    loop.quit();
    if (!f.error.isEmpty() || !f.searchMessage.isEmpty()) {
      std::fprintf(stderr, "bench_preview: %s%s\n", qPrintable(f.error), qPrintable(f.searchMessage));
      std::exit(1);
    }
    if (f.frameIndex > 0) {
      r.readAhead += f.readAhead;
      r.mean += f.timings;
    }
  });
  const auto await = [&](int n) {
    while (results < n) loop.exec();
  };
  // Frame 0 opens the project, the backend and the video: not timed.
  worker.request(src, 0);
  await(1);
  const auto t0 = Clock::now();
  for (int i = 1; i < frames; ++i) {
    worker.request(src, i);
    await(i + 1);
  }
  r.msPerFrame = std::chrono::duration<double, std::milli>(Clock::now() - t0).count() / (frames - 1);
  const double n = frames - 1;
  r.mean.decodeMs /= n, r.mean.fitMs /= n, r.mean.descriptorMs /= n;
  r.mean.slidingMs /= n, r.mean.fusionMs /= n, r.mean.upsampleMs /= n;
  return r;
}

double runBare(const std::string& project, const std::string& search, const std::string& video, int frames) {
  auto p = Project::open(project, OpenMode::ReadOnly);
  const SearchSpec spec = loadSearchSpec(*p, search);
  std::shared_ptr<DescriptorBackend> backend = openSearchBackend(*p, spec.model, BackendOptions{});
  SearchEngine engine(backend, describeExemplars(*backend, spec.inputs()), spec.engineSettings());
  VideoFrameReader reader(video);
  cv::Mat frame;
  if (!reader.read(0, frame)) std::exit(1);
  engine.heatmap(frame);
  const auto t0 = Clock::now();
  for (int i = 1; i < frames; ++i) {
    const auto td = Clock::now();
    if (!reader.read(i, frame)) std::exit(1);
    engine.heatmap(frame, std::chrono::duration<double, std::milli>(Clock::now() - td).count());
  }
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count() / (frames - 1);
}

}  // namespace

int main(int argc, char** argv) {
  QCoreApplication app(argc, argv);
  if (argc < 4) {
    std::fprintf(stderr, "usage: bench_preview PROJECT.reef SEARCH VIDEO [--frames 60] [--rounds 3]\n");
    return 2;
  }
  int frames = 60, rounds = 3;
  for (int i = 4; i + 1 < argc; ++i) {
    if (!std::strcmp(argv[i], "--frames")) frames = std::max(3, std::atoi(argv[i + 1]));
    if (!std::strcmp(argv[i], "--rounds")) rounds = std::max(1, std::atoi(argv[i + 1]));
  }
  const QString project = QString::fromLocal8Bit(argv[1]), search = QString::fromLocal8Bit(argv[2]),
                video = QString::fromLocal8Bit(argv[3]);
  std::vector<double> on, off, bare;
  WorkerRun last;
  for (int k = 0; k < rounds; ++k) {
    last = runWorker(project, search, video, frames, true);
    on.push_back(last.msPerFrame);
    off.push_back(runWorker(project, search, video, frames, false).msPerFrame);
    bare.push_back(runBare(argv[1], argv[2], argv[3], frames));
  }
  std::printf(
      "{\"frames\": %d, \"rounds\": %d, \"read_ahead_ms\": %.2f, \"no_read_ahead_ms\": %.2f, \"bare_loop_ms\": %.2f, "
      "\"read_ahead_frames\": %d, \"stages\": %s}\n",
      frames, rounds, median(on), median(off), median(bare), last.readAhead, last.mean.toJson().dump().c_str());
  return 0;
}
