// The reefsearch CLI as a user runs it: exit codes (0 ok, 1 failure with a one-line reason, 2
// usage), --help on every command, --json output, and a small pipeline end to end.

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "core/util/json.h"
#include "core/util/npy.h"
#include "tests/common/temp_dir.h"

namespace {

struct CliRun {
  int code = -1;
  std::string out, err;
};

std::string tempDir() { return reef::scratchDir("reef_cli"); }

CliRun run(const std::string& args) {
  static const std::string dir = tempDir();
  std::string errFile = dir + "/stderr.txt";
  std::string cmd = std::string(REEF_CLI) + " " + args + " 2>" + errFile;
  CliRun r;
  FILE* p = popen(cmd.c_str(), "r");
  std::array<char, 4096> buf{};
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream e(errFile);
  r.err.assign((std::istreambuf_iterator<char>(e)), {});
  return r;
}

}  // namespace

TEST(Cli, ExitCodesAndHelp) {
  EXPECT_EQ(run("").code, 2);
  EXPECT_EQ(run("no-such-command").code, 2);
  CliRun help = run("--help");
  EXPECT_EQ(help.code, 0);
  for (const char* c : {"new", "info", "synth", "demo", "track", "import", "describe", "embed", "weights", "linkage", "cluster",
                        "export", "simulate", "synth-project", "train", "eval", "eval classify", "eval segment",
                        "exemplar", "exemplar add", "exemplar list", "heatmap", "pack", "steer"}) {
    const std::string command(c);
    EXPECT_NE(help.out.find("  " + command.substr(0, command.find(' ')) + " "), std::string::npos) << c;
    CliRun h = run(command + " --help");
    EXPECT_EQ(h.code, 0) << c;
    EXPECT_NE(h.out.find("usage: reefsearch"), std::string::npos) << c;
  }
  CliRun usage = run("info");
  EXPECT_EQ(usage.code, 2);
  EXPECT_NE(usage.err.find("missing PROJECT.reef"), std::string::npos) << usage.err;
  EXPECT_EQ(run("info --bogus x.reef").code, 2);
}

TEST(Cli, EveryBadOptionValueIsAUsageError) {
  const std::string dir = tempDir();
  ASSERT_EQ(run("new " + dir + "/u.reef").code, 0);
  // A bad value exits 2 (usage) in every command, with a message naming the option, and changes nothing.
  for (const std::string& c : {"track " + dir + "/u.reef " + dir + "/none.mp4 --fps -1",
                               "cluster " + dir + "/u.reef --clusters -5",
                               "synth " + dir + "/s --frames -3",
                               "export " + dir + "/u.reef --format nope --out " + dir + "/x",
                               "synth-project " + dir + "/sp.reef --sequences -3"}) {
    CliRun r = run(c);
    EXPECT_EQ(r.code, 2) << c << "\n" << r.err;
    EXPECT_FALSE(r.err.empty()) << c;
  }
  EXPECT_FALSE(std::ifstream(dir + "/sp.reef").good());
  // An option that takes one value, given twice, is refused instead of keeping the last one.
  CliRun twice = run("cluster " + dir + "/u.reef --clusters 5 --clusters 6");
  EXPECT_EQ(twice.code, 2);
  EXPECT_NE(twice.err.find("--clusters given twice"), std::string::npos) << twice.err;
}

