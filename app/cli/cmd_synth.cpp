// synth and demo: the synthetic reef and the demo project.

#include <cstdio>
#include <iostream>
#include <tuple>

#include "app/cli/args.h"
#include "app/cli/options_cli.h"
#include "app/cli/commands.h"
#include "app/cli/progress.h"
#include "core/project/demo.h"
#include "core/project/project.h"
#include "core/synth/synth.h"

namespace reef::cli {

namespace {
// SynthOptions' table plus --size WxH for its width and height.
void declareSynthOptions(Args& args) {
  SynthOptions d;
  declareTable(args, SynthOptions::table());
  args.option("size", "WxH", "frame size", std::to_string(d.width) + "x" + std::to_string(d.height));
}

void synthOptionsFrom(const Args& args, SynthOptions& o) {
  o = readTable(args, SynthOptions::table(), o);
  std::tie(o.width, o.height) = args.getSize("size");
  checkTable(SynthOptions::table(), o, {{"width", "size"}, {"height", "size"}});
}
}  // namespace

int cmdSynth(int argc, char** argv) {
  Args args("synth", "OUT_DIR [--seed S] [--frames N] [--size WxH] [--json]",
            "Writes a procedural underwater reef video with ground truth into OUT_DIR: reef.avi,\n"
            "masks/NNNNNN.png (class id per pixel), camera.csv (true world-to-frame homography per\n"
            "frame), classes.csv and options.json. Deterministic for a given seed.");
  args.positionals("OUT_DIR", 1, 1, "output folder (created if needed)");
  declareSynthOptions(args);
  args.option("json", "", "print the result as JSON");
  if (!args.parse(argc, argv)) return 0;
  SynthOptions o;
  synthOptionsFrom(args, o);
  {
    TerminalProgress progress;
    writeSynthDataset(o, args.positional()[0], progress);
  }
  if (args.has("json")) {
    std::cout << Json::object()
                     .set("dir", args.positional()[0])
                     .set("video", args.positional()[0] + "/reef.avi")
                     .set("frames", o.frames)
                     .set("width", o.width)
                     .set("height", o.height)
                     .set("seed", static_cast<std::int64_t>(o.seed))
                     .dump(2)
              << "\n";
  } else {
    std::printf("wrote %d frames of %dx%d to %s/reef.avi with masks and camera motion\n", o.frames, o.width,
                o.height, args.positional()[0].c_str());
  }
  return 0;
}

int cmdDemo(int argc, char** argv) {
  Args args("demo", "DIR [--rebuild] [--json]",
            "Builds the demo project DIR/demo.reef: a synthetic reef (DIR/synth) run through every\n"
            "stage the engine has. Reuses an existing demo unless --rebuild.");
  args.positionals("DIR", 1, 1, "folder for the demo (created if needed)");
  declareSynthOptions(args);
  declareTable(args, DemoOptions::table(), keysOf(SynthOptions::table()));  // the rest: rebuild
  args.option("json", "", "print the result as JSON");
  if (!args.parse(argc, argv)) return 0;
  DemoOptions o = readTable(args, DemoOptions::table(), DemoOptions{}, keysOf(SynthOptions::table()));
  synthOptionsFrom(args, o.synth);
  DemoResult r;
  {
    TerminalProgress progress;
    r = buildDemo(args.positional()[0], o, progress);
  }
  auto project = Project::open(r.projectPath, OpenMode::ReadOnly);
  if (args.has("json")) {
    std::cout << r.toJson().set("info", project->info().toJson()).dump(2) << "\n";
  } else {
    ProjectInfo i = project->info();
    std::printf("demo project %s: %lld sources, %lld sequences, %lld patches\n", r.projectPath.c_str(),
                static_cast<long long>(i.sources), static_cast<long long>(i.sequences),
                static_cast<long long>(i.patches));
    std::printf("open it with: reefsearch-studio %s\n", r.projectPath.c_str());
  }
  return 0;
}

}  // namespace reef::cli
