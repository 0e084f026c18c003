// `reefsearch eval classify` and `reefsearch eval segment` run as the real program (REEF_CLI):
// exit codes, the table, the JSON, and one-line failures that name the thing.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

#include "core/util/json.h"
#include "tests/common/temp_dir.h"

namespace fs = std::filesystem;
using reef::Json;
using reef::TempDir;

namespace {

struct Result {
  int code = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};

Result run(const std::string& args, const std::string& tmp) {
  Result r;
  const std::string errFile = tmp + "/stderr.txt";
  const std::string cmd = std::string(REEF_CLI) + " " + args + " 2>" + errFile;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf{};
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream e(errFile);
  r.err.assign(std::istreambuf_iterator<char>(e), {});
  return r;
}

// Three colour classes of noisy 112x112 patches (like seathru's), 8 per class.
void makeFolder(const std::string& dir) {
  const cv::Scalar base[] = {{40, 40, 200}, {40, 190, 50}, {200, 60, 40}};
  const char* names[] = {"coral", "sand", "water"};
  for (int c = 0; c < 3; ++c) {
    fs::create_directories(dir + "/" + names[c]);
    for (int i = 0; i < 8; ++i) {
      cv::Mat img(112, 112, CV_8UC3, base[c]), noise(112, 112, CV_8UC3), out;
      cv::randn(noise, cv::Scalar::all(0), cv::Scalar::all(25));
      cv::add(img, noise, out, cv::noArray(), CV_8UC3);
      cv::imwrite(dir + "/" + names[c] + "/img" + std::to_string(i % 4) + "_" + std::to_string(i) + ".jpg", out);
    }
  }
}

TEST(EvalCli, ClassifyTableAndJson) {
  TempDir tmp;
  makeFolder(tmp.path + "/pf");
  Result r = run("eval classify --patches " + tmp.path + "/pf --shots 1,3 --repeats 4 --threads 1", tmp.path);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("classic-v1"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("P (weighted)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("true\\pred"), std::string::npos) << r.out;
  r = run("eval classify --patches " + tmp.path + "/pf --shots 1,2 --repeats 4 --threads 1 --group-by '^([^/]+/img[0-9])_' --json",
          tmp.path);
  ASSERT_EQ(r.code, 0) << r.err;
  const Json j = Json::parse(r.out);
  EXPECT_EQ(j["task"].asString(), "classify");
  EXPECT_EQ(j["patches"].asInt(), 24);
  EXPECT_EQ(j["dim"].asInt(), 48 * 16);
  ASSERT_EQ(j["results"].items().size(), 2u);
  const Json& one = j["results"][0];
  EXPECT_EQ(one["shots"].asInt(), 1);
  EXPECT_DOUBLE_EQ(one["accuracy"]["mean"].asDouble(), 1.0);
  // Groups <class>/img0..img3 (2 patches each): one exemplar per class removes its group (2 of the
  // class's 8 patches) from the queries: 3 x 6 = 18 per repeat.
  EXPECT_EQ(one["queries_per_repeat"].asInt(), 18);
  std::int64_t total = 0;
  for (const auto& row : one["confusion"].items())
    for (const auto& v : row.items()) total += v.asInt();
  EXPECT_EQ(total, 4 * 18);
  ASSERT_EQ(one["per_repeat"].items().size(), 4u);
}

TEST(EvalCli, ProjectModelGivesTheSameTableAsItsBackend) {
  TempDir tmp;
  makeFolder(tmp.path + "/pf");
  const std::string project = tmp.path + "/p.reef";
  ASSERT_EQ(run("new " + project, tmp.path).code, 0);
  Result r = run("embed " + project + " --backend classic --threads 1", tmp.path);  // creates the model row
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string common = " --shots 1,2 --repeats 3 --seed 4 --threads 1 --json";
  r = run("eval classify --patches " + tmp.path + "/pf --backend classic" + common, tmp.path);
  ASSERT_EQ(r.code, 0) << r.err;
  const Json a = Json::parse(r.out);
  r = run("eval classify --patches " + tmp.path + "/pf --model " + project + ":classic-v1" + common, tmp.path);
  ASSERT_EQ(r.code, 0) << r.err;
  const Json b = Json::parse(r.out);
  EXPECT_EQ(b["model"].asString(), "classic-v1");
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(a["results"][i]["per_repeat"].dump(), b["results"][i]["per_repeat"].dump());
    EXPECT_EQ(a["results"][i]["confusion"].dump(), b["results"][i]["confusion"].dump());
  }
  r = run("eval classify --patches " + tmp.path + "/pf --model " + project + ":nope" + common, tmp.path);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("classic-v1"), std::string::npos) << r.err;  // lists the models there are
  r = run("eval classify --patches " + tmp.path + "/pf --model " + project + " --backend classic", tmp.path);
  EXPECT_EQ(r.code, 2);
}

TEST(EvalCli, SegmentSuimPaletteJson) {
  TempDir tmp;
  // Two colour-coded masks in SUIM's code: left half reef (magenta), right half water (black).
  fs::create_directories(tmp.path + "/img");
  fs::create_directories(tmp.path + "/msk");
  std::mt19937 rng(2);
  for (int i = 0; i < 3; ++i) {
    cv::Mat img(240, 320, CV_8UC3), msk(240, 320, CV_8UC3);
    const int split = 128 + 32 * i;
    cv::Mat noise(240, 320, CV_8UC3);
    cv::randn(noise, cv::Scalar::all(0), cv::Scalar::all(20));
    img(cv::Rect(0, 0, split, 240)).setTo(cv::Scalar(180, 60, 200));
    img(cv::Rect(split, 0, 320 - split, 240)).setTo(cv::Scalar(90, 40, 10));
    cv::add(img, noise, img, cv::noArray(), CV_8UC3);
    msk(cv::Rect(0, 0, split, 240)).setTo(cv::Scalar(250, 5, 250));  // ~ R 255 B 255: reef
    msk(cv::Rect(split, 0, 320 - split, 240)).setTo(cv::Scalar(3, 3, 3));
    cv::imwrite(tmp.path + "/img/s" + std::to_string(i) + ".jpg", img);
    cv::imwrite(tmp.path + "/msk/s" + std::to_string(i) + ".png", msk);
  }
  Result r = run("eval segment --images " + tmp.path + "/img --masks " + tmp.path +
                     "/msk --palette suim --shots 1 --repeats 2 --threads 1 --json",
                 tmp.path);
  ASSERT_EQ(r.code, 0) << r.err;
  const Json j = Json::parse(r.out);
  EXPECT_EQ(j["palette"].asString(), "suim");
  EXPECT_TRUE(j["leave_one_out"].asBool());
  const Json& row = j["results"][0];
  EXPECT_GT(row["mean_iou"]["mean"].asDouble(), 0.8);
  EXPECT_TRUE(row["class_iou"]["diver"].isNull());  // absent everywhere
  EXPECT_GT(row["class_iou"]["reef"].asDouble(), 0.8);
  r = run("eval segment --images " + tmp.path + "/img --masks " + tmp.path + "/msk --palette suim --shots 1 --repeats 1 --threads 1",
          tmp.path);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("Mean IoU"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("reef"), std::string::npos) << r.out;
}

TEST(EvalCli, FailuresAndUsage) {
  TempDir tmp;
  Result r = run("eval", tmp.path);
  EXPECT_EQ(r.code, 2);
  r = run("eval --help", tmp.path);
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("eval classify"), std::string::npos);
  r = run("eval classify --help", tmp.path);
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("--group-by"), std::string::npos);
  r = run("eval segment --help", tmp.path);
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("--palette"), std::string::npos);
  r = run("eval frobnicate", tmp.path);
  EXPECT_EQ(r.code, 2);
  r = run("eval classify", tmp.path);  // --patches missing
  EXPECT_EQ(r.code, 2);
  r = run("eval classify --patches " + tmp.path + " --shots 0", tmp.path);
  EXPECT_EQ(r.code, 2);
  r = run("eval classify --patches " + tmp.path + " --model nothing.txt", tmp.path);
  EXPECT_EQ(r.code, 2);
  fs::create_directories(tmp.path + "/empty");
  r = run("eval classify --patches " + tmp.path + "/empty", tmp.path);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find(tmp.path + "/empty"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  r = run("eval classify --patches " + tmp.path + "/empty --model " + tmp.path + "/missing.reef", tmp.path);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("missing.reef"), std::string::npos) << r.err;
  r = run("eval segment --images " + tmp.path + "/empty --masks " + tmp.path + "/empty", tmp.path);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("no image files"), std::string::npos) << r.err;
}

}  // namespace
