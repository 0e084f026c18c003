// The describe / embed / weights commands, run as a program (REEF_EMBED_CLI): exit codes, messages,
// and that a failure writes nothing.

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>

#include "core/embed/classic.h"
#include "core/embed/resnet18.h"
#include "core/embed/sha256.h"
#include "core/project/import.h"
#include "core/project/project.h"
#include "core/synth/synth.h"
#include "core/util/fileio.h"
#include "core/util/job.h"
#include "core/util/npy.h"
#include "reference.h"
#include "tests/common/model_fixture.h"

using namespace reef;

namespace {

struct Result {
  int code = -1;
  std::string output;  // stdout and stderr
};

Result run(const std::string& args) {
  Result r;
  std::string cmd = std::string(REEF_EMBED_CLI) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf{};
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.output.append(buf.data(), n);
  int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

std::string refPath(const std::string& name) { return test::referenceDir() + "/" + name; }

}  // namespace

TEST(EmbedCli, DescribeClassicWritesTheGrids) {
  const std::string dir = test::makeTempDir("embed_cli");
  cv::Mat a(128, 96, CV_8UC3), b(128, 96, CV_8UC3);
  cv::randu(a, 0, 255);
  cv::randu(b, 0, 255);
  cv::imwrite(dir + "/a.png", a);
  cv::imwrite(dir + "/b.png", b);
  Result r = run("describe " + dir + "/a.png " + dir + "/b.png --backend classic --out " + dir + "/d.npy");
  ASSERT_EQ(r.code, 0) << r.output;
  NpyArray d = readNpy(dir + "/d.npy");
  EXPECT_EQ(d.dtype, "<f4");
  EXPECT_EQ(d.shape, (std::vector<std::int64_t>{2, kClassicChannels, 4, 3}));
  std::vector<float> want(static_cast<size_t>(kClassicChannels) * 12);
  classicDescribe(b, want.data());
  for (size_t i = 0; i < want.size(); ++i) ASSERT_EQ(static_cast<float>(d.data[want.size() + i]), want[i]);

  // --size resizes; multiples of 32 only.
  r = run("describe " + dir + "/a.png --backend classic --size 64 --out " + dir + "/s.npy");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(readNpy(dir + "/s.npy").shape, (std::vector<std::int64_t>{1, kClassicChannels, 2, 2}));
  r = run("describe " + dir + "/a.png --backend classic --size 100 --out " + dir + "/x.npy");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("multiples of 32"), std::string::npos) << r.output;
}

// describe --model: the descriptor of a project's model, here a classic head stored as a trained
// one is (safetensors weights in its models row), equals the head applied to the classic grid.
TEST(EmbedCli, DescribeWithAProjectModelAppliesItsHead) {
  const std::string dir = test::makeTempDir("embed_cli_model");
  cv::Mat a(128, 96, CV_8UC3);
  cv::randu(a, 0, 255);
  cv::imwrite(dir + "/a.png", a);
  const ClassicHead head = test::randomClassicHead(3);
  const std::string project = dir + "/p.reef";
  test::insertClassicHeadModel(Project::create(project)->db(), "taught", head);
  Result r = run("describe " + dir + "/a.png --model " + project + ":taught --out " + dir + "/m.npy --json");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("\"model\": \"taught\""), std::string::npos) << r.output;
  NpyArray d = readNpy(dir + "/m.npy");
  ASSERT_EQ(d.shape, (std::vector<std::int64_t>{1, 8, 4, 3}));
  std::vector<float> grid(static_cast<size_t>(kClassicChannels) * 12), want(8 * 12);
  classicDescribe(a, grid.data());
  head.apply(grid.data(), 12, want.data());
  double worst = 0;
  for (size_t i = 0; i < want.size(); ++i) worst = std::max(worst, std::abs(static_cast<double>(d.data[i]) - want[i]));
  EXPECT_LT(worst, 1e-4);
  EXPECT_GT(std::abs(want[0] - grid[0]), 1e-3);  // the head changed the values
  // A centre-weighted head: describe writes patch descriptors, so its cells carry sqrt(a).
  ClassicHead centred = head;
  centred.centreSigma = 0.375;
  test::insertClassicHeadModel(Project::open(project)->db(), "centred", centred);
  r = run("describe " + dir + "/a.png --model " + project + ":centred --out " + dir + "/c.npy");
  ASSERT_EQ(r.code, 0) << r.output;
  NpyArray dc = readNpy(dir + "/c.npy");
  const std::vector<float> a4x3 = centreWeights(0.375, 4, 3);
  worst = 0;
  for (size_t i = 0; i < want.size(); ++i)
    worst = std::max(worst, std::abs(static_cast<double>(dc.data[i]) - want[i] * std::sqrt(a4x3[i % 12])));
  EXPECT_LT(worst, 1e-4);
  EXPECT_LT(a4x3[0], 0.9f);  // a corner weighs less
  // --raw: the unweighted grid, the one a heatmap slides over.
  r = run("describe " + dir + "/a.png --model " + project + ":centred --raw --out " + dir + "/r.npy");
  ASSERT_EQ(r.code, 0) << r.output;
  NpyArray dr = readNpy(dir + "/r.npy");
  worst = 0;
  for (size_t i = 0; i < want.size(); ++i) worst = std::max(worst, std::abs(static_cast<double>(dr.data[i]) - want[i]));
  EXPECT_LT(worst, 1e-4);

  // The model's own backend: --backend is refused; an unknown model lists the project's; nothing written.
  r = run("describe " + dir + "/a.png --model " + project + ":taught --backend classic --out " + dir + "/x.npy");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("drop --backend"), std::string::npos) << r.output;
  r = run("describe " + dir + "/a.png --model " + project + ":nope --out " + dir + "/x.npy");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("taught"), std::string::npos) << r.output;
  r = run("describe " + dir + "/a.png --model " + dir + "/missing.reef --out " + dir + "/x.npy");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_FALSE(pathExists(dir + "/x.npy"));
}