// What CLI11 checks for the commands (app/cli/args.h): choices, options that exclude or need each
// other, required options, integer lists, unknown options and values given to flags. Each is a usage
// error (exit 2) naming the option, found before any work.
TEST(Cli, TheParserChecksChoicesGroupsListsAndRequiredOptions) {
  const std::string dir = tempDir();
  ASSERT_EQ(run("new " + dir + "/u.reef").code, 0);
  const std::string p = dir + "/u.reef";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"train " + p + " --mode nope", "--mode expects one of weak, clusters, sequences"},
      {"train " + p + " --precision fp16", "--precision expects one of auto, fp32, bf16"},
      {"train " + p + " --from a --weights random", "excludes"},
      {"train " + p + " --augment --no-augment", "excludes"},
      {"train " + p + " --head-widths 128,0", "--head-widths expects integers in [1, 4096]"},
      {"train " + p + " --head-widths 12x", "--head-widths"},
      {"train " + p + " --head-widths 64 --head-widths 32", "--head-widths given twice"},
      {"linkage " + p, "--out is required"},
      // The core's field-named checks, worded with the flags (TrainOptions' table).
      {"train " + p + " --batch 1", "--batch must be in [2, 1024], got 1"},
      {"train " + p + " --size 100", "--size must be a multiple of 32 in [32, 512], got 100"},
      {"train " + p + " --head-widths 8,8,8,8,8", "--head-widths takes 1 to 4 values, got 5"},
      {"train " + p + " --head-init zeros", "--head-init expects one of auto, identity, random"},
      {"train " + p + " --head-init identity --head-widths 64,64",
       "--head-init identity needs head widths that pass the 48 classic channels through"},
      {"track " + p + " " + dir + "/none.mp4 --fps -1", "--fps must be in (0, 1000], got -1"},
      {"track " + p + " " + dir + "/none.mp4 --scale 2", "--scale must be in [0, 1], got 2"},
      {"track " + p + " " + dir + "/none.mp4 --features 5", "--features must be in [10, 100000], got 5"},
      {"track " + p + " " + dir + "/none.mp4 --encoding gif", "--encoding expects one of jpg, png"},
      {"cluster " + p + " --clusters -5", "--clusters must be >= 0, got -5"},
      {"cluster " + p + " --height -1", "--height must be >= 0, got -1"},
      {"cluster " + p + " --method fast", "--method expects one of auto, exact, micro"},
      {"simulate " + p + " --labels x.csv --target 2", "--target must be in (0, 1], got 2"},
      {"simulate " + p + " --labels x.csv --target 0.5 --loop 0.6", "--loop must be below the target coverage"},
      {"simulate " + p + " --labels x.csv --loop 0.5 --loop-epochs -1", "--loop-epochs must be in [0, 10000], got -1"},
      {"eval classify --patches " + dir + " --shots 1,0", "--shots expects integers in [1, 100000]"},
      {"eval classify --patches " + dir + " --repeats 0", "--repeats must be in [1, 100000], got 0"},
      {"eval classify --patches " + dir + " --batch 0", "--batch must be in [1, 4096], got 0"},
      {"eval classify --patches " + dir + " --mode fast", "--mode expects one of script, channels_last, eager"},
      {"eval segment --images a --masks b --size 100", "--size must be a multiple of 32 in [128, 4096], got 100"},
      {"eval segment --images a --masks b --purity 0.5", "--purity must be in (0.5, 1], got 0.5"},
      {"eval segment --images a --masks b --shots 20000", "--shots expects integers in [1, 10000]"},
      {"eval segment --images a --masks b --train-images c", "--train-images requires --train-masks"},
      {"eval segment --images a --masks b --centre middle", "--centre expects one of frame, none"},
      {"exemplar add " + p + " --file " + dir + "/f.png --box 1,2,3", "--box expects X,Y,W,H"},
      // SynthOptions' and SynthProjectOptions' tables; one size parser (Args::getSize).
      {"synth " + dir + "/s1 --size 64x64", "--size must be in [128, 4096], got 64"},
      {"synth " + dir + "/s1 --size 320x", "--size expects WxH, e.g. 640x480, got '320x'"},
      {"synth " + dir + "/s1 --size 320", "--size expects WxH"},
      {"synth " + dir + "/s1 --seed -1", "--seed must be >= 0, got -1"},
      {"synth " + dir + "/s1 --turbidity 2", "--turbidity must be in [0, 1], got 2"},
      {"demo " + dir + "/d1 --fps 0", "--fps must be in (0, 240], got 0"},
      {"synth-project " + dir + "/sp2.reef --sequences 5 --clusters 10",
       "--clusters must be at most the number of sequences (5), got 10"},
      {"synth-project " + dir + "/sp2.reef --impurity 0.5", "--impurity must be in [0, 0.5), got 0.5"},
      {"describe " + dir + "/f.png --out " + dir + "/f.npy --size 33", "--size 33: sides must be positive multiples of 32"},
      {"describe " + dir + "/f.png --out " + dir + "/f.npy --size 3x3x3", "--size expects N or WxH"},
      // BackendOptions' and EmbedOptions' tables.
      {"embed " + p + " --batch 0", "--batch must be in [1, 4096], got 0"},
      {"embed " + p + " --size 100", "--size must be a multiple of 32 in [32, 1024], got 100"},
      {"embed " + p + " --rule mean-x", "--rule must be a known rule"},
      {"embed " + p + " --mode fast", "--mode expects one of script, channels_last, eager"},
      {"embed " + p + " --backend vgg", "--backend expects one of classic, resnet18"},
      {"embed " + p + " --precision fp16", "--precision expects one of auto, fp32, bf16"},
      {"embed " + p + " --seed -2", "--seed must be >= 0, got -2"},
      {"describe " + dir + "/f.png --out " + dir + "/f.npy --weights w.pth", "--weights applies to the resnet18 backend only"},
      // SearchSettings' table (only what is given changes).
      {"exemplar settings " + p + " --size 500", "--size must be a multiple of 32 in [128, 4096], got 500"},
      {"exemplar settings " + p + " --exemplar-size 1024", "--exemplar-size must be at most the square size (512), got 1024"},
      {"exemplar settings " + p + " --rank-rule log", "--rank-rule expects one of inverse, linear, equal"},
      {"exemplar settings " + p + " --hold 0", "--hold must be > 0, got 0"},
      {"exemplar settings " + p + " --fit stretch", "--fit expects one of letterbox, crop, squash"},
      // Ward's and micro-cluster Ward's tables (linkage checks before reading the input).
      {"linkage " + dir + "/x.npy --out " + dir + "/z.npy --threads -1", "--threads must be in [0, 1024], got -1"},
      {"linkage " + dir + "/x.npy --out " + dir + "/z.npy --micro -5", "--micro must be >= 0, got -5"},
      {"linkage " + dir + "/x.npy --out " + dir + "/z.npy --cell-size 1", "--cell-size must be in [2, 1000000], got 1"},
      {"cluster " + p + " --clusters 3000000000", "--clusters is out of range, got 3000000000"},
      // The tables of export, weights fetch, steer (the runtime and the replay), demo.
      {"export " + p + " --out " + dir + "/e.csv --labelset " + dir + "/l.csv",
       "--with-suggestions, --frames-dir and --labelset go with the coralnet format"},
      {"weights fetch --url file://" + dir + "/w.pth --sha256 12ab", "--sha256 must be 64 hex digits, got '12ab'"},
      {"steer " + dir + "/none.pack --video v.mp4 --max-frames -1", "--max-frames must be >= 0, got -1"},
      {"steer " + dir + "/none.pack --images d --fps 0", "--fps must be in (0, 1000], got 0"},
      {"steer " + dir + "/none.pack --video v.mp4 --hold -2", "--hold must be >= 0, got -2"},
      {"steer " + dir + "/none.pack --video v.mp4 --mode fast", "--mode must be one of script, channels_last, eager, got 'fast'"},
      {"demo " + dir + "/d1 --rebuild=yes", "--rebuild takes no value"},
      {"info " + p + " --bogus", "unknown option --bogus"},
      {"info " + p + " --json=yes", "--json takes no value"},
  };
  for (const auto& [command, message] : cases) {
    CliRun r = run(command);
    EXPECT_EQ(r.code, 2) << command << "\n" << r.err;
    EXPECT_NE(r.err.find(message), std::string::npos) << command << "\n" << r.err;
  }
  // Found while working (exit 1): the core names the field, main words it as the flag.
  CliRun noHash = run("weights fetch --url file://" + dir + "/plain.pth --out " + dir + "/w.pth");
  EXPECT_EQ(noHash.code, 1) << noHash.err;
  EXPECT_NE(noHash.err.find("no checksum to verify (the file name carries no -<hex> part); give --sha256 in full"),
            std::string::npos) << noHash.err;
  // Refused before any work: nothing written.
  EXPECT_FALSE(std::ifstream(dir + "/sp2.reef").good());
  EXPECT_FALSE(std::ifstream(dir + "/s1/reef.avi").good());
  EXPECT_FALSE(std::ifstream(dir + "/d1/demo.reef").good());
  // The help names each option's choices or range with its default.
  CliRun help = run("train --help");
  EXPECT_NE(help.out.find("--mode M\n      weak, clusters or sequences; one of weak, clusters, sequences (default: weak)"),
            std::string::npos) << help.out;
  EXPECT_NE(help.out.find("integers in [1, 4096] separated by commas (default: 128,64)"), std::string::npos) << help.out;
}

