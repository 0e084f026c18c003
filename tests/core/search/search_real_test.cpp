// core/search on real footage under $REEF_SHARED_DATA (skips cleanly without it):
//  - Sea-thru D3 survey stills with CoralNet point labels: coral exemplars boxed on one still; on
//    the other stills the heatmap is higher at coral points than at non-coral points;
//  - a real 1920x1080 MPEG-4 clip (Brackish) replayed through a dive pack: every frame decoded,
//    one CSV line each, a decision on every evaluated frame.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

#include "core/embed/classic.h"
#include "core/search/engine.h"
#include "core/search/exemplars.h"
#include "core/search/runtime.h"
#include "core/util/fileio.h"
#include "core/util/job.h"
#include "core/video/frame_source.h"

namespace reef {
namespace {

std::string sharedData(const std::string& relative) {
  const char* env = std::getenv("REEF_SHARED_DATA");
  if (!env) return "";
  const std::string p = std::string(env) + "/" + relative;
  return pathExists(p) ? p : "";
}

struct Point {
  int row, col;
  std::string label;
};

TEST(SearchReal, CoralExemplarsScoreCoralPointsAboveTheRest) {
  const std::string dir = sharedData("seathru_d3");
  if (dir.empty()) GTEST_SKIP() << "REEF_SHARED_DATA/seathru_d3 not present";
  std::map<std::string, std::vector<Point>> points;
  std::ifstream csv(dir + "/sequence_points.csv");
  std::string line;
  std::getline(csv, line);
  while (std::getline(csv, line)) {
    std::stringstream ss(line);
    std::string image, row, col, label;
    std::getline(ss, image, ',');
    std::getline(ss, row, ',');
    std::getline(ss, col, ',');
    std::getline(ss, label, ',');
    while (!label.empty() && (label.back() == '\r' || label.back() == ' ')) label.pop_back();
    points[image].push_back({std::stoi(row), std::stoi(col), label});
  }
  ASSERT_GT(points.size(), 10u);
  // Exemplars: three non-overlapping 128x128 boxes around coral points that hold at least two coral
  // points and no other label, from the first still that has three such boxes.
  std::vector<ExemplarInput> in;
  auto it = points.begin();
  for (; it != points.end(); ++it) {
    const cv::Mat frame = readImageFile(dir + "/sequence/" + it->first);
    in.clear();
    std::vector<cv::Rect> boxes;
    for (const Point& p : it->second) {
      if (p.label != "Coral" || in.size() == 3) continue;
      const cv::Rect box(p.col - 64, p.row - 64, 128, 128);
      if ((box & cv::Rect(0, 0, frame.cols, frame.rows)) != box) continue;
      bool overlaps = false;
      for (const auto& b : boxes) overlaps = overlaps || (b & box).area() > 0;
      int coral = 0, other = 0;
      for (const Point& q : it->second)
        if (box.contains({q.col, q.row})) (q.label == "Coral" ? coral : other)++;
      if (overlaps || coral < 2 || other > 0) continue;
      boxes.push_back(box);
      in.push_back({exemplarImage(frame, box), rankWeight("inverse", static_cast<int>(in.size()) + 1, 3), false,
                    "coral " + std::to_string(in.size() + 1)});
    }
    if (in.size() == 3) break;
  }
  ASSERT_EQ(in.size(), 3u) << "no still with three clean coral boxes";
  const std::string exemplarStill = it->first;
  auto backend = std::make_shared<ClassicBackend>(ClassicOptions{1});
  SearchEngine engine(backend, describeExemplars(*backend, in));
  // Ten other stills (not the exemplars' one).
  std::vector<double> coral, rest;
  int used = 0;
  for (auto jt = points.begin(); jt != points.end() && used < 10; ++jt) {
    if (jt->first == exemplarStill) continue;
    ++used;
    HeatmapResult r = engine.heatmapFile(dir + "/sequence/" + jt->first);
    for (const Point& p : jt->second) {
      if (p.label == "SclBar") continue;
      // Labels sit on pixel corners up to the image size itself (row 720 of a 720-row still).
      ASSERT_TRUE(p.row >= 0 && p.row <= r.map.rows && p.col >= 0 && p.col <= r.map.cols) << jt->first;
      const int y = std::min(p.row, r.map.rows - 1), x = std::min(p.col, r.map.cols - 1);
      (p.label == "Coral" ? coral : rest).push_back(r.map.at<float>(y, x));
    }
  }
  ASSERT_GT(coral.size(), 100u);
  ASSERT_GT(rest.size(), 100u);
  // Rank statistic: the share of (coral, other) pairs the heatmap orders correctly (AUC).
  double good = 0;
  for (double c : coral)
    for (double o : rest) good += c > o ? 1.0 : c == o ? 0.5 : 0.0;
  const double auc = good / (static_cast<double>(coral.size()) * rest.size());
  double mc = 0, mr = 0;
  for (double c : coral) mc += c;
  for (double o : rest) mr += o;
  mc /= coral.size();
  mr /= rest.size();
  std::printf("seathru_d3, classic, 3 coral exemplars from %s, 10 other stills: %zu coral points mean %.3f, %zu other mean %.3f, "
              "AUC %.3f\n",
              exemplarStill.c_str(), coral.size(), mc, rest.size(), mr, auc);
  EXPECT_GT(mc, mr);
  EXPECT_GT(auc, 0.7);
}

TEST(SearchReal, ReplayARealMpeg4ClipThroughAPack) {
  const std::string dir = sharedData("brackish");
  if (dir.empty()) GTEST_SKIP() << "REEF_SHARED_DATA/brackish not present";
  std::string clip;
  for (const char* name : {"video1.mp4", "video2.mp4"})
    if (pathExists(dir + "/" + name)) clip = dir + "/" + name;
  if (clip.empty()) {
    // Any .mp4 of the folder.
    FILE* p = popen(("ls '" + dir + "'/*.mp4 2>/dev/null | head -1").c_str(), "r");
    char buf[4096] = {0};
    if (p && fgets(buf, sizeof buf, p)) clip = std::string(buf).substr(0, std::string(buf).find('\n'));
    if (p) pclose(p);
  }
  if (clip.empty()) GTEST_SKIP() << "no .mp4 in " << dir;
  ClassicBackend backend(ClassicOptions{1});
  cv::Mat first;
  {
    FrameSource src(clip);
    Frame f;
    ASSERT_TRUE(src.read(f));
    first = f.image.clone();
  }
  DivePack pack;
  pack.model = blobFromBackendOptions(BackendOptions{});
  pack.steer.holdSeconds = 0.5;
  pack.exemplars = describeExemplars(backend, {{exemplarImage(first, cv::Rect(400, 200, 128, 128)), 1.0, false, "x"}});
  DiveRuntime rt(parsePack(serializePack(pack)));
  ReplayOptions o;
  o.maxFrames = 30;
  o.csvPath = std::string(std::getenv("TMPDIR") ? std::getenv("TMPDIR") : "/tmp") + "/reef_search_real_replay.csv";
  SilentJobContext ctx;
  ReplayReport rep = replay(rt, clip, o, ctx);
  EXPECT_EQ(rep.frames, 30);
  EXPECT_GE(rep.evaluated, 3);  // 30 frames at 15 fps = 2 s, hold 0.5 s
  EXPECT_EQ(rep.left + rep.none + rep.right, rep.evaluated);
  std::string csv = readFile(o.csvPath);
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 31);
  std::printf("%s: 30 frames, %lld decisions, %.1f ms per evaluated frame (decode %.1f)\n", clip.c_str(),
              static_cast<long long>(rep.evaluated), rep.meanTimings.totalMs(), rep.meanTimings.decodeMs);
  std::remove(o.csvPath.c_str());
}

}  // namespace
}  // namespace reef
