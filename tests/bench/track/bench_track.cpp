// bench_track: speed of trackSource against the bare pipeline it is built on.
//
// For each clip (default: every *.mp4 of $REEF_SHARED_DATA/brackish, else ../shared/data/brackish
// relative to the source tree) and each repeat, alternating which goes first:
//  (a) bare: cv::VideoCapture, grab() for skipped frames, read() + the same downscale for sampled
//      ones, grey conversion, ORB detectAndCompute, BFMatcher(NORM_HAMMING, crossCheck) against the
//      previous sampled frame;
//  (b) trackSource with default TrackOptions/FrameSourceOptions (sink counts and drops).
// Prints per run: wall seconds, sampled frames per second, x real time (clip duration / wall), and
// per clip the ratio b/a of the median wall times, and of the median process CPU times (steadier
// when other work shares the machine).
//
// usage: bench_track [--repeats N] [--target-fps F] [--downscale D] [--threads T] [clip ...]

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "core/track/tracker.h"
#include "core/util/job.h"
#include "core/video/frame_source.h"

namespace fs = std::filesystem;

namespace {

struct Run {
  double seconds = 0;
  double cpu = 0;  // process CPU seconds (all threads): steadier than wall time on a shared machine
  long long sampled = 0;
  long long matches = 0;
};

double cpuNow() { return double(std::clock()) / CLOCKS_PER_SEC; }

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

Run bare(const std::string& path, double targetFps, double scale) {
  Run r;
  const double t0 = now(), c0 = cpuNow();
  cv::VideoCapture cap(path, cv::CAP_FFMPEG);
  if (!cap.isOpened()) {
    std::fprintf(stderr, "cannot open %s\n", path.c_str());
    std::exit(1);
  }
  const double fps = cap.get(cv::CAP_PROP_FPS);
  const int skip = std::max(1, static_cast<int>(std::lround(fps / targetFps)));
  cv::Ptr<cv::ORB> orb = cv::ORB::create();
  cv::BFMatcher matcher(cv::NORM_HAMMING, true);
  cv::Mat raw, small, gray, desc, prevDesc;
  std::vector<cv::KeyPoint> kps;
  std::vector<cv::DMatch> matches;
  for (long long index = 0;; ++index) {
    if (index % skip != 0) {
      if (!cap.grab()) break;
      continue;
    }
    if (!cap.read(raw)) break;
    if (scale != 1.0) {
      cv::resize(raw, small, cv::Size(cvRound(raw.cols * scale), cvRound(raw.rows * scale)), 0, 0, cv::INTER_AREA);
    } else {
      small = raw;
    }
    cv::cvtColor(small, gray, cv::COLOR_BGR2GRAY);
    kps.clear();
    orb->detectAndCompute(gray, cv::noArray(), kps, desc);
    if (!prevDesc.empty() && !desc.empty()) {
      matcher.match(prevDesc, desc, matches);
      r.matches += static_cast<long long>(matches.size());
    }
    std::swap(prevDesc, desc);
    ++r.sampled;
  }
  r.seconds = now() - t0;
  r.cpu = cpuNow() - c0;
  return r;
}

Run tracked(const std::string& path, double targetFps, double downscale, reef::TrackStats* statsOut) {
  Run r;
  const double t0 = now(), c0 = cpuNow();
  reef::FrameSourceOptions so;
  so.targetFps = targetFps;
  so.downscale = downscale;
  reef::FrameSource source(path, so);
  reef::SilentJobContext ctx;
  long long patches = 0;
  const reef::TrackStats stats =
      reef::trackSource(source, reef::TrackOptions{}, [&](reef::PatchSequence&& s) { patches += s.patches.size(); }, ctx);
  r.seconds = now() - t0;
  r.cpu = cpuNow() - c0;
  r.sampled = stats.framesSampled;
  r.matches = patches;
  if (statsOut) *statsOut = stats;
  return r;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

int main(int argc, char** argv) {
  int repeats = 3;
  double targetFps = 10.0;
  double downscale = 0.0;  // 0 = the default (automatic)
  std::vector<std::string> clips;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--repeats" && i + 1 < argc) {
      repeats = std::max(1, std::atoi(argv[++i]));
    } else if (a == "--target-fps" && i + 1 < argc) {
      targetFps = std::atof(argv[++i]);
    } else if (a == "--downscale" && i + 1 < argc) {
      downscale = std::atof(argv[++i]);
    } else if (a == "--threads" && i + 1 < argc) {
      cv::setNumThreads(std::atoi(argv[++i]));
    } else if (a == "-h" || a == "--help") {
      std::printf("usage: bench_track [--repeats N] [--target-fps F] [--downscale D] [--threads T] [clip ...]\n");
      return 0;
    } else {
      clips.push_back(a);
    }
  }
  if (clips.empty()) {
    const char* env = std::getenv("REEF_SHARED_DATA");
    const fs::path data = env ? fs::path(env) : fs::path(REEF_SOURCE_DIR) / ".." / "shared" / "data";
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(data / "brackish", ec)) {
      if (e.path().extension() == ".mp4") clips.push_back(e.path().string());
    }
    std::sort(clips.begin(), clips.end());
  }
  if (clips.empty()) {
    std::printf("no clips (set REEF_SHARED_DATA or pass clip paths)\n");
    return 0;
  }
  std::printf("OpenCV %s, %d threads, target %.1f fps, %d repeats (alternating order)\n", CV_VERSION,
              cv::getNumThreads(), targetFps, repeats);
  for (const std::string& clip : clips) {
    reef::FrameSourceOptions probeOptions;
    probeOptions.targetFps = targetFps;
    probeOptions.downscale = downscale;
    reef::FrameSource probe(clip, probeOptions);
    const double duration = probe.info().frameCount / probe.info().fps;
    const double scale = probe.scale();
    std::printf("\n%s: %dx%d, %.2f fps, %lld frames (%.1f s), skip %d, downscale %.3f\n",
                fs::path(clip).filename().c_str(), probe.info().width, probe.info().height, probe.info().fps,
                static_cast<long long>(probe.info().frameCount), duration, probe.skip(), scale);
    std::vector<double> ta, tb, ca, cb;
    reef::TrackStats stats;
    for (int r = 0; r < repeats; ++r) {
      Run a, b;
      if (r % 2 == 0) {
        a = bare(clip, targetFps, scale);
        b = tracked(clip, targetFps, downscale, &stats);
      } else {
        b = tracked(clip, targetFps, downscale, &stats);
        a = bare(clip, targetFps, scale);
      }
      ta.push_back(a.seconds);
      tb.push_back(b.seconds);
      ca.push_back(a.cpu);
      cb.push_back(b.cpu);
      std::printf("  run %d  (a) bare  %6.2f s  %6.1f fps  %5.2fx real time | (b) trackSource %6.2f s  %6.1f fps  %5.2fx "
                  "real time | b/a %.3f\n",
                  r + 1, a.seconds, a.sampled / a.seconds, duration / a.seconds, b.seconds, b.sampled / b.seconds,
                  duration / b.seconds, b.seconds / a.seconds);
    }
    const double ma = median(ta), mb = median(tb);
    std::printf("  median (a) %.2f s = %.2fx real time, (b) %.2f s = %.2fx real time, ratio b/a = %.3f\n", ma,
                duration / ma, mb, duration / mb, mb / ma);
    std::printf("  median CPU seconds (all threads): (a) %.2f, (b) %.2f, ratio b/a = %.3f\n", median(ca), median(cb),
                median(cb) / median(ca));
    std::printf("  trackSource: %lld sampled, %lld sequences, %lld random, %lld patches\n",
                static_cast<long long>(stats.framesSampled), static_cast<long long>(stats.sequences),
                static_cast<long long>(stats.randomSequences), static_cast<long long>(stats.patches));
  }
  return 0;
}