TEST(EmbedCli, DescribeBadInputWritesNothing) {
  const std::string dir = test::makeTempDir("embed_cli_bad");
  cv::Mat odd(100, 100, CV_8UC3, cv::Scalar(1, 2, 3)), ok(128, 128, CV_8UC3, cv::Scalar(1, 2, 3));
  cv::imwrite(dir + "/odd.png", odd);
  cv::imwrite(dir + "/ok.png", ok);
  writeFileAtomic(dir + "/broken.jpg", "\xff\xd8\xff\xe0 truncated jpeg");
  Result r = run("describe " + dir + "/odd.png --backend classic --out " + dir + "/o.npy");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("not a multiple of 32"), std::string::npos) << r.output;
  r = run("describe " + dir + "/ok.png " + dir + "/broken.jpg --backend classic --out " + dir + "/o.npy");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("broken.jpg: cannot read or decode"), std::string::npos) << r.output;
  r = run("describe " + dir + "/ok.png " + dir + "/odd.png --backend classic --out " + dir + "/o.npy");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("--size"), std::string::npos) << r.output;
  EXPECT_FALSE(pathExists(dir + "/o.npy"));
  r = run("describe " + dir + "/ok.png --backend vgg --out " + dir + "/o.npy");
  EXPECT_EQ(r.code, 2) << r.output;
  r = run("describe " + dir + "/ok.png --backend classic");
  EXPECT_EQ(r.code, 2) << r.output;
}

