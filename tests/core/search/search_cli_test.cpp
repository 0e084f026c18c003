// exemplar, heatmap, pack and steer run as a program (REEF_SEARCH_CLI): exit codes, one-line
// messages, JSON, and that the project path and the exemplar-file path give the same map.
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include <algorithm>
#include <array>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "core/project/project.h"
#include "core/project/search_service.h"
#include "core/util/error.h"
#include "core/util/fileio.h"
#include "core/util/json.h"
#include "core/util/npy.h"
#include "search_test_util.h"

namespace reef {
namespace {

struct Result {
  int code = -1;
  std::string out, err;
};

Result run(const std::string& args) {
  static const std::string errFile = test::tempDir("cli_err") + "/stderr.txt";
  Result r;
  std::string cmd = std::string(REEF_SEARCH_CLI) + " " + args + " 2>" + errFile;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf{};
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.err = readFile(errFile);
  return r;
}

class SearchCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = test::tempDir("cli");
    patch = dir + "/odd.png";
    cv::imwrite(patch, test::oddPatch());
    frame = dir + "/frame.png";
    cv::Mat f = test::seabed({300, 300}, {480, 360});
    test::oddPatch().copyTo(f(cv::Rect(300, 150, 128, 128)));
    cv::imwrite(frame, f);
    project = dir + "/p.reef";
    Project::create(project);
  }
  std::string dir, patch, frame, project;
};

TEST_F(SearchCli, HeatmapFromExemplarFilesWritesPngNpyAndStageTimes) {
  Result r = run("heatmap --exemplar " + patch + " --image " + frame + " --out " + dir + "/o.png --npy " + dir +
                 "/m.npy --repeat 2 --threads 1 --json");
  ASSERT_EQ(r.code, 0) << r.err;
  Json j = Json::parse(r.out);
  EXPECT_EQ(j["width"].asInt(), 480);
  EXPECT_EQ(j["exemplars"].asInt(), 1);
  ASSERT_EQ(j["frames"].size(), 2u);
  for (const char* k : {"decode_ms", "fit_ms", "descriptor_ms", "sliding_ms", "upsample_ms", "fusion_ms", "total_ms"})
    EXPECT_GE(j["frames"][0][k].asDouble(), 0.0) << k;
  EXPECT_GT(j["median_ms"]["descriptor_ms"].asDouble(), 0.0);
  // The peak is on the pasted patch (centre 364, 214).
  EXPECT_LT(std::abs(j["peak"][0].asInt() - 364) + std::abs(j["peak"][1].asInt() - 214), 64) << r.out;
  NpyArray m = readNpy(dir + "/m.npy");
  EXPECT_EQ(m.shape, (std::vector<std::int64_t>{360, 480}));
  cv::Mat png = cv::imread(dir + "/o.png");
  EXPECT_EQ(png.size(), cv::Size(480, 360));
}

TEST_F(SearchCli, ClearFailuresAndUsageErrors) {
  std::ofstream(dir + "/bad.jpg") << "not a jpeg";
  Result r = run("heatmap --exemplar " + patch + " --image " + dir + "/bad.jpg");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("bad.jpg: cannot read or decode the image"), std::string::npos) << r.err;
  r = run("heatmap --exemplar " + patch);
  EXPECT_EQ(r.code, 2) << r.err;
  r = run("heatmap --project " + project + " --exemplar " + patch + " --image " + frame);
  EXPECT_EQ(r.code, 2) << r.err;
  // A tiny exemplar image.
  cv::imwrite(dir + "/tiny.png", cv::Mat(20, 60, CV_8UC3, cv::Scalar(1, 2, 3)));
  r = run("heatmap --exemplar " + dir + "/tiny.png --image " + frame);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("smaller than one descriptor cell"), std::string::npos) << r.err;
  r = run("exemplar add " + project + " --file " + frame + " --box 0,0,20,20");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("smaller than one descriptor cell"), std::string::npos) << r.err;
  r = run("exemplar add " + project + " --file " + frame + " --box 0,0,twenty");
  EXPECT_EQ(r.code, 2);
  r = run("exemplar frobnicate " + project);
  EXPECT_EQ(r.code, 2);
  r = run("heatmap --project " + project + " --image " + frame);  // no exemplars yet
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("no exemplars"), std::string::npos) << r.err;
  for (const char* c : {"exemplar --help", "exemplar add --help", "heatmap --help", "pack --help", "steer --help"}) {
    r = run(c);
    EXPECT_EQ(r.code, 0) << c;
    EXPECT_NE(r.out.find("usage: reefsearch"), std::string::npos) << c;
  }
}

