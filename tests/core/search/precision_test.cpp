// bf16 against fp32 (issue 15's parity goals): embeddings, heatmaps, the dive pack's precision and
// the runtime's fallback. The parity tests need LibTorch and a CPU with bf16 instructions
// (avx512_bf16 or AMX) and skip cleanly without them; the fallback tests need LibTorch only.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <sys/stat.h>

#include <opencv2/imgcodecs.hpp>

#include <map>

#include "core/embed/descriptor.h"
#include "core/eval/classify.h"
#include "core/util/job.h"
#include "core/embed/model_blob.h"
#include "core/embed/resnet18.h"
#include "core/search/engine.h"
#include "core/search/exemplars.h"
#include "core/search/pack.h"
#include "core/search/runtime.h"
#include "core/util/error.h"
#include "search_test_util.h"

namespace reef {
namespace {

#define REEF_SKIP_WITHOUT_TORCH() \
  if (!torchAvailable()) GTEST_SKIP() << "this build has no LibTorch"
#define REEF_SKIP_WITHOUT_BF16()                                                                 \
  REEF_SKIP_WITHOUT_TORCH();                                                                     \
  if (!cpuHasBf16()) GTEST_SKIP() << "this CPU has no bf16 instructions (avx512_bf16 or AMX)"

// Sets an environment variable for one scope.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const char* value) : m_name(name) {
    if (const char* old = std::getenv(name)) m_old = old, m_had = true;
    ::setenv(name, value, 1);
  }
  ~ScopedEnv() {
    if (m_had) ::setenv(m_name.c_str(), m_old.c_str(), 1);
    else ::unsetenv(m_name.c_str());
  }

 private:
  std::string m_name, m_old;
  bool m_had = false;
};

std::shared_ptr<DescriptorBackend> resnet(Precision p) {
  ResNet18Options o;
  o.threads = 1;
  o.batchSize = 8;
  o.precision = p;
  return std::make_shared<ResNet18Backend>(o);
}

TEST(Precision, NamesAndCpuOverride) {
  EXPECT_EQ(resolvePrecision("fp32"), Precision::FP32);
  EXPECT_EQ(resolvePrecision("bf16"), Precision::BF16);
  EXPECT_THROW(resolvePrecision("fp16"), Error);
  {
    ScopedEnv off("REEF_CPU_BF16", "0");
    EXPECT_FALSE(cpuHasBf16());
    EXPECT_EQ(resolvePrecision("auto"), Precision::FP32);
  }
  {
    ScopedEnv on("REEF_CPU_BF16", "1");
    EXPECT_TRUE(cpuHasBf16());
    EXPECT_EQ(resolvePrecision("auto"), Precision::BF16);
  }
  BackendOptions b;
  b.precision = "half";
  EXPECT_THROW(b.check(), Error);
}

TEST(Precision, Bf16EmbeddingsHaveCosineAtLeast0999ToFp32) {
  REEF_SKIP_WITHOUT_BF16();
  auto fp32 = resnet(Precision::FP32), bf16 = resnet(Precision::BF16);
  EXPECT_EQ(bf16->params()["precision"].asString(), "bf16");
  EXPECT_FALSE(fp32->params().has("precision"));  // fp32 params as before: existing models keep their key
  EXPECT_NE(fp32->modelName(), bf16->modelName());
  std::vector<cv::Mat> patches;
  for (int k = 0; k < 16; ++k) patches.push_back(test::seabed({37 * k, 23 * k}, {128, 128}, 3 + k));
  patches.push_back(test::oddPatch());
  const DescriptorBatch a = fp32->describe(patches), b = bf16->describe(patches);
  ASSERT_EQ(a.data.size(), b.data.size());
  double worst = 1, maxDiff = 0;
  for (int i = 0; i < a.n; ++i) {
    double dot = 0, na = 0, nb = 0;
    for (std::size_t k = 0; k < a.imageSize(); ++k) {
      const double x = a.image(i)[k], y = b.image(i)[k];
      dot += x * y, na += x * x, nb += y * y;
      maxDiff = std::max(maxDiff, std::abs(x - y));
    }
    worst = std::min(worst, dot / std::sqrt(na * nb));
  }
  std::printf("bf16 vs fp32 embeddings of %d patches: worst cosine %.6f, max |difference| %.4f\n", a.n, worst, maxDiff);
  EXPECT_GE(worst, 0.999);
  EXPECT_GT(maxDiff, 0.0) << "bf16 gave the fp32 numbers: it did not run";
}

