// The search engine against a direct, slow computation (heatmap.h's plain-loop reference on the
// backend's own descriptors), the peak on a pasted exemplar, fusion and negatives, the overlay, and
// the exemplar box rules.
#include "core/search/engine.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <fstream>

#include "core/embed/classic.h"
#include "core/embed/resnet18.h"
#include "core/search/exemplars.h"
#include "core/search/overlay.h"
#include "core/util/error.h"
#include "search_test_util.h"
#include "tests/common/centre_weighted_backend.h"
#include "tests/common/error_of.h"

namespace reef {
namespace {

std::shared_ptr<DescriptorBackend> classic() { return std::make_shared<ClassicBackend>(ClassicOptions{1}); }

// The slow path: describe the square, plain-loop cosine per window, upsample each exemplar's map to
// the frame, fuse at frame resolution.
cv::Mat slowHeatmap(DescriptorBackend& backend, const cv::Mat& frame, const std::vector<ExemplarGrid>& ex,
                    const EngineSettings& s, std::vector<cv::Mat>* windows = nullptr) {
  const FrameFit fit = FrameFit::make(frame.cols, frame.rows, s.size, s.fit);
  DescriptorBatch d = backend.describe({fit.apply(frame)});
  // Frame centring by plain loops, in double: each channel's mean over the frame's cells.
  std::vector<double> mean(static_cast<size_t>(d.channels), 0.0);
  const size_t cells = static_cast<size_t>(d.rows) * static_cast<size_t>(d.cols);
  if (s.centre == Centre::Frame)
    for (int c = 0; c < d.channels; ++c) {
      for (size_t i = 0; i < cells; ++i) mean[static_cast<size_t>(c)] += d.image(0)[static_cast<size_t>(c) * cells + i];
      mean[static_cast<size_t>(c)] /= static_cast<double>(cells);
    }
  auto centred = [&](const float* data, int channels, int rows, int cols) {
    const size_t n = static_cast<size_t>(rows) * static_cast<size_t>(cols);
    std::vector<float> v(data, data + n * static_cast<size_t>(channels));
    for (int c = 0; c < channels; ++c)
      for (size_t i = 0; i < n; ++i) v[static_cast<size_t>(c) * n + i] = static_cast<float>(v[static_cast<size_t>(c) * n + i] - mean[static_cast<size_t>(c)]);
    return v;
  };
  const std::vector<float> frameData = centred(d.image(0), d.channels, d.rows, d.cols);
  const GridView fv{frameData.data(), d.channels, d.rows, d.cols};
  std::vector<WeightedMap> maps;
  for (const auto& g : ex) {
    const std::vector<float> exData = centred(g.data.data(), g.channels, g.rows, g.cols);
    cv::Mat w = slidingCosineReference(fv, GridView{exData.data(), g.channels, g.rows, g.cols});
    if (windows) windows->push_back(w);
    maps.push_back({upsampleToFrame(w, g.rows, g.cols, fit), g.weight, g.negative});
  }
  return fuseHeatmaps(maps, s.negativeGain);
}

TEST(SearchEngine, EqualsTheSlowReferenceComputation) {
  auto backend = classic();
  cv::Mat frame = test::seabed({400, -300}, {640, 480});
  std::vector<ExemplarInput> in = {
      {exemplarImage(frame, cv::Rect(50, 60, 128, 128)), 1.0, false, "a"},
      {exemplarImage(frame, cv::Rect(300, 200, 140, 150)), 0.5, false, "b"},
      {exemplarImage(frame, cv::Rect(500, 300, 128, 128)), 0.7, true, "c"},
  };
  for (FitMode fit : {FitMode::Letterbox, FitMode::Crop, FitMode::Squash}) for (Centre centre : {Centre::Frame, Centre::None}) {
    EngineSettings s;
    s.fit = fit;
    s.centre = centre;
    s.negativeGain = 0.8;
    auto grids = describeExemplars(*backend, in);
    SearchEngine engine(backend, grids, s);
    HeatmapResult r = engine.heatmap(frame);
    std::vector<cv::Mat> refWindows;
    cv::Mat ref = slowHeatmap(*backend, frame, grids, s, &refWindows);
    ASSERT_EQ(r.map.size(), frame.size());
    ASSERT_EQ(r.map.type(), CV_32F);
    EXPECT_LT(cv::norm(r.map, ref, cv::NORM_INF), 1e-4) << fitModeName(fit) << " " << centreName(centre);
    ASSERT_EQ(r.exemplarWindows.size(), 3u);
    for (int k = 0; k < 3; ++k) EXPECT_LT(cv::norm(r.exemplarWindows[k], refWindows[k], cv::NORM_INF), 1e-5);
    EXPECT_EQ(r.windows.size(), cv::Size(13, 13));
    // The map is not trivial: it varies across the frame.
    double lo, hi;
    cv::minMaxLoc(r.map, &lo, &hi);
    EXPECT_GT(hi - lo, 0.05);
  }
}

// The engine weights its windows with the backend's centre weighting, centred on the frame or not:
// the same maps as the weighted plain loops, unlike the unweighted ones, and an exemplar still
// peaks at its own place.
TEST(SearchEngine, CentreWeightedModelWeightsItsWindows) {
  auto backend = std::make_shared<test::CentreWeightedClassic>(0.375);
  cv::Mat frame = test::seabed({200, 100}, {512, 512});
  const cv::Rect box(128, 160, 128, 128);  // window (5, 4)
  auto grids = describeExemplars(*backend, {{exemplarImage(frame, box), 1.0, false, "own"},
                                            {exemplarImage(frame, cv::Rect(320, 64, 128, 128)), 0.5, false, "b"}});
  DescriptorBatch d = backend->describe({frame});
  const GridView fv{d.image(0), d.channels, d.rows, d.cols};
  const std::vector<float> a = centreWeights(0.375, 4, 4);
  for (Centre centre : {Centre::None, Centre::Frame}) {
    EngineSettings s;
    s.centre = centre;
    const HeatmapResult r = SearchEngine(backend, grids, s).heatmap(frame);
    std::vector<GridView> views;
    for (const auto& g : grids) views.push_back({g.data.data(), g.channels, g.rows, g.cols, a.data()});
    const CentredGrids c = centreOnFrame(fv, views);
    for (std::size_t k = 0; k < grids.size(); ++k) {
      const GridView frameView = centre == Centre::Frame ? c.frameView(fv) : fv;
      const GridView ex = centre == Centre::Frame ? c.exemplarView(k, views[k]) : views[k];
      GridView plain = ex;
      plain.weights = nullptr;
      EXPECT_LT(cv::norm(r.exemplarWindows[k], slidingCosineReference(frameView, ex), cv::NORM_INF), 1e-5)
          << centreName(centre) << " " << k;
      EXPECT_GT(cv::norm(r.exemplarWindows[k], slidingCosineReference(frameView, plain), cv::NORM_INF), 1e-3);
    }
    cv::Point peak;
    cv::minMaxLoc(r.exemplarWindows[0], nullptr, nullptr, nullptr, &peak);
    EXPECT_EQ(peak, cv::Point(4, 5)) << centreName(centre);
  }
}

TEST(SearchEngine, MixedExemplarSizesTakeTheFrameResolutionPath) {
  auto backend = classic();
  cv::Mat frame = test::seabed({0, 0}, {600, 400});
  std::vector<ExemplarInput> in = {
      {exemplarImage(frame, cv::Rect(10, 10, 128, 128)), 1.0, false, "square"},
      {exemplarImage(frame, cv::Rect(200, 100, 200, 100)), 2.0, false, "wide"},  // 128x64: 4x2 cells
  };
  auto grids = describeExemplars(*backend, in);
  ASSERT_EQ(grids[1].cols, 4);
  ASSERT_EQ(grids[1].rows, 2);
  SearchEngine engine(backend, grids);
  HeatmapResult r = engine.heatmap(frame);
  EXPECT_TRUE(r.windows.empty());
  EXPECT_EQ(r.exemplarWindows[1].size(), cv::Size(13, 15));
  EXPECT_LT(cv::norm(r.map, slowHeatmap(*backend, frame, grids, {}), cv::NORM_INF), 1e-4);
}

void expectPeakOn(DescriptorBackend& b, std::shared_ptr<DescriptorBackend> backend, const cv::Mat& frame,
                  cv::Rect pasted, const cv::Mat& patch, double tolerancePx) {
  (void)b;
  auto grids = describeExemplars(*backend, {{patch, 1.0, false, "pasted"}});
  SearchEngine engine(backend, grids);
  HeatmapResult r = engine.heatmap(frame);
  cv::Point peak;
  cv::minMaxLoc(r.map, nullptr, nullptr, nullptr, &peak);
  const cv::Point2d centre(pasted.x + pasted.width / 2.0, pasted.y + pasted.height / 2.0);
  EXPECT_LT(cv::norm(cv::Point2d(peak) - centre), tolerancePx)
      << "peak at " << peak << ", exemplar centred at " << centre;
  // Far from the paste the similarity is clearly lower than at the peak.
  const float atPeak = r.map.at<float>(peak);
  cv::Mat far = r.map.clone();
  cv::Rect near(pasted.x - pasted.width, pasted.y - pasted.height, 3 * pasted.width, 3 * pasted.height);
  far(near & cv::Rect(0, 0, far.cols, far.rows)).setTo(-10);
  double farMax;
  cv::minMaxLoc(far, nullptr, &farMax);
  EXPECT_GT(atPeak - farMax, 0.02);
}

TEST(SearchEngine, PeakLandsOnAPastedExemplarClassic) {
  auto backend = classic();
  const cv::Mat patch = test::oddPatch();
  // Cell-aligned in a 512x512 frame (the square itself) ...
  cv::Mat frame = test::seabed({1000, 700}, {512, 512});
  const cv::Rect at(192, 288, 128, 128);
  patch.copyTo(frame(at));
  expectPeakOn(*backend, backend, frame, at, patch, 24);
  // ... and anywhere in a 640x480 frame that the letterbox scales by 0.8.
  cv::Mat wide = test::seabed({-900, 300}, {640, 480});
  const cv::Rect at2(413, 97, 128, 128);
  patch.copyTo(wide(at2));
  expectPeakOn(*backend, backend, wide, at2, patch, 48);
}

// ResNet18 from random initialisation: the engine equals the slow reference on its descriptors.
// (The peak-on-a-paste property is not asserted for random weights: layer4 cells see ~400 px of
// context, and with random filters a patch described alone and the same patch inside a frame give
TEST(SearchEngine, FrameCentringSpreadsTheMapAndKeepsTheExemplarsOwnPlace) {
  auto backend = classic();
  cv::Mat frame = test::seabed({200, 100}, {512, 512});  // the square itself: cells align with pixels
  const cv::Rect box(128, 160, 128, 128);                // cells [5, 9) x [4, 8): window (5, 4)
  auto grids = describeExemplars(*backend, {{exemplarImage(frame, box), 1.0, false, "own"}});
  EngineSettings raw, centred;
  raw.centre = Centre::None;
  ASSERT_EQ(centred.centre, Centre::Frame);  // the default
  const cv::Mat a = SearchEngine(backend, grids, raw).heatmap(frame).exemplarWindows[0];
  const cv::Mat b = SearchEngine(backend, grids, centred).heatmap(frame).exemplarWindows[0];
  // (Not exactly 1: the crop's filters see its own border where the frame's see neighbours.)
  for (const cv::Mat* m : {&a, &b}) {
    EXPECT_NEAR(m->at<float>(5, 4), 1.0, 0.005);
    cv::Point peak;
    cv::minMaxLoc(*m, nullptr, nullptr, nullptr, &peak);
    EXPECT_EQ(peak, cv::Point(4, 5));
  }
  cv::Scalar ma, sa, mb, sb;
  cv::meanStdDev(a, ma, sa);
  cv::meanStdDev(b, mb, sb);
  // Raw classic cosines sit high everywhere; against the frame's mean they spread out and fall
  // below zero where a window departs from the mean the other way.
  EXPECT_GT(ma[0], 0.5);
  EXPECT_GT(sb[0], 1.5 * sa[0]);
  EXPECT_LT(mb[0], ma[0] - 0.3);
  double lo;
  cv::minMaxLoc(b, &lo);
  EXPECT_LT(lo, 0.0);
  EXPECT_THROW(parseCentre("mean"), Error);
  EXPECT_EQ(parseCentre(centreName(Centre::None)), Centre::None);
}

// unrelated descriptors; see core/search/README.md for the measured values.)
TEST(SearchEngine, EqualsTheSlowReferenceOnResNet18Descriptors) {
  if (!torchAvailable()) GTEST_SKIP() << "this build has no LibTorch";
  ResNet18Options o;
  o.threads = 1;
  o.mode = ResNetMode::Script;
  auto backend = std::make_shared<ResNet18Backend>(o);
  const cv::Mat patch = test::oddPatch();
  cv::Mat frame = test::seabed({1000, 700}, {600, 400});
  const cv::Rect at(192, 200, 128, 128);
  patch.copyTo(frame(at));
  EngineSettings s;
  s.negativeGain = 0.5;
  auto grids = describeExemplars(*backend, {{patch, 1.0, false, "pasted"},
                                            {exemplarImage(frame, cv::Rect(400, 50, 128, 128)), 0.5, false, "b"},
                                            {exemplarImage(frame, cv::Rect(20, 250, 128, 128)), 1.0, true, "n"}});
  ASSERT_EQ(grids[0].channels, 512);
  SearchEngine engine(backend, grids, s);
  HeatmapResult r = engine.heatmap(frame);
  cv::Mat ref = slowHeatmap(*backend, frame, grids, s);
  EXPECT_LT(cv::norm(r.map, ref, cv::NORM_INF), 1e-4);
  double lo, hi;
  cv::minMaxLoc(r.map, &lo, &hi);
  std::printf("resnet18 random: fused map in [%.4f, %.4f]; pasted window cosine %.4f\n", lo, hi,
              r.exemplarWindows[0].at<float>(at.y * 512 / 600 / 32, at.x * 512 / 600 / 32));
  EXPECT_GT(hi - lo, 1e-3);
}

TEST(SearchEngine, NegativesAndFusionBehaveAsDocumented) {
  auto backend = classic();
  cv::Mat frame = test::seabed({2000, 100}, {512, 384});
  const cv::Mat a = exemplarImage(frame, cv::Rect(20, 30, 128, 128));
  const cv::Mat b = exemplarImage(frame, cv::Rect(350, 200, 128, 128));
  // The same exemplar as positive and negative with gain 1 cancels exactly.
  {
    EngineSettings s;
    s.negativeGain = 1.0;
    SearchEngine e(backend, describeExemplars(*backend, {{a, 1.0, false, "a"}, {a, 3.0, true, "a-"}}), s);
    EXPECT_LT(cv::norm(e.heatmap(frame).map, cv::NORM_INF), 1e-5);
  }
  // fused = (w1 m1 + w2 m2) / (w1 + w2) - gain * m3, per window.
  EngineSettings s;
  s.negativeGain = 0.5;
  SearchEngine e(backend, describeExemplars(*backend, {{a, 1.0, false, "a"}, {b, 0.25, false, "b"}, {b, 2.0, true, "n"}}),
                 s);
  HeatmapResult r = e.heatmap(frame);
  cv::Mat want = (r.exemplarWindows[0] * 1.0 + r.exemplarWindows[1] * 0.25) / 1.25 - 0.5 * r.exemplarWindows[2];
  EXPECT_LT(cv::norm(r.windows, want, cv::NORM_INF), 1e-6);
  // A negative lowers the map where it matches: at b's window the fused value drops below a-and-b's.
  SearchEngine pos(backend, describeExemplars(*backend, {{a, 1.0, false, "a"}, {b, 0.25, false, "b"}}), s);
  HeatmapResult rp = pos.heatmap(frame);
  cv::Point bWin;
  cv::minMaxLoc(r.exemplarWindows[2], nullptr, nullptr, nullptr, &bWin);
  EXPECT_LT(r.windows.at<float>(bWin), rp.windows.at<float>(bWin) - 0.2);
  // Timings are filled per stage.
  EXPECT_GT(r.timings.descriptorMs, 0.0);
  EXPECT_GE(r.timings.slidingMs, 0.0);
  EXPECT_NEAR(r.timings.totalMs(), r.timings.fitMs + r.timings.descriptorMs + r.timings.slidingMs +
                                       r.timings.upsampleMs + r.timings.fusionMs, 1e-9);
}

TEST(SearchEngine, RefusesBadExemplarSets) {
  auto backend = classic();
  cv::Mat img = test::seabed({0, 0}, {128, 128});
  auto grids = describeExemplars(*backend, {{img, 1.0, true, "neg"}});
  EXPECT_THROW(SearchEngine(backend, grids), Error);                  // only negatives
  EXPECT_THROW(SearchEngine(backend, {}), Error);                     // none
  auto ok = describeExemplars(*backend, {{img, 1.0, false, "pos"}});
  auto wrongChannels = ok;
  wrongChannels[0].channels = 24;
  wrongChannels[0].data.resize(24 * 16);
  EXPECT_THROW(SearchEngine(backend, wrongChannels), Error);
  auto zeroWeight = ok;
  zeroWeight[0].weight = 0;
  EXPECT_THROW(SearchEngine(backend, zeroWeight), Error);
  EngineSettings tiny;
  tiny.size = 96;  // 3x3 cells: smaller than the 4x4 exemplar
  EXPECT_THROW(SearchEngine(backend, ok, tiny), Error);
  // Sides that are not multiples of 32 are refused by describeExemplars, naming the exemplar.
  try {
    describeExemplars(*backend, {{cv::Mat(100, 100, CV_8UC3, cv::Scalar::all(9)), 1.0, false, "odd one"}});
    FAIL() << "expected reef::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("odd one"), std::string::npos) << e.what();
  }
}

TEST(SearchEngine, AnImageThatFailsToDecodeIsAClearError) {
  auto backend = classic();
  SearchEngine engine(backend, describeExemplars(*backend, {{test::oddPatch(), 1.0, false, "p"}}));
  const std::string dir = test::tempDir("decode");
  const std::string bad = dir + "/broken.png";
  std::ofstream(bad) << "\x89PNG\r\n\x1a\n this is not really a png";
  try {
    engine.heatmapFile(bad);
    FAIL() << "expected reef::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("broken.png"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("decode"), std::string::npos) << e.what();
  }
  EXPECT_THROW(engine.heatmapFile(dir + "/missing.jpg"), Error);
  EXPECT_THROW(engine.heatmap(cv::Mat()), Error);
}

TEST(ExemplarBoxes, SmallerThanACellIsRefusedAndSizesAreMultiplesOf32) {
  const cv::Size frame(640, 480);
  try {
    normaliseExemplarBox(cv::Rect(10, 10, 31, 90), frame);
    FAIL() << "expected reef::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("smaller than one descriptor cell"), std::string::npos) << e.what();
  }
  EXPECT_THROW(normaliseExemplarBox(cv::Rect(620, 10, 60, 60), frame), Error);  // clipped to 20 wide
  EXPECT_THROW(normaliseExemplarBox(cv::Rect(700, 10, 60, 60), frame), Error);  // outside
  EXPECT_EQ(normaliseExemplarBox(cv::Rect(-10, 400, 100, 200), frame), cv::Rect(0, 400, 90, 80));
  EXPECT_EQ(exemplarImageSize({128, 128}), cv::Size(128, 128));
  EXPECT_EQ(exemplarImageSize({200, 100}), cv::Size(128, 64));
  EXPECT_EQ(exemplarImageSize({50, 300}), cv::Size(32, 128));
  EXPECT_EQ(exemplarImageSize({40, 40}), cv::Size(128, 128));
  EXPECT_EQ(exemplarImageSize({300, 200}, 256), cv::Size(256, 160));
  cv::Mat f = test::seabed({0, 0}, frame);
  cv::Mat e = exemplarImage(f, cv::Rect(100, 100, 90, 45));
  EXPECT_EQ(e.size(), cv::Size(128, 64));
  EXPECT_THROW(exemplarImage(cv::Mat(20, 200, CV_8UC3)), Error);
}

TEST(ExemplarBoxes, FusionWeightsRankWithinPositivesAndNegatives) {
  std::vector<Exemplar> ex(4);
  ex[0].rank = 3; ex[0].weight = 2.0;                       // positive, 2nd of positives
  ex[1].rank = 1; ex[1].weight = 1.0;                       // positive, 1st
  ex[2].rank = 2; ex[2].weight = 1.0; ex[2].negative = true;  // negative, 1st of negatives
  ex[3].rank = 4; ex[3].weight = 0.5; ex[3].negative = true;  // negative, 2nd
  auto w = fusionWeights(ex, "inverse");
  EXPECT_DOUBLE_EQ(w[0], 2.0 / 2);
  EXPECT_DOUBLE_EQ(w[1], 1.0);
  EXPECT_DOUBLE_EQ(w[2], 1.0);
  EXPECT_DOUBLE_EQ(w[3], 0.5 / 2);
  auto lin = fusionWeights(ex, "linear");
  EXPECT_DOUBLE_EQ(lin[0], 2.0 * 1 / 2);
  EXPECT_DOUBLE_EQ(lin[1], 1.0);
  EXPECT_THROW(fusionWeights(ex, "harmonic"), Error);
  ex[0].weight = -1;
  EXPECT_THROW(fusionWeights(ex, "equal"), Error);
}

TEST(Overlay, RobustRangeIsTheMapsOwnPercentiles) {
  // 0 .. 1 in 10,000 steps, and a few extreme windows that a min/max scale would stretch to.
  cv::Mat map(100, 100, CV_32F);
  for (int i = 0; i < 10000; ++i) map.at<float>(i / 100, i % 100) = static_cast<float>(i) / 9999.0f;
  map.at<float>(0, 0) = -5.0f;
  map.at<float>(99, 99) = 9.0f;
  const auto [lo, hi] = robustRange(map);
  EXPECT_NEAR(lo, 0.02, 0.002);
  EXPECT_NEAR(hi, 0.98, 0.002);
  const auto [lo2, hi2] = robustRange(map, 10, 90);
  EXPECT_NEAR(lo2, 0.10, 0.002);
  EXPECT_NEAR(hi2, 0.90, 0.002);
  // A large map is subsampled evenly: the same percentiles.
  cv::Mat big;
  cv::resize(map(cv::Rect(1, 1, 98, 98)), big, cv::Size(1000, 1000), 0, 0, cv::INTER_NEAREST);
  const auto [lo3, hi3] = robustRange(big);
  EXPECT_NEAR(lo3, 0.03, 0.01);
  EXPECT_NEAR(hi3, 0.97, 0.01);
  // A flat map still gets a usable scale around its value.
  const auto [flo, fhi] = robustRange(cv::Mat(10, 10, CV_32F, cv::Scalar(0.7)));
  EXPECT_NEAR(flo, 0.69, 1e-6);
  EXPECT_NEAR(fhi, 0.71, 1e-6);
  EXPECT_THROW(robustRange(cv::Mat()), Error);
  EXPECT_THROW(robustRange(cv::Mat(4, 4, CV_8U, cv::Scalar(1))), Error);
  EXPECT_THROW(robustRange(map, 50, 50), Error);
  EXPECT_THROW(robustRange(map, -1, 50), Error);
}

TEST(Overlay, FixedRangeColoursAndLegend) {
  cv::Mat map(60, 300, CV_32F);
  for (int x = 0; x < 300; ++x) map.col(x).setTo(-1.0 + 3.0 * x / 299);  // -1 .. 2
  cv::Mat c = colorizeHeatmap(map);
  // Everything <= 0 has the colour of 0, everything >= 1 the colour of 1.
  EXPECT_EQ(c.at<cv::Vec3b>(30, 0), c.at<cv::Vec3b>(30, 99));
  EXPECT_EQ(c.at<cv::Vec3b>(30, 299), c.at<cv::Vec3b>(30, 200));
  EXPECT_NE(c.at<cv::Vec3b>(30, 100 + 50), c.at<cv::Vec3b>(30, 0));
  cv::Mat frame(240, 320, CV_8UC3, cv::Scalar(40, 80, 120));
  cv::Mat o = heatmapOverlay(frame, map);
  EXPECT_EQ(o.size(), frame.size());
  OverlayOptions noLegend;
  noLegend.legend = false;
  cv::Mat o2 = heatmapOverlay(frame, map, noLegend);
  EXPECT_GT(cv::norm(o, o2, cv::NORM_L1), 0.0);  // the legend was drawn
  OverlayOptions bad;
  bad.hi = bad.lo;
  EXPECT_THROW(colorizeHeatmap(map, bad), Error);
  // The options' table names the field.
  EXPECT_EQ(errorOf([&] { colorizeHeatmap(map, bad); }), "hi must be above lo, got [0, 0]");
  OverlayOptions nan;
  nan.lo = std::nan("");
  EXPECT_EQ(errorOf([&] { nan.check(); }), "lo must be a finite number, got nan");
  OverlayOptions alpha;
  alpha.alpha = 2;
  EXPECT_EQ(errorOf([&] { heatmapOverlay(frame, map, alpha); }), "alpha must be in [0, 1], got 2");
  EXPECT_EQ(OverlayOptions::table().toJson(OverlayOptions()).dump(), R"({"lo":0,"hi":1,"colormap":20,"alpha":0.5,"legend":true})");
}

}  // namespace
}  // namespace reef