TEST_F(SearchCli, ExemplarCommandsAndProjectHeatmapEqualTheFileHeatmap) {
  Result r = run("exemplar add " + project + " --search odd --file " + patch + " --box 0,0,128,128 --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::int64_t first = Json::parse(r.out)["added"][0]["id"].asInt();
  r = run("exemplar add " + project + " --search odd --file " + frame + " --box 10,10,64,64 --negative --weight 0.5");
  ASSERT_EQ(r.code, 0) << r.err;
  r = run("exemplar list " + project + " --search odd --json");
  ASSERT_EQ(r.code, 0) << r.err;
  Json list = Json::parse(r.out)[0]["exemplars"];
  ASSERT_EQ(list.size(), 2u);
  EXPECT_TRUE(list[1]["negative"].asBool());
  const std::int64_t second = list[1]["id"].asInt();
  ASSERT_EQ(run("exemplar move " + project + " " + std::to_string(second) + " 1").code, 0);
  r = run("exemplar list " + project + " --search odd --json");
  EXPECT_EQ(Json::parse(r.out)[0]["exemplars"][0]["id"].asInt(), second);
  EXPECT_EQ(run("exemplar set " + project + " " + std::to_string(second) + " --negative maybe").code, 2);
  ASSERT_EQ(run("exemplar rm " + project + " " + std::to_string(second)).code, 0);
  EXPECT_EQ(run("exemplar rm " + project + " 999").code, 1);
  r = run("exemplar settings " + project + " --search odd --fit crop --json");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(Json::parse(r.out)["fit"].asString(), "crop");
  r = run("exemplar settings " + project + " --search odd --model no-such-model");  // refused, nothing stored
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("no-such-model"), std::string::npos) << r.err;
  r = run("exemplar settings " + project + " --search odd --json");
  EXPECT_EQ(Json::parse(r.out)["model"].asString(), "");
  EXPECT_EQ(Json::parse(r.out)["fit"].asString(), "crop");
  // One exemplar left: the whole odd patch, stored losslessly. Same map as --exemplar with crop fit.
  ASSERT_EQ(run("heatmap --project " + project + " --search odd --image " + frame + " --npy " + dir + "/p.npy").code, 0);
  ASSERT_EQ(run("heatmap --exemplar " + patch + " --fit crop --image " + frame + " --npy " + dir + "/e.npy").code, 0);
  NpyArray a = readNpy(dir + "/p.npy"), b = readNpy(dir + "/e.npy");
  ASSERT_EQ(a.shape, b.shape);
  EXPECT_EQ(a.data, b.data);
  (void)first;
}

TEST_F(SearchCli, PackAndSteerFromThePackAlone) {
  ASSERT_EQ(run("exemplar add " + project + " --file " + patch + " --box 0,0,128,128").code, 0);
  ASSERT_EQ(run("exemplar settings " + project + " --hold 1").code, 0);
  Result r = run("pack " + project + " --out " + dir + "/p.pack --json");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(Json::parse(r.out)["model"].asString(), "classic-v1");
  // A clip where the odd patch sits on the right.
  const std::string video = dir + "/clip.avi";
  {
    cv::VideoWriter w(video, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10, cv::Size(384, 256));
    ASSERT_TRUE(w.isOpened());
    for (int i = 0; i < 25; ++i) {
      cv::Mat f(256, 384, CV_8UC3, cv::Scalar(90, 110, 70));
      test::oddPatch().copyTo(f(cv::Rect(250, 60, 128, 128)));
      w.write(f);
    }
  }
  std::remove(project.c_str());  // the pack needs nothing else
  r = run("steer " + dir + "/p.pack --video " + video + " --out " + dir + "/d.csv --overlay " + dir +
          "/o.avi --threads 1 --json");
  ASSERT_EQ(r.code, 0) << r.err;
  Json j = Json::parse(r.out);
  EXPECT_EQ(j["frames"].asInt(), 25);
  EXPECT_EQ(j["decisions"]["right"].asInt(), j["evaluated"].asInt());  // hold 1 s at 10 fps: every 10th frame
  EXPECT_EQ(j["evaluated"].asInt(), 3);
  std::string csv = readFile(dir + "/d.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 26);
  EXPECT_NE(csv.find("\n10,1.000000,"), std::string::npos) << csv;
  EXPECT_TRUE(pathExists(dir + "/o.avi"));
  // A damaged pack is refused with a clear message.
  std::string bytes = readFile(dir + "/p.pack");
  bytes[bytes.size() / 2] ^= 1;
  writeFileAtomic(dir + "/bad.pack", bytes);
  r = run("steer " + dir + "/bad.pack --video " + video);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("checksum mismatch"), std::string::npos) << r.err;
  r = run("steer " + dir + "/p.pack --video " + video + " --images " + dir);
  EXPECT_EQ(r.code, 2);
}

}  // namespace
}  // namespace reef