TEST(Cli, HeatmapTakesEveryRepeatedExemplar) {
  const std::string dir = tempDir();
  cv::Mat frame(128, 192, CV_8UC3, cv::Scalar(30, 80, 40));
  frame(cv::Rect(0, 0, 64, 64)).setTo(cv::Scalar(200, 40, 40));
  frame(cv::Rect(128, 64, 64, 64)).setTo(cv::Scalar(40, 40, 220));
  cv::imwrite(dir + "/frame.png", frame);
  cv::imwrite(dir + "/a.png", frame(cv::Rect(0, 0, 64, 64)).clone());
  cv::imwrite(dir + "/b.png", frame(cv::Rect(128, 64, 64, 64)).clone());
  CliRun one = run("heatmap --image " + dir + "/frame.png --exemplar " + dir + "/a.png --json");
  CliRun two = run("heatmap --image " + dir + "/frame.png --exemplar " + dir + "/a.png --exemplar " + dir + "/b.png --json");
  ASSERT_EQ(one.code, 0) << one.err;
  ASSERT_EQ(two.code, 0) << two.err;
  EXPECT_NE(one.out.find("\"exemplars\": 1"), std::string::npos) << one.out;
  EXPECT_NE(two.out.find("\"exemplars\": 2"), std::string::npos) << two.out;
}