TEST(EmbedCli, DescribeResNet18MatchesTorchvision) {
  if (!torchAvailable()) GTEST_SKIP() << "built without LibTorch";
  REEF_NEED_REFERENCE();
  const std::string dir = test::makeTempDir("embed_cli_r18");
  std::vector<cv::Mat> images = test::loadImages(refPath("input_p128.npy"));
  std::string files;
  for (size_t i = 0; i < images.size(); ++i) {
    std::string f = dir + "/p" + std::to_string(i) + ".png";
    cv::imwrite(f, images[i]);
    files += f + " ";
  }
  for (const char* weights : {"resnet18_random.pth", "resnet18_random.safetensors"}) {
    Result r = run("describe " + files + "--backend resnet18 --precision fp32 --weights " + refPath(weights) + " --out " +
                   dir + "/d.npy --json");
    ASSERT_EQ(r.code, 0) << r.output;
    NpyArray got = readNpy(dir + "/d.npy"), want = readNpy(refPath("layer4_p128.npy"));
    ASSERT_EQ(got.shape, want.shape);
    double diff = 0;
    for (size_t i = 0; i < got.data.size(); ++i) diff = std::max(diff, std::fabs(got.data[i] - want.data[i]));
    EXPECT_LE(diff, 1e-4) << weights;
  }
  // bf16 (what --precision auto runs on a CPU with bf16 instructions) against torchvision's fp32:
  // every image's descriptor within cosine 0.999.
  if (cpuHasBf16()) {
    Result r = run("describe " + files + "--backend resnet18 --precision bf16 --weights " +
                   refPath("resnet18_random.safetensors") + " --out " + dir + "/b.npy");
    ASSERT_EQ(r.code, 0) << r.output;
    NpyArray got = readNpy(dir + "/b.npy"), want = readNpy(refPath("layer4_p128.npy"));
    ASSERT_EQ(got.shape, want.shape);
    const std::size_t per = got.data.size() / static_cast<std::size_t>(got.shape[0]);
    for (std::int64_t i = 0; i < got.shape[0]; ++i) {
      double dot = 0, na = 0, nb = 0;
      for (std::size_t k = static_cast<std::size_t>(i) * per; k < static_cast<std::size_t>(i + 1) * per; ++k)
        dot += got.data[k] * want.data[k], na += got.data[k] * got.data[k], nb += want.data[k] * want.data[k];
      EXPECT_GE(dot / std::sqrt(na * nb), 0.999) << "image " << i;
    }
  }
  // Random weights: it works, and says so loudly.
  Result r = run("describe " + files + "--backend resnet18 --weights random --out " + dir + "/r.npy");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("RANDOMLY INITIALISED"), std::string::npos) << r.output;
  // Wrong architecture: refused, nothing written.
  r = run("describe " + files + "--backend resnet18 --weights " + refPath("resnet34_random.pth") + " --out " + dir + "/w.npy");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("resnet34"), std::string::npos) << r.output;
  EXPECT_FALSE(pathExists(dir + "/w.npy"));
}

TEST(EmbedCli, WeightsFetchAndCheck) {
  REEF_NEED_REFERENCE();
  const std::string dir = test::makeTempDir("embed_cli_fetch");
  const std::string bytes = readFile(refPath("resnet18_random.pth"));
  const std::string sha = sha256Hex(bytes);
  const std::string named = dir + "/resnet18-" + sha.substr(0, 8) + ".pth";
  writeFileAtomic(named, bytes);
  Result r = run("weights fetch --url file://" + named + " --out " + dir + "/got.pth");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find(sha), std::string::npos) << r.output;
  EXPECT_EQ(sha256File(dir + "/got.pth"), sha);

  std::string bad = bytes;
  bad[1000] ^= 0x20;
  ::mkdir((dir + "/bad").c_str(), 0755);
  writeFileAtomic(dir + "/bad/resnet18-" + sha.substr(0, 8) + ".pth", bad);
  r = run("weights fetch --url file://" + dir + "/bad/resnet18-" + sha.substr(0, 8) + ".pth --out " + dir + "/bad.pth");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("checksum mismatch"), std::string::npos) << r.output;
  EXPECT_FALSE(pathExists(dir + "/bad.pth"));

  r = run("weights check " + named);
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("valid resnet18"), std::string::npos) << r.output;
  r = run("weights check " + refPath("resnet34_random.pth"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("resnet34"), std::string::npos) << r.output;
  r = run("weights frobnicate");
  EXPECT_EQ(r.code, 2);
}

TEST(EmbedCli, EmbedProjectIsResumable) {
  const std::string dir = test::makeTempDir("embed_cli_proj");
  SynthOptions so;
  so.frames = 20;
  so.width = 320;
  so.height = 240;
  SilentJobContext ctx;
  writeSynthDataset(so, dir + "/synth", ctx);
  {
    auto p = Project::create(dir + "/p.reef");
    importSource(*p, dir + "/synth/reef.avi", ImportOptions{}, ctx);
  }
  Result r = run("embed " + dir + "/p.reef --backend classic --json");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("\"model\": \"classic-v1\""), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("\"embedded\": 0,"), std::string::npos) << r.output;
  r = run("embed " + dir + "/p.reef --backend classic --json");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("\"embedded\": 0,"), std::string::npos) << r.output;
  r = run("embed " + dir + "/p.reef --backend classic --rule first");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("--rule"), std::string::npos) << r.output;
  r = run("embed " + dir + "/p.reef --rule median");
  EXPECT_EQ(r.code, 2) << r.output;
  auto p = Project::open(dir + "/p.reef", OpenMode::ReadOnly);
  EXPECT_EQ(p->db().queryInt("SELECT count(*) FROM jobs WHERE kind = 'embed' AND status = 'done'"), 2);
}