TEST(Precision, Bf16HeatmapWithin002OfFp32WithTheSamePeakCell) {
  REEF_SKIP_WITHOUT_BF16();
  const cv::Mat patch = test::oddPatch();
  cv::Mat frame = test::seabed({1000, 700}, {600, 400});
  patch.copyTo(frame(cv::Rect(192, 200, 128, 128)));
  EngineSettings s;
  s.negativeGain = 0.5;
  const std::vector<ExemplarInput> inputs = {{patch, 1.0, false, "pasted"},
                                             {exemplarImage(frame, cv::Rect(400, 50, 128, 128)), 0.5, false, "b"},
                                             {exemplarImage(frame, cv::Rect(20, 250, 128, 128)), 1.0, true, "n"}};
  HeatmapResult r[2];
  int i = 0;
  for (Precision p : {Precision::FP32, Precision::BF16}) {
    auto backend = resnet(p);
    SearchEngine engine(backend, describeExemplars(*backend, inputs), s);  // as a pack or the preview does
    r[i++] = engine.heatmap(frame);
  }
  const double diff = cv::norm(r[0].map, r[1].map, cv::NORM_INF);
  cv::Point p0, p1;
  cv::minMaxLoc(r[0].exemplarWindows[0], nullptr, nullptr, nullptr, &p0);
  cv::minMaxLoc(r[1].exemplarWindows[0], nullptr, nullptr, nullptr, &p1);
  std::printf("bf16 vs fp32 heatmap: max |difference| %.4f; peak window (%d, %d) vs (%d, %d)\n", diff, p1.x, p1.y,
              p0.x, p0.y);
  EXPECT_LE(diff, 0.02);
  EXPECT_EQ(p0, p1);
  if (!r[0].windows.empty() && !r[1].windows.empty()) {
    cv::minMaxLoc(r[0].windows, nullptr, nullptr, nullptr, &p0);
    cv::minMaxLoc(r[1].windows, nullptr, nullptr, nullptr, &p1);
    EXPECT_EQ(p0, p1) << "the fused map's peak cell moved";
  }
}