TEST(Cli, ImportLabelledPatchesAndRefuseBadInput) {
  const std::string dir = tempDir();
  ASSERT_EQ(run("new " + dir + "/p.reef").code, 0);
  // A CoralNet CSV over an image made here.
  {
    cv::Mat img(120, 160, CV_8UC3, cv::Scalar(40, 90, 160));
    cv::imwrite(dir + "/a.png", img);
  }
  std::ofstream(dir + "/bad.csv") << "Name,Row,Label\na.png,60,Coral\n";
  CliRun bad = run("import " + dir + "/p.reef --coralnet " + dir + "/bad.csv --images " + dir);
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.err.find("lacks the column Column"), std::string::npos) << bad.err;
  EXPECT_EQ(std::count(bad.err.begin(), bad.err.end(), '\n'), 1) << bad.err;
  // The core's rules between fields, worded with this command's flags.
  CliRun noImages = run("import " + dir + "/p.reef --coralnet " + dir + "/bad.csv");
  EXPECT_EQ(noImages.code, 2);
  EXPECT_NE(noImages.err.find("--coralnet needs --images (the folder of the annotated images)"), std::string::npos) << noImages.err;
  CliRun two = run("import " + dir + "/p.reef --imagefolder " + dir + " --coralnet " + dir + "/bad.csv");
  EXPECT_EQ(two.code, 2);
  EXPECT_NE(two.err.find("give only one of --imagefolder, --coralnet, --viame or --biigle"), std::string::npos) << two.err;
  CliRun stray = run("import " + dir + "/p.reef --imagefolder " + dir + " --media " + dir);
  EXPECT_EQ(stray.code, 2);
  EXPECT_NE(stray.err.find("--media goes with --viame or --biigle"), std::string::npos) << stray.err;
  EXPECT_EQ(run("import " + dir + "/p.reef --coralnet " + dir + "/bad.csv --images " + dir + " --patch-size 8").code, 2);
  std::ofstream(dir + "/good.csv") << "Name,Row,Column,Label\na.png,60,80,Coral\na.png,50,50,Sand\na.png,2,2,Sand\n";
  CliRun ok = run("import " + dir + "/p.reef --coralnet " + dir + "/good.csv --images " + dir + " --patch-size 64 --json");
  ASSERT_EQ(ok.code, 0) << ok.err;
  const reef::Json j = reef::Json::parse(ok.out, "import --json");
  EXPECT_EQ(j["patches"].asInt(), 2);
  EXPECT_EQ(j["skipped_border"].asInt(), 1);
  EXPECT_EQ(j["per_class"]["Coral"].asInt(), 1);
  CliRun info = run("info " + dir + "/p.reef --json");
  EXPECT_EQ(reef::Json::parse(info.out, "info")["classes"].asInt(), 2);
  // The text a person reads says the same: the classes, how much of the current clustering is in
  // a class, and one line per class with its clusters and sequences.
  CliRun text = run("info " + dir + "/p.reef");
  ASSERT_EQ(text.code, 0) << text.err;
  EXPECT_NE(text.out.find("classes      2\n"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("reviewed, 0 discarded"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("2 of 2 sequences in a class\n"), std::string::npos) << text.out;
  for (const char* cls : {"Coral", "Sand"}) {
    const size_t at = text.out.find(std::string("\n  ") + cls + " ");
    ASSERT_NE(at, std::string::npos) << cls << "\n" << text.out;
    const std::string line = text.out.substr(at + 1, text.out.find('\n', at + 1) - at - 1);
    EXPECT_NE(line.find(" 1 sequences"), std::string::npos) << line;
  }
}

// The user's path from labels to the robot: import, train, follow the hint train prints, and the
// search, its heatmap and its dive pack use the trained model; a model name the project lacks is
// refused before anything is stored.
TEST(Cli, TrainedModelReachesTheSearchAndThePack) {
  const std::string dir = tempDir();
  const std::string p = dir + "/taught.reef";
  std::filesystem::create_directories(dir + "/folder/warm");
  std::filesystem::create_directories(dir + "/folder/cold");
  cv::RNG rng(4);
  for (int i = 0; i < 16; ++i)
    for (const char* cls : {"warm", "cold"}) {
      cv::Mat img(128, 128, CV_8UC3);
      const bool warm = cls[0] == 'w';
      rng.fill(img, cv::RNG::NORMAL, warm ? cv::Scalar(40, 90, 200) : cv::Scalar(200, 120, 40), cv::Scalar::all(30));
      cv::imwrite(dir + "/folder/" + cls + "/" + cls + std::to_string(i) + ".png", img);
    }
  ASSERT_EQ(run("new " + p).code, 0);
  ASSERT_EQ(run("import " + p + " --imagefolder " + dir + "/folder").code, 0);
  CliRun t = run("train " + p + " --epochs 1 --triplets-per-epoch 32 --batch 8 --threads 1 --val-fraction 0.4");
  if (t.code != 0 && t.err.find("needs LibTorch") != std::string::npos) GTEST_SKIP() << t.err;
  ASSERT_EQ(t.code, 0) << t.err;
  const std::string hint = "reefsearch exemplar settings '" + p + "' --model 'weak-head-run1'";
  EXPECT_NE(t.out.find(hint), std::string::npos) << t.out;
  ASSERT_EQ(run("exemplar add " + p + " --patch 1").code, 0);
  CliRun before = run("pack " + p + " --out " + dir + "/before.pack --json");
  ASSERT_EQ(before.code, 0) << before.err;
  EXPECT_EQ(reef::Json::parse(before.out)["model"].asString(), "classic-v1");  // the clustering has no model
  CliRun typo = run("exemplar settings " + p + " --model weak-head-run9");
  EXPECT_EQ(typo.code, 1);
  EXPECT_NE(typo.err.find("weak-head-run1"), std::string::npos) << typo.err;  // names the models there are
  ASSERT_EQ(run("exemplar settings " + p + " --model weak-head-run1").code, 0);
  CliRun after = run("pack " + p + " --out " + dir + "/after.pack --json");
  ASSERT_EQ(after.code, 0) << after.err;
  EXPECT_EQ(reef::Json::parse(after.out)["model"].asString(), "weak-head-run1");
  CliRun heat = run("heatmap --project " + p + " --search default --image " + dir + "/folder/warm/warm0.png --json");
  ASSERT_EQ(heat.code, 0) << heat.err;
  EXPECT_EQ(reef::Json::parse(heat.out)["model"].asString(), "weak-head-run1");
}

TEST(Cli, FailuresSayWhyOnOneLine) {
  std::string dir = tempDir();
  { std::ofstream(dir + "/junk.reef") << std::string(100, 'x'); }
  CliRun r = run("info " + dir + "/junk.reef");
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err.rfind("error: ", 0), 0u) << r.err;
  EXPECT_NE(r.err.find("not a ReefSearch project"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_EQ(run("new " + dir + "/a.reef").code, 0);
  CliRun again = run("new " + dir + "/a.reef");
  EXPECT_EQ(again.code, 1);
  EXPECT_NE(again.err.find("already exists"), std::string::npos);
  CliRun missing = run("track " + dir + "/a.reef " + dir + "/missing.mp4");
  EXPECT_EQ(missing.code, 1);
  EXPECT_NE(missing.err.find("missing.mp4"), std::string::npos) << missing.err;
}

TEST(Cli, PipelineEndToEndWithJson) {
  std::string dir = tempDir();
  ASSERT_EQ(run("synth " + dir + "/s --frames 20 --size 320x240 --seed 5").code, 0);
  ASSERT_EQ(run("new " + dir + "/p.reef").code, 0);
  CliRun t = run("track " + dir + "/p.reef " + dir + "/s/reef.avi --json");
  ASSERT_EQ(t.code, 0) << t.err;
  reef::Json tj = reef::Json::parse(t.out, "track --json");
  EXPECT_GT(tj["sources"][0]["sequences"].asInt(), 0);
  CliRun dup = run("track " + dir + "/p.reef " + dir + "/s/reef.avi --json");
  EXPECT_EQ(dup.code, 0);
  EXPECT_TRUE(reef::Json::parse(dup.out)["sources"][0]["skipped"].asBool());
  ASSERT_EQ(run("embed " + dir + "/p.reef").code, 0);
  CliRun c = run("cluster " + dir + "/p.reef --clusters 5 --json");
  ASSERT_EQ(c.code, 0) << c.err;
  EXPECT_EQ(reef::Json::parse(c.out)["clusters"].asInt(), 5);
  CliRun info = run("info " + dir + "/p.reef --json");
  ASSERT_EQ(info.code, 0);
  reef::Json ij = reef::Json::parse(info.out);
  EXPECT_EQ(ij["sources"].asInt(), 1);
  EXPECT_EQ(ij["clusterings"].asInt(), 1);
  EXPECT_EQ(ij["clusters"].asInt(), 5);
  EXPECT_EQ(ij["embeddings"].asInt(), ij["sequences"].asInt());
  EXPECT_EQ(ij["jobs"].asInt(), 4);  // track twice, embed, cluster
  // linkage on an .npy file: scipy format out.
  std::vector<float> x = {0, 0, 0, 1, 5, 5, 5, 6};
  reef::writeNpyF32(dir + "/x.npy", {4, 2}, x.data());
  ASSERT_EQ(run("linkage " + dir + "/x.npy --out " + dir + "/z.npy").code, 0);
  reef::NpyArray z = reef::readNpy(dir + "/z.npy");
  ASSERT_EQ(z.shape, (std::vector<std::int64_t>{3, 4}));
  EXPECT_DOUBLE_EQ(z.data[2], 1.0);  // the first merge: two points 1 apart
  EXPECT_EQ(run("linkage " + dir + "/x.npy").code, 2);  // --out missing
}
