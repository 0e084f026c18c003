// core/eval on the real data of ../shared/data (REEF_SHARED_DATA): skipped when it is absent.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>

#include "core/embed/descriptor.h"
#include "core/eval/classify.h"
#include "core/eval/segment.h"
#include "core/util/job.h"

namespace fs = std::filesystem;
using namespace reef;

namespace {

std::string shared(const std::string& rel) {
  const char* d = std::getenv("REEF_SHARED_DATA");
  if (!d) return "";
  const std::string p = std::string(d) + "/" + rel;
  return fs::exists(p) ? p : "";
}

std::unique_ptr<DescriptorBackend> classic() {
  BackendOptions o;
  o.backend = "classic";
  o.threads = 1;
  return createBackend(o);
}

TEST(RealData, SeathruOpenWaterIsRecognisedFromOneExemplar) {
  const std::string dir = shared("seathru_d3/patches/test");
  if (dir.empty()) GTEST_SKIP() << "REEF_SHARED_DATA/seathru_d3/patches/test is absent";
  auto backend = classic();
  SilentJobContext ctx;
  ClassifyOptions o;
  o.shots = {1};
  o.repeats = 3;
  const ClassifyResult r = evaluateClassification(dir, "", *backend, o, ctx);
  ASSERT_EQ(r.classes, (std::vector<std::string>{"Coral", "DVR", "NotCoral", "SclBar"}));
  EXPECT_EQ(r.patches, 1298);
  const auto& s = r.results[0];
  // DVR (open water) is the easy class: its recall over the repeats is high, far above chance.
  std::int64_t right = s.confusion[1][1], all = 0;
  for (auto v : s.confusion[1]) all += v;
  EXPECT_GT(static_cast<double>(right) / static_cast<double>(all), 0.8);
  EXPECT_GT(s.accuracy.mean, 0.4);  // measured 0.66 over 10 repeats; guessing among 4 classes gives 0.25
}

TEST(RealData, SuimMasksDecodeWithTheSuimCode) {
  const std::string dir = shared("suim");
  if (dir.empty()) GTEST_SKIP() << "REEF_SHARED_DATA/suim is absent";
  const SegmentationImages set = pairImagesAndMasks(dir + "/images", dir + "/masks");
  ASSERT_EQ(set.images.size(), 8u);
  const Palette p = Palette::suim();
  for (const auto& m : set.masks) {
    cv::Mat labels = readMask(m, p);
    EXPECT_EQ(cv::countNonZero(labels > 7), 0) << m;
    EXPECT_GT(cv::countNonZero(labels == 0), 0) << m << ": every SUIM test image shows water";
  }
}

}  // namespace