// eval classify's rule on an ImageFolder of synthetic seabed patches (each labelled by the class
// covering >= 70% of it, at most 50 per class), fp32 against bf16: the accuracy moves <= 0.5 points.
TEST(Precision, Bf16EvalClassifyAccuracyWithinHalfAPointOfFp32) {
  REEF_SKIP_WITHOUT_BF16();
  const std::string dir = test::tempDir("precision_eval");
  cv::Mat classes;
  const cv::Mat world = test::seabed({0, 0}, {2048, 1536}, 7, &classes);
  std::map<int, int> written;
  for (int y = 0; y + 128 <= world.rows; y += 64)
    for (int x = 0; x + 128 <= world.cols; x += 64) {
      const cv::Rect r(x, y, 128, 128);
      std::map<int, int> hist;
      for (int v = r.y; v < r.y + r.height; ++v)
        for (int u = r.x; u < r.x + r.width; ++u) ++hist[classes.at<std::uint8_t>(v, u)];
      const auto top = std::max_element(hist.begin(), hist.end(), [](auto a, auto b) { return a.second < b.second; });
      if (top->second < 0.7 * 128 * 128 || written[top->first] >= 50) continue;
      const std::string cls = dir + "/class" + std::to_string(top->first);
      ::mkdir(cls.c_str(), 0755);
      cv::imwrite(cls + "/p" + std::to_string(written[top->first]++) + ".png", world(r));
    }
  int kept = 0;
  for (const auto& [c, n] : written) kept += n >= 11;
  ASSERT_GE(kept, 2) << "the synthetic seabed gave too few pure patches";
  ClassifyOptions co;
  SilentJobContext ctx;
  ClassifyResult res[2];
  int i = 0;
  for (Precision p : {Precision::FP32, Precision::BF16}) res[i++] = evaluateClassification(dir, "", *resnet(p), co, ctx);
  ASSERT_EQ(res[0].results.size(), res[1].results.size());
  for (std::size_t k = 0; k < res[0].results.size(); ++k) {
    const double a = res[0].results[k].accuracy.mean, b = res[1].results[k].accuracy.mean;
    std::printf("eval classify, %d-shot, %lld patches: fp32 %.4f, bf16 %.4f (%+.2f points)\n", res[0].results[k].shots,
                static_cast<long long>(res[0].patches), a, b, 100 * (b - a));
    EXPECT_LE(std::abs(b - a), 0.005) << res[0].results[k].shots << "-shot";
  }
}

DivePack resnetPack(const std::string& precision) {
  BackendOptions bo;
  bo.backend = "resnet18";
  bo.weights = "random";
  bo.threads = 1;
  DivePack p;
  p.model = blobFromBackendOptions(bo);
  p.precision = precision;
  auto backend = createBackend(bo);
  p.exemplars = describeExemplars(*backend, {{test::oddPatch(), 1.0, false, "odd"}});
  return p;
}

TEST(Precision, PackRecordsItAndTheRuntimeFallsBackToFp32WithoutBf16) {
  REEF_SKIP_WITHOUT_TORCH();
  DivePack p = parsePack(serializePack(resnetPack("bf16")));
  EXPECT_EQ(p.precision, "bf16");
  EXPECT_EQ(packSummary(p)["precision"].asString(), "bf16");
  RuntimeOptions ro;
  ro.threads = 1;
  {
    ScopedEnv off("REEF_CPU_BF16", "0");  // a robot without bf16
    DiveRuntime rt(p, ro);
    EXPECT_EQ(rt.precision(), "fp32");
    EXPECT_NE(rt.precisionNote().find("no bf16"), std::string::npos) << rt.precisionNote();
    RuntimeOptions asked = ro;  // bf16 asked for on the robot itself: honoured (emulated), and said
    asked.precision = "bf16";
    DiveRuntime emulated(p, asked);
    EXPECT_EQ(emulated.precision(), "bf16");
    EXPECT_NE(emulated.precisionNote().find("emulated"), std::string::npos) << emulated.precisionNote();
  }
  {
    ScopedEnv on("REEF_CPU_BF16", "1");
    DiveRuntime rt(p, ro);
    EXPECT_EQ(rt.precision(), "bf16");
    EXPECT_TRUE(rt.precisionNote().empty());
    ro.precision = "fp32";  // the robot's own choice wins over the pack's
    DiveRuntime forced(p, ro);
    EXPECT_EQ(forced.precision(), "fp32");
  }
  DivePack a = parsePack(serializePack(resnetPack("auto")));
  EXPECT_EQ(a.precision, "auto");
  {
    ScopedEnv off("REEF_CPU_BF16", "0");
    RuntimeOptions r1;
    r1.threads = 1;
    EXPECT_EQ(DiveRuntime(a, r1).precision(), "fp32");
    EXPECT_TRUE(DiveRuntime(a, r1).precisionNote().empty()) << "auto on a CPU without bf16 is no surprise";
  }
  DivePack bad = resnetPack("fp32");
  bad.precision = "fp8";
  EXPECT_THROW(serializePack(bad), Error);
}

}  // namespace
}  // namespace reef
