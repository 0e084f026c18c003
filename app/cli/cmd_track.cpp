// track: ORB patch sequences from videos and image folders, into the project.

#include <cstdio>
#include <iostream>

#include "app/cli/args.h"
#include "app/cli/commands.h"
#include "app/cli/progress.h"
#include "core/project/import.h"
#include "core/project/project.h"

namespace reef::cli {

int cmdTrack(int argc, char** argv) {
  ImportOptions d;
  Args args("track",
            "PROJECT.reef SOURCE... [--fps F] [--scale S] [--features N] [--best K] [--max-distance D]\n"
            "       [--random-per-frame R] [--max-frames M] [--replace] [--json]",
            "Tracks ORB keypoints through each video file or image folder and stores 128x128 patch\n"
            "sequences (plus random patches where keypoints are sparse) in the project. One\n"
            "transaction per source: Ctrl-C or a failure keeps the sources already finished.");
  args.positionals("PROJECT.reef SOURCE...", 2, -1, "the project, then video files or image folders");
  args.option("fps", "F", "sampling rate in frames per second", "10");
  args.option("scale", "S", "downscale factor before detection in (0,1]; 0 = automatic (long side <= 1280)", "0");
  args.option("features", "N", "ORB keypoints per frame", std::to_string(d.track.orbFeatures));
  args.option("best", "K", "best matches kept per frame", std::to_string(d.track.maxMatches));
  args.option("max-distance", "D", "largest Hamming distance of a match (of 256 bits)", std::to_string(d.track.maxDistance));
  args.option("random-per-frame", "R", "random patches per sampled frame where keypoints are sparse",
              std::to_string(d.track.randomPerFrame));
  args.option("max-frames", "M", "at most this many sampled frames per source (0 = all)", "0");
  args.option("no-ransac", "", "keep matches inconsistent with the frame-to-frame motion (as the paper did)");
  args.option("encoding", "E", "patch image encoding: jpg (quality 95) or png", d.encoding);
  args.option("replace", "", "track a source again that the project already has");
  args.option("json", "", "print the results as JSON");
  if (!args.parse(argc, argv)) return 0;

  ImportOptions o;
  o.frames.targetFps = args.getDouble("fps");
  o.frames.downscale = args.getDouble("scale");
  o.frames.maxFrames = args.getInt("max-frames");
  o.track.orbFeatures = static_cast<int>(args.getInt("features"));
  o.track.maxMatches = static_cast<int>(args.getInt("best"));
  o.track.maxDistance = static_cast<int>(args.getInt("max-distance"));
  o.track.randomPerFrame = static_cast<int>(args.getInt("random-per-frame"));
  o.track.ransac = !args.has("no-ransac");
  o.encoding = args.get("encoding");
  o.replace = args.has("replace");
  o.check();

  const auto& pos = args.positional();
  auto project = Project::open(pos[0], OpenMode::ReadWrite);
  Json results = Json::array();
  bool json = args.has("json");
  int failures = 0;
  for (size_t i = 1; i < pos.size(); ++i) {
    ImportReport r;
    try {
      TerminalProgress progress;
      runRecordedJob(*project, "track", o.toJson().set("source", pos[i]),
                     [&] { r = importSource(*project, pos[i], o, progress); });
    } catch (const Cancelled&) {
      throw;
    } catch (const std::exception& e) {
      // A bad source never stops the others; report it and exit 1 at the end.
      std::fprintf(stderr, "error: %s\n", e.what());
      ++failures;
      continue;
    }
    results.push(r.toJson());
    if (json) continue;
    if (r.skipped) {
      std::printf("%s: already in the project, skipped (use --replace)\n", r.path.c_str());
      continue;
    }
    const double videoSeconds = r.info.fps > 0 ? r.stats.framesRead / r.info.fps : 0;
    std::printf("%s%s\n", r.path.c_str(), r.replaced ? " (replaced)" : "");
    std::printf("  frames read %lld, sampled %lld%s\n", static_cast<long long>(r.stats.framesRead),
                static_cast<long long>(r.stats.framesSampled), r.truncated ? " (video ended early)" : "");
    std::printf("  sequences %lld tracked + %lld random, patches %lld\n", static_cast<long long>(r.stats.sequences),
                static_cast<long long>(r.stats.randomSequences), static_cast<long long>(r.stats.patches));
    std::printf("  length histogram:");
    for (auto& [len, count] : r.stats.lengthHistogram) std::printf(" %d:%lld", len, static_cast<long long>(count));
    std::printf("\n  %.1f s, %.1f sampled frames/s, %.1fx real time\n", r.stats.seconds,
                r.stats.seconds > 0 ? r.stats.framesSampled / r.stats.seconds : 0.0,
                r.stats.seconds > 0 ? videoSeconds / r.stats.seconds : 0.0);
  }
  if (json) std::cout << Json::object().set("sources", results).set("info", project->info().toJson()).dump(2) << "\n";
  return failures ? 1 : 0;
}

}  // namespace reef::cli
