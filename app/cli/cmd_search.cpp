// exemplar, heatmap, pack and steer: the search stage (core/project/search_service, core/search).

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "app/cli/args.h"
#include "app/cli/options_cli.h"
#include "app/cli/commands.h"
#include "app/cli/progress.h"
#include "core/embed/descriptor.h"
#include "core/embed/model_blob.h"
#include "core/project/project.h"
#include "core/project/search_service.h"
#include "core/search/engine.h"
#include "core/search/exemplars.h"
#include "core/search/overlay.h"
#include "core/search/pack.h"
#include "core/search/runtime.h"
#include "core/util/error.h"
#include "core/util/fileio.h"
#include "core/util/npy.h"

namespace reef::cli {

namespace {

using Clock = std::chrono::steady_clock;

// --box X,Y,W,H (Args::intList: four integers, the size positive).
cv::Rect boxOf(const Args& args) {
  const auto v = args.getInts("box");
  if (v.size() != 4 || v[2] <= 0 || v[3] <= 0)
    throw UsageError("--box expects X,Y,W,H in frame pixels (e.g. 100,80,128,128), got '" + args.get("box") + "'");
  return {v[0], v[1], v[2], v[3]};
}

long long positiveId(const std::string& s, const char* what) {
  char* end = nullptr;
  long long v = std::strtoll(s.c_str(), &end, 10);
  if (s.empty() || *end || v <= 0) throw UsageError(std::string(what) + " expects a positive integer, got '" + s + "'");
  return v;
}

void declareRuntime(Args& args, const char* precisionDefault = "auto") {
  args.option("threads", "T", "compute threads (0 = all cores)", "0");
  args.option("mode", "M", "resnet18 execution: script (fastest), channels_last or eager", "script");
  args.option("precision", "P",
              std::string("resnet18 arithmetic: auto (bf16 where the CPU has bf16 instructions; here ") +
                  (cpuHasBf16() ? "bf16" : "fp32") + "), fp32 or bf16" +
                  (*precisionDefault ? "" : "; default: what the pack says"),
              precisionDefault);
}

BackendOptions runtimeFrom(const Args& args) {
  BackendOptions o;
  o.threads = static_cast<int>(args.getInt("threads"));
  o.mode = args.get("mode");
  o.precision = args.get("precision");
  o.batchSize = 16;
  try {
    o.check();
  } catch (const Error& e) {
    throw UsageError(e.what());
  }
  return o;
}

void printExemplar(const Exemplar& e) {
  std::string where;
  if (e.origin == ExemplarOrigin::Patch) where = "patch " + std::to_string(e.patchId);
  else if (e.origin == ExemplarOrigin::SourceFrame) where = "source " + std::to_string(e.sourceId);
  else where = e.filePath;
  std::printf("  %2d. id %-5lld %-8s %s frame %lld box %d,%d,%d,%d  weight %g%s%s%s\n", e.rank,
              static_cast<long long>(e.id), exemplarOriginName(e.origin), where.c_str(),
              static_cast<long long>(e.frameIndex), e.box.x, e.box.y, e.box.width, e.box.height, e.weight,
              e.negative ? "  NEGATIVE" : "", e.label.empty() ? "" : "  ", e.label.c_str());
}

int exemplarAdd(int argc, char** argv) {
  Args args("exemplar add",
            "PROJECT.reef (--patch ID | --sequence ID [--all] | --source ID --frame N --box X,Y,W,H | --file PATH "
            "[--frame N] --box X,Y,W,H) [--search NAME] [--negative] [--weight W] [--rank R] [--label L] [--json]",
            "Adds an exemplar to a search: a patch of the project, a sequence's middle patch (--all: every\n"
            "patch), or a box drawn on a frame of one of the project's sources or of any image or video\n"
            "file. Boxes smaller than one descriptor cell (32x32 pixels) are refused; box crops are\n"
            "resized so that the long side is the search's exemplar size (128) and both sides are\n"
            "multiples of 32, and are stored in the project. One transaction.");
  args.positionals("PROJECT.reef", 1, 1, "the project");
  args.option("search", "NAME", "the search", "default");
  args.option("patch", "ID", "a patch id");
  args.option("sequence", "ID", "a sequence id (its middle patch)");
  args.option("all", "", "with --sequence: every patch of the sequence");
  args.option("source", "ID", "a source id of the project (with --frame and --box)");
  args.option("file", "PATH", "any image or video file (with --box; videos with --frame)");
  args.option("frame", "N", "frame index (0-based)", "0");
  args.intList("box", "X,Y,W,H", "box in frame pixels", "", -1000000, 1000000);
  args.option("negative", "", "a negative exemplar (\"not this\")");
  args.option("weight", "W", "user weight (> 0), multiplied with the rank weight", "1");
  args.option("rank", "R", "insert at rank R (default: append)", "0");
  args.option("label", "L", "a label for lists");
  args.option("json", "", "print the new exemplars as JSON");
  if (!args.parse(argc, argv)) return 0;
  const int kinds = args.has("patch") + args.has("sequence") + args.has("source") + args.has("file");
  if (kinds != 1) throw UsageError("give exactly one of --patch, --sequence, --source, --file");
  if ((args.has("source") || args.has("file")) && !args.has("box")) throw UsageError("--box X,Y,W,H is required");
  ExemplarAdd add;
  add.negative = args.has("negative");
  add.weight = args.getDouble("weight");
  add.rank = static_cast<int>(args.getInt("rank"));
  add.label = args.get("label");
  if (!(add.weight > 0)) throw UsageError("--weight must be > 0");
  if (add.rank < 0) throw UsageError("--rank must be >= 1");
  const long long frame = args.getInt("frame");
  if (frame < 0) throw UsageError("--frame must be >= 0");
  auto project = Project::open(args.positional()[0], OpenMode::ReadWrite);
  const std::string search = args.get("search");
  std::vector<std::int64_t> ids;
  if (args.has("patch")) {
    ids.push_back(addPatchExemplar(*project, search, positiveId(args.get("patch"), "--patch"), add));
  } else if (args.has("sequence")) {
    ids = addSequenceExemplars(*project, search, positiveId(args.get("sequence"), "--sequence"), args.has("all"), add);
  } else if (args.has("source")) {
    ids.push_back(addSourceBoxExemplar(*project, search, positiveId(args.get("source"), "--source"), frame,
                                       boxOf(args), add));
  } else {
    ids.push_back(addFileBoxExemplar(*project, search, args.get("file"), frame, boxOf(args), add));
  }
  if (args.has("json")) {
    Json a = Json::array();
    for (auto id : ids) a.push(getExemplar(*project, id).toJson());
    std::cout << Json::object().set("search", search).set("added", a).dump(2) << "\n";
  } else {
    std::printf("search '%s': added %zu exemplar(s)\n", search.c_str(), ids.size());
    for (auto id : ids) printExemplar(getExemplar(*project, id));
  }
  return 0;
}

int exemplarList(int argc, char** argv) {
  Args args("exemplar list", "PROJECT.reef [--search NAME] [--json]",
            "Lists the searches of a project with their settings and exemplars in rank order.");
  args.positionals("PROJECT.reef", 1, 1, "the project");
  args.option("search", "NAME", "only this search");
  args.option("json", "", "print as JSON");
  if (!args.parse(argc, argv)) return 0;
  auto project = Project::open(args.positional()[0], OpenMode::ReadOnly);
  std::vector<std::string> names = args.has("search") ? std::vector<std::string>{args.get("search")}
                                                      : listSearches(*project);
  Json out = Json::array();
  for (const auto& name : names) {
    const SearchSettings s = searchSettings(*project, name);
    const auto list = listExemplars(*project, name);
    const auto w = fusionWeights(list, s.rankRule);
    if (args.has("json")) {
      Json ex = Json::array();
      for (std::size_t i = 0; i < list.size(); ++i) {
        Json e = list[i].toJson();
        e.set("fusion_weight", w[i]);
        ex.push(e);
      }
      out.push(Json::object().set("settings", s.toJson()).set("exemplars", ex));
    } else {
      std::printf("search '%s': %zu exemplar(s); rank rule %s, negative gain %g, fit %s %d, exemplar size %d, model %s, "
                  "hold %g s, centre %s\n",
                  name.c_str(), list.size(), s.rankRule.c_str(), s.negativeGain, fitModeName(s.fit), s.size,
                  s.exemplarSize, s.model.empty() ? "(current clustering's)" : s.model.c_str(), s.holdSeconds,
                  centreName(s.centre));
      for (const auto& e : list) printExemplar(e);
    }
  }
  if (args.has("json")) std::cout << out.dump(2) << "\n";
  return 0;
}

int exemplarEdit(const std::string& verb, int argc, char** argv) {
  const bool move = verb == "move", rm = verb == "rm";
  Args args("exemplar " + verb,
            move ? "PROJECT.reef ID RANK" : rm ? "PROJECT.reef ID..." : "PROJECT.reef ID [--weight W] [--negative yes|no] [--label L]",
            move ? "Moves an exemplar to a rank (1 = first); the others shift. One transaction."
            : rm ? "Removes exemplars; the ranks after them close up. One transaction each."
                 : "Sets an exemplar's weight, negative flag or label. One transaction each.");
  args.positionals(move ? "PROJECT.reef ID RANK" : rm ? "PROJECT.reef ID..." : "PROJECT.reef ID", move ? 3 : 2,
                   move ? 3 : rm ? -1 : 2, "the project and the exemplar id(s)");
  if (!move && !rm) {
    args.option("weight", "W", "user weight (> 0)");
    args.option("negative", "yes|no", "negative exemplar or not");
    args.option("label", "L", "label");
  }
  if (!args.parse(argc, argv)) return 0;
  const auto& pos = args.positional();
  auto project = Project::open(pos[0], OpenMode::ReadWrite);
  if (move) {
    moveExemplar(*project, positiveId(pos[1], "ID"), static_cast<int>(positiveId(pos[2], "RANK")));
  } else if (rm) {
    for (std::size_t i = 1; i < pos.size(); ++i) removeExemplar(*project, positiveId(pos[i], "ID"));
  } else {
    const auto id = positiveId(pos[1], "ID");
    if (!args.has("weight") && !args.has("negative") && !args.has("label"))
      throw UsageError("nothing to set: give --weight, --negative or --label");
    if (args.has("negative") && args.get("negative") != "yes" && args.get("negative") != "no")
      throw UsageError("--negative expects yes or no");
    if (args.has("weight")) {
      const double w = args.getDouble("weight");
      if (!(w > 0)) throw UsageError("--weight must be > 0");
      setExemplarWeight(*project, id, w);
    }
    if (args.has("negative")) setExemplarNegative(*project, id, args.get("negative") == "yes");
    if (args.has("label")) setExemplarLabel(*project, id, args.get("label"));
  }
  return 0;
}

int exemplarSettings(int argc, char** argv) {
  Args args("exemplar settings",
            "PROJECT.reef [--search NAME] [--rank-rule R] [--negative-gain G] [--fit F] [--size N] [--exemplar-size N] "
            "[--model NAME] [--hold S] [--centre frame|none] [--json]",
            "Shows or sets a search's settings (stored in the project).");
  args.positionals("PROJECT.reef", 1, 1, "the project");
  // SearchSettings' table; only what is given changes (so no defaults), --search names the row.
  const auto& table = SearchSettings::table();
  args.option("search", "NAME", table.at("name").help, "default");
  declareTable(args, table, {"name"}, /*withDefaults=*/false);
  args.option("json", "", "print as JSON");
  if (!args.parse(argc, argv)) return 0;
  const bool set = anyGiven(args, table, {"name"});
  auto project = Project::open(args.positional()[0], set ? OpenMode::ReadWrite : OpenMode::ReadOnly);
  SearchSettings s = searchSettings(*project, args.get("search"));
  if (set) {
    s = readTable(args, table, s, {"name"});
    checkTable(table, s);
    setSearchSettings(*project, s);
  }
  if (args.has("json")) {
    std::cout << s.toJson().dump(2) << "\n";
  } else {
    std::printf("search '%s'%s: rank rule %s, negative gain %g, fit %s, size %d, exemplar size %d, model %s, hold %g s, "
                "centre %s\n",
                s.name.c_str(), set ? " (saved)" : "", s.rankRule.c_str(), s.negativeGain, fitModeName(s.fit), s.size,
                s.exemplarSize, s.model.empty() ? "(current clustering's)" : s.model.c_str(), s.holdSeconds,
                centreName(s.centre));
  }
  return 0;
}

struct Median {
  static double of(std::vector<double> v) {
    if (v.empty()) return 0;
    std::sort(v.begin(), v.end());
    return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
  }
};

}  // namespace

int cmdExemplar(int argc, char** argv) {
  const char* usage =
      "usage: reefsearch exemplar add|list|rm|move|set|settings PROJECT.reef ...\n\n"
      "Manages the exemplars of a project's searches (see 'reefsearch exemplar VERB --help'):\n"
      "  add       add a patch, a sequence, or a box on a source frame or any image/video file\n"
      "  list      the searches, their settings and exemplars in rank order\n"
      "  rm        remove exemplars\n"
      "  move      move an exemplar to a rank\n"
      "  set       set an exemplar's weight, negative flag or label\n"
      "  settings  show or set a search's settings (rank rule, negative gain, fit, model, hold time)\n";
  if (argc < 1) throw UsageError("missing VERB (add, list, rm, move, set, settings)");
  const std::string verb = argv[0];
  if (verb == "--help" || verb == "-h") {
    std::cout << usage;
    return 0;
  }
  if (verb == "add") return exemplarAdd(argc - 1, argv + 1);
  if (verb == "list") return exemplarList(argc - 1, argv + 1);
  if (verb == "rm" || verb == "move" || verb == "set") return exemplarEdit(verb, argc - 1, argv + 1);
  if (verb == "settings") return exemplarSettings(argc - 1, argv + 1);
  throw UsageError("unknown verb '" + verb + "' (add, list, rm, move, set, settings)");
}

int cmdHeatmap(int argc, char** argv) {
  Args args("heatmap",
            "(--project P --search NAME | --exemplar IMG...) --image IMG [--out OUT.png] [--npy OUT.npy] [--backend B] "
            "[--weights FILE] [--repeat N] [--json]",
            "Computes the similarity heatmap of one image: the frame fitted to a square (letterbox by\n"
            "default), its descriptor grid, each exemplar's grid slid over it (cosine per window,\n"
            "placed at the true window centre), fused with rank weights minus negatives, upsampled\n"
            "(bilinear) to the image. --out writes a colour overlay (fixed range [0, 1], TURBO map,\n"
            "legend); --npy the float32 H x W map. --repeat runs it N times and reports the median time\n"
            "of each stage (decode, fit, descriptor, sliding, fusion, upsample).\n"
            "--exemplar takes image files (each resized so its long side is 128 and both sides are\n"
            "multiples of 32), ranked in the order given: repeat it (--exemplar a --exemplar b) or\n"
            "give more as plain arguments.");
  args.positionals("IMG...", 0, -1, "more exemplar images (after --exemplar)");
  args.option("project", "P", "a project whose search to use");
  args.option("search", "NAME", "the search of --project", "default");
  args.option("model", "NAME", "with --project: use this model instead of the search's");
  args.repeatable("exemplar", "IMG", "an exemplar image file (without --project)");
  args.option("image", "IMG", "the image to compute the heatmap of");
  args.option("out", "OUT.png", "write the colour overlay");
  args.option("npy", "OUT.npy", "write the float32 map");
  args.option("backend", "B", "without --project: classic or resnet18", "classic");
  args.option("weights", "FILE", "without --project: resnet18 weights ('random' for random init)");
  args.option("seed", "S", "resnet18 random-initialisation seed", "0");
  args.option("rank-rule", "R", "without --project: inverse, linear or equal", "inverse");
  args.option("fit", "F", "without --project: letterbox, crop or squash", "letterbox");
  args.option("centre", "C", "without --project: frame (subtract the frame's mean descriptor) or none (raw cosine)", "frame");
  args.option("repeat", "N", "compute the heatmap N times (timing)", "1");
  declareRuntime(args);
  args.option("json", "", "print the result and per-stage times as JSON");
  if (!args.parse(argc, argv)) return 0;
  if (!args.has("image")) throw UsageError("--image IMG is required");
  if (args.has("project") == args.has("exemplar"))
    throw UsageError("give either --project P [--search NAME] or --exemplar IMG...");
  if (args.has("project") && !args.positional().empty())
    throw UsageError("unexpected argument " + args.positional().front() + " (exemplars come from the project)");
  const long long repeat = args.getInt("repeat");
  if (repeat < 1 || repeat > 100000) throw UsageError("--repeat must be in [1, 100000]");
  BackendOptions runtime = runtimeFrom(args);
  runtime.batchSize = 1;

  std::unique_ptr<SearchEngine> engine;
  std::string model;
  {
    TerminalProgress progress(args.has("json"));
    if (args.has("project")) {
      auto project = Project::open(args.get("project"), OpenMode::ReadOnly);
      engine = openSearchEngine(*project, args.get("search"), runtime, args.get("model"), &progress);
    } else {
      BackendOptions bo = runtime;
      bo.backend = args.get("backend");
      bo.weights = args.get("weights");
      bo.randomSeed = static_cast<std::uint64_t>(args.getInt("seed"));
      try {
        bo.check();
      } catch (const Error& e) {
        throw UsageError(e.what());
      }
      std::vector<std::string> files = args.getAll("exemplar");
      for (const auto& p : args.positional()) files.push_back(p);
      std::vector<Exemplar> ranks(files.size());
      for (std::size_t i = 0; i < files.size(); ++i) ranks[i].rank = static_cast<int>(i + 1);
      std::vector<double> weights;
      try {
        weights = fusionWeights(ranks, args.get("rank-rule"));
      } catch (const Error& e) {
        throw UsageError(e.what());
      }
      std::vector<ExemplarInput> inputs;
      for (std::size_t i = 0; i < files.size(); ++i) {
        cv::Mat img = readImageFile(files[i]);
        try {
          inputs.push_back({exemplarImage(img), weights[i], false, files[i]});
        } catch (const Error& e) {
          REEF_FAIL(files[i], ": ", e.what());
        }
      }
      std::shared_ptr<DescriptorBackend> backend = createBackend(bo, &progress);
      EngineSettings es;
      try {
        es.fit = parseFitMode(args.get("fit"));
        es.centre = parseCentre(args.get("centre"));
      } catch (const Error& e) {
        throw UsageError(e.what());
      }
      engine = std::make_unique<SearchEngine>(backend, describeExemplars(*backend, inputs), es);
    }
    model = engine->backend().modelName();
  }
  const std::string image = args.get("image");
  HeatmapResult r;
  std::vector<StageTimings> times;
  for (long long i = 0; i < repeat; ++i) {
    r = engine->heatmapFile(image);
    times.push_back(r.timings);
  }
  cv::Mat frame = readImageFile(image);
  if (args.has("npy"))
    writeNpyF32(args.get("npy"), {r.map.rows, r.map.cols}, reinterpret_cast<const float*>(r.map.data));
  if (args.has("out")) {
    const std::string out = args.get("out");
    bool ok = false;
    try {
      ok = cv::imwrite(out, heatmapOverlay(frame, r.map));
    } catch (const cv::Exception&) {
      ok = false;
    }
    REEF_CHECK(ok, out, ": cannot write the overlay image (unknown extension or folder not writable?)");
  }
  auto med = [&](double StageTimings::*f) {
    std::vector<double> v;
    for (const auto& t : times) v.push_back(t.*f);
    return Median::of(v);
  };
  StageTimings m;
  m.decodeMs = med(&StageTimings::decodeMs);
  m.fitMs = med(&StageTimings::fitMs);
  m.descriptorMs = med(&StageTimings::descriptorMs);
  m.slidingMs = med(&StageTimings::slidingMs);
  m.upsampleMs = med(&StageTimings::upsampleMs);
  m.fusionMs = med(&StageTimings::fusionMs);
  std::vector<double> totals;
  for (const auto& t : times) totals.push_back(t.totalMs());
  const double medianTotal = Median::of(totals);
  double lo, hi;
  cv::Point peak;
  cv::minMaxLoc(r.map, &lo, &hi, nullptr, &peak);
  if (args.has("json")) {
    Json frames = Json::array();
    for (const auto& t : times) frames.push(t.toJson());
    Json j = Json::object();
    j.set("image", image).set("width", frame.cols).set("height", frame.rows).set("model", model);
    j.set("exemplars", static_cast<std::int64_t>(engine->exemplars().size()));
    j.set("engine", engine->settings().toJson());
    j.set("min", lo).set("max", hi).set("peak", Json::array().push(peak.x).push(peak.y));
    j.set("repeat", static_cast<std::int64_t>(repeat)).set("frames", frames);
    Json mj = m.toJson();
    mj.set("total_ms", medianTotal);
    j.set("median_ms", mj).set("hz", medianTotal > 0 ? 1000.0 / medianTotal : 0.0);
    if (args.has("out")) j.set("out", args.get("out"));
    if (args.has("npy")) j.set("npy", args.get("npy"));
    std::cout << j.dump(2) << "\n";
  } else {
    std::printf("%s: %dx%d, %zu exemplar(s), model %s; heatmap in [%.3f, %.3f], peak at (%d, %d)\n", image.c_str(),
                frame.cols, frame.rows, engine->exemplars().size(), model.c_str(), lo, hi, peak.x, peak.y);
    std::printf("  median of %lld: %.1f ms (decode %.1f, fit %.1f, descriptor %.1f, sliding %.2f, fusion %.2f, "
                "upsample %.2f)\n",
                repeat, medianTotal, m.decodeMs, m.fitMs, m.descriptorMs, m.slidingMs, m.fusionMs, m.upsampleMs);
  }
  return 0;
}

int cmdPack(int argc, char** argv) {
  Args args("pack", "PROJECT.reef --out PACK [--search NAME] [--model NAME] [--json]",
            "Writes a dive pack: one self-contained file with the model (weights included), the search's\n"
            "exemplar descriptors and fusion weights, the heatmap and steering parameters, a format\n"
            "version and a SHA-256 checksum. 'reefsearch steer PACK' (or the runtime library) needs\n"
            "nothing else.");
  args.positionals("PROJECT.reef", 1, 1, "the project");
  args.option("out", "PACK", "the pack file to write");
  args.option("search", "NAME", "the search", "default");
  args.option("model", "NAME", "use this model instead of the search's");
  declareRuntime(args);
  args.option("json", "", "print a summary as JSON");
  if (!args.parse(argc, argv)) return 0;
  if (!args.has("out")) throw UsageError("--out PACK is required");
  BackendOptions runtime = runtimeFrom(args);
  auto project = Project::open(args.positional()[0], OpenMode::ReadOnly);
  DivePack pack;
  {
    TerminalProgress progress(args.has("json"));
    pack = makeDivePack(*project, args.get("search"), args.get("model"), runtime, &progress);
  }
  const std::string bytes = serializePack(pack);
  writeFileAtomic(args.get("out"), bytes);
  if (args.has("json")) {
    Json j = packSummary(pack);
    j.set("out", args.get("out")).set("bytes", static_cast<std::int64_t>(bytes.size()));
    std::cout << j.dump(2) << "\n";
  } else {
    std::printf("%s: search '%s', model %s, %zu exemplar(s), %zu bytes\n", args.get("out").c_str(), pack.search.c_str(),
                pack.model.name.c_str(), pack.exemplars.size(), bytes.size());
  }
  return 0;
}

int cmdSteer(int argc, char** argv) {
  Args args("steer", "PACK (--video V | --images DIR) [--out decisions.csv] [--overlay out.avi] [--hold S] [--json]",
            "Replays the robot's steering over a video or an image folder, from the dive pack alone:\n"
            "each evaluated frame's heatmap is split into three equal-area vertical regions and the\n"
            "highest sum gives the roll (left, none, right), held for the pack's hold time (10 s by\n"
            "default) before the next decision. Writes a CSV (frame,time,left,centre,right,evaluated,\n"
            "decision) and optionally an overlay video (.avi MJPG; .mp4 needs an MPEG-4 encoder).");
  args.positionals("PACK", 1, 1, "the dive pack");
  args.option("video", "V", "a video file");
  args.option("images", "DIR", "a folder of images (natural order)");
  declareTable(args, ReplayOptions::table());
  declareRuntime(args, "");
  declareTable(args, RuntimeOptions::table(), {"threads", "mode", "precision"});  // the rest: --hold
  args.option("json", "", "print the report as JSON");
  if (!args.parse(argc, argv)) return 0;
  if (args.has("video") == args.has("images")) throw UsageError("give either --video V or --images DIR");
  RuntimeOptions ro = readTable(args, RuntimeOptions::table());
  checkTable(RuntimeOptions::table(), ro);
  const ReplayOptions o = readTable(args, ReplayOptions::table());
  checkTable(ReplayOptions::table(), o);
  auto runtime = DiveRuntime::load(args.positional()[0], ro);
  ReplayReport rep;
  {
    TerminalProgress progress(args.has("json"));
    installInterruptHandler(&progress);
    try {
      rep = replay(*runtime, args.has("video") ? args.get("video") : args.get("images"), o, progress);
    } catch (...) {
      installInterruptHandler(nullptr);
      throw;
    }
    installInterruptHandler(nullptr);
    progress.finish();
  }
  if (args.has("json")) {
    Json j = rep.toJson();
    if (!o.csvPath.empty()) j.set("out", o.csvPath);
    if (!o.overlayPath.empty()) j.set("overlay", o.overlayPath);
    std::cout << j.dump(2) << "\n";
  } else {
    std::printf("%s: %lld frames, %lld decisions (left %lld, none %lld, right %lld)%s; %.1f ms per evaluated frame\n",
                rep.source.c_str(), static_cast<long long>(rep.frames), static_cast<long long>(rep.evaluated),
                static_cast<long long>(rep.left), static_cast<long long>(rep.none), static_cast<long long>(rep.right),
                rep.truncated ? " [the video ended early]" : "", rep.meanTimings.totalMs());
  }
  return 0;
}

}  // namespace reef::cli
