// The heatmap arithmetic: sliding cosine against the plain-loop reference, window centres, the
// upsampling's geometry through every frame fit, fusion with ranks and negatives.
#include "core/search/heatmap.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/embed/descriptor.h"
#include "core/util/error.h"

namespace reef {
namespace {

std::vector<float> randomGrid(int c, int h, int w, std::mt19937& rng) {
  std::normal_distribution<float> n(0.f, 1.f);
  std::vector<float> v(static_cast<std::size_t>(c) * h * w);
  for (auto& x : v) x = n(rng);
  return v;
}

TEST(SlidingCosine, MatchesPlainLoopReference) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 5; ++trial) {
    const int C = 3 + trial * 7, H = 16, W = 16 - trial, h = 4, w = 3 + trial % 2;
    auto f = randomGrid(C, H, W, rng), e = randomGrid(C, h, w, rng);
    GridView fv{f.data(), C, H, W}, ev{e.data(), C, h, w};
    cv::Mat fast = slidingCosine(fv, ev), ref = slidingCosineReference(fv, ev);
    ASSERT_EQ(fast.rows, H - h + 1);
    ASSERT_EQ(fast.cols, W - w + 1);
    EXPECT_LT(cv::norm(fast, ref, cv::NORM_INF), 1e-5) << "trial " << trial;
  }
}

TEST(SlidingCosine, BatchEqualsOneByOneAndTheReference) {
  std::mt19937 rng(5);
  const int C = 40, H = 16, W = 14;
  auto f = randomGrid(C, H, W, rng);
  std::vector<std::vector<float>> ex = {randomGrid(C, 4, 4, rng), randomGrid(C, 2, 4, rng), randomGrid(C, 4, 4, rng),
                                        randomGrid(C, 1, 1, rng)};
  const int dims[4][2] = {{4, 4}, {2, 4}, {4, 4}, {1, 1}};
  std::vector<GridView> views;
  for (int k = 0; k < 4; ++k) views.push_back({ex[k].data(), C, dims[k][0], dims[k][1]});
  GridView fv{f.data(), C, H, W};
  auto maps = slidingCosineBatch(fv, views);
  ASSERT_EQ(maps.size(), 4u);
  for (int k = 0; k < 4; ++k) {
    cv::Mat ref = slidingCosineReference(fv, views[k]);
    ASSERT_EQ(maps[k].size(), ref.size()) << k;
    EXPECT_LT(cv::norm(maps[k], ref, cv::NORM_INF), 1e-5) << k;
    EXPECT_LT(cv::norm(maps[k], slidingCosine(fv, views[k]), cv::NORM_INF), 1e-5) << k;
  }
  EXPECT_TRUE(slidingCosineBatch(fv, {}).empty());
  std::vector<float> other(8 * 16, 1.f);
  EXPECT_THROW(slidingCosineBatch(fv, {GridView{other.data(), 8, 4, 4}}), Error);
}

TEST(SlidingCosine, PastedExemplarPeaksAtItsWindow) {
  std::mt19937 rng(11);
  const int C = 32;
  auto f = randomGrid(C, 16, 16, rng);
  auto e = randomGrid(C, 4, 4, rng);
  // Paste the exemplar's cells at cells (row 9, col 2).
  for (int c = 0; c < C; ++c)
    for (int y = 0; y < 4; ++y)
      for (int x = 0; x < 4; ++x) f[(c * 16 + 9 + y) * 16 + 2 + x] = e[(c * 4 + y) * 4 + x];
  cv::Mat m = slidingCosine({f.data(), C, 16, 16}, {e.data(), C, 4, 4});
  cv::Point maxLoc;
  double maxVal;
  cv::minMaxLoc(m, nullptr, &maxVal, nullptr, &maxLoc);
  EXPECT_EQ(maxLoc, cv::Point(2, 9));
  EXPECT_NEAR(maxVal, 1.0, 1e-5);
  // Scale invariance: the window is normalised.
  for (auto& x : f) x *= 3.5f;
  cv::Mat m2 = slidingCosine({f.data(), C, 16, 16}, {e.data(), C, 4, 4});
  EXPECT_LT(cv::norm(m, m2, cv::NORM_INF), 1e-5);
}

// A model's centre weighting (core/embed/descriptor.h): the weighted sliding cosine matches the
// weighted plain loops, equals the plain cosine of the patch descriptors that carry sqrt(a) in their
// cells (what embeddings and eval classify compare), and a pasted exemplar still scores 1 there.
TEST(SlidingCosine, CentreWeightedWindows) {
  std::mt19937 rng(3);
  const int C = 24, H = 12, W = 12;
  auto f = randomGrid(C, H, W, rng);
  std::vector<std::vector<float>> ex = {randomGrid(C, 4, 4, rng), randomGrid(C, 3, 4, rng)};
  const int dims[2][2] = {{4, 4}, {3, 4}};
  std::vector<std::vector<float>> a = {centreWeights(0.375, 4, 4), centreWeights(0.375, 3, 4)};
  ASSERT_EQ(a[0].size(), 16u);
  EXPECT_GT(a[0][5], a[0][0]) << "a centre cell counts more than a corner";
  EXPECT_FLOAT_EQ(a[0][5], a[0][10]);
  EXPECT_TRUE(centreWeights(0, 4, 4).empty());
  std::vector<GridView> views;
  for (int k = 0; k < 2; ++k) views.push_back({ex[k].data(), C, dims[k][0], dims[k][1], a[k].data()});
  GridView fv{f.data(), C, H, W};
  auto maps = slidingCosineBatch(fv, views);
  for (int k = 0; k < 2; ++k) {
    EXPECT_LT(cv::norm(maps[k], slidingCosineReference(fv, views[k]), cv::NORM_INF), 1e-5) << k;
    GridView plain = views[k];
    plain.weights = nullptr;
    EXPECT_GT(cv::norm(maps[k], slidingCosine(fv, plain), cv::NORM_INF), 1e-3) << "the weights change the map";
  }
  // Window (i, j) = (5, 3) of the frame as a patch descriptor, and the exemplar as one: both weighted
  // by weightPatchCells, their plain cosine is the weighted window's value.
  DescriptorBatch d;
  d.n = 2;
  d.channels = C;
  d.rows = d.cols = 4;
  d.data.resize(2 * static_cast<std::size_t>(C) * 16);
  for (int c = 0; c < C; ++c)
    for (int y = 0; y < 4; ++y)
      for (int x = 0; x < 4; ++x) {
        d.data[(static_cast<std::size_t>(c) * 4 + y) * 4 + x] = f[(static_cast<std::size_t>(c) * H + 5 + y) * W + 3 + x];
        d.image(1)[(c * 4 + y) * 4 + x] = ex[0][(static_cast<std::size_t>(c) * 4 + y) * 4 + x];
      }
  weightPatchCells(d, 0.375);
  double dot = 0, n0 = 0, n1 = 0;
  for (std::size_t i = 0; i < d.imageSize(); ++i) {
    dot += double(d.image(0)[i]) * d.image(1)[i];
    n0 += double(d.image(0)[i]) * d.image(0)[i];
    n1 += double(d.image(1)[i]) * d.image(1)[i];
  }
  EXPECT_NEAR(maps[0].at<float>(5, 3), dot / std::sqrt(n0 * n1), 1e-5);
  // Pasted at (2, 6), the exemplar scores 1 there, the best of the map.
  for (int c = 0; c < C; ++c)
    for (int y = 0; y < 4; ++y)
      for (int x = 0; x < 4; ++x) f[(static_cast<std::size_t>(c) * H + 2 + y) * W + 6 + x] = ex[0][(c * 4 + y) * 4 + x];
  cv::Mat m = slidingCosine(fv, views[0]);
  cv::Point maxLoc;
  double maxVal;
  cv::minMaxLoc(m, nullptr, &maxVal, nullptr, &maxLoc);
  EXPECT_EQ(maxLoc, cv::Point(6, 2));
  EXPECT_NEAR(maxVal, 1.0, 1e-5);
}

TEST(SlidingCosine, RefusesMismatchedGrids) {
  std::vector<float> f(8 * 16 * 16, 1.f), e(4 * 4 * 4, 1.f), big(8 * 17 * 4, 1.f);
  EXPECT_THROW(slidingCosine({f.data(), 8, 16, 16}, {e.data(), 4, 4, 4}), Error);
  EXPECT_THROW(slidingCosine({f.data(), 8, 16, 16}, {big.data(), 8, 17, 4}), Error);
  std::vector<float> zero(8 * 4 * 4, 0.f);
  cv::Mat m = slidingCosine({f.data(), 8, 16, 16}, {zero.data(), 8, 4, 4});
  EXPECT_EQ(cv::countNonZero(m), 0);
}

TEST(Upsample, ValuesSitAtTrueWindowCentres) {
  // 13 x 13 windows of a 4x4 exemplar over a 16x16 grid: window (i, j) at pixel (32j + 64, 32i + 64).
  EXPECT_EQ(windowCentre(0, 0, 4, 4), cv::Point2d(64, 64));
  EXPECT_EQ(windowCentre(12, 3, 4, 4), cv::Point2d(3 * 32 + 64, 12 * 32 + 64));
  cv::Mat win = cv::Mat::zeros(13, 13, CV_32F);
  win.at<float>(5, 8) = 1.f;
  cv::Mat sq = upsampleToSquare(win, 4, 4, 512);
  ASSERT_EQ(sq.size(), cv::Size(512, 512));
  cv::Point maxLoc;
  double maxVal;
  cv::minMaxLoc(sq, nullptr, &maxVal, nullptr, &maxLoc);
  // The peak is the 2x2 pixels around the continuous point (8*32+64, 5*32+64) = (320, 224).
  EXPECT_TRUE(maxLoc.x == 319 || maxLoc.x == 320) << maxLoc;
  EXPECT_TRUE(maxLoc.y == 223 || maxLoc.y == 224) << maxLoc;
  EXPECT_NEAR(sq.at<float>(224, 320), sq.at<float>(223, 319), 1e-6);
  EXPECT_NEAR(sq.at<float>(224, 320 + 16), 0.5 * sq.at<float>(224, 320) + 0.5 * sq.at<float>(224, 320 + 32) , 0.02);
  // Outside the window centres the value is clamped (nearest centre).
  cv::Mat ramp(13, 13, CV_32F);
  for (int i = 0; i < 13; ++i)
    for (int j = 0; j < 13; ++j) ramp.at<float>(i, j) = static_cast<float>(j);
  cv::Mat r = upsampleToSquare(ramp, 4, 4, 512);
  EXPECT_FLOAT_EQ(r.at<float>(100, 0), 0.f);
  EXPECT_FLOAT_EQ(r.at<float>(100, 63), 0.f);
  EXPECT_FLOAT_EQ(r.at<float>(100, 511), 12.f);
  EXPECT_NEAR(r.at<float>(100, 96), (96.5 - 64) / 32, 1e-5);  // linear between centres
}

TEST(FrameFit, LetterboxCropSquashGeometry) {
  FrameFit lb = FrameFit::make(1280, 720, 512, FitMode::Letterbox);
  EXPECT_DOUBLE_EQ(lb.sx, 0.4);
  EXPECT_DOUBLE_EQ(lb.sy, 0.4);
  EXPECT_DOUBLE_EQ(lb.ox, 0);
  EXPECT_DOUBLE_EQ(lb.oy, 112);  // (512 - 288) / 2
  cv::Mat frame(720, 1280, CV_8UC3, cv::Scalar(10, 200, 30));
  cv::Mat sq = lb.apply(frame);
  ASSERT_EQ(sq.size(), cv::Size(512, 512));
  EXPECT_EQ(sq.at<cv::Vec3b>(50, 256), cv::Vec3b(0, 0, 0));        // padding
  EXPECT_EQ(sq.at<cv::Vec3b>(256, 256), cv::Vec3b(10, 200, 30));  // picture
  cv::Point2d p = lb.toFrame(lb.toSquare({333.5, 111.25}));
  EXPECT_NEAR(p.x, 333.5, 1e-9);
  EXPECT_NEAR(p.y, 111.25, 1e-9);

  FrameFit cr = FrameFit::make(1280, 720, 512, FitMode::Crop);
  EXPECT_DOUBLE_EQ(cr.oy, 0);
  EXPECT_LT(cr.ox, 0);
  EXPECT_EQ(cr.apply(frame).size(), cv::Size(512, 512));
  FrameFit sq2 = FrameFit::make(1280, 720, 512, FitMode::Squash);
  EXPECT_DOUBLE_EQ(sq2.sx, 0.4);
  EXPECT_NEAR(sq2.sy, 512.0 / 720, 1e-12);
  EXPECT_THROW(FrameFit::make(640, 480, 500), Error);
  EXPECT_THROW(parseFitMode("stretch"), Error);

  // A window peak maps back onto the frame point it came from, for every fit.
  for (FitMode mode : {FitMode::Letterbox, FitMode::Crop, FitMode::Squash}) {
    FrameFit fit = FrameFit::make(1280, 720, 512, mode);
    cv::Mat win = cv::Mat::zeros(13, 13, CV_32F);
    win.at<float>(6, 4) = 1.f;
    cv::Mat full = upsampleToFrame(win, 4, 4, fit);
    ASSERT_EQ(full.size(), cv::Size(1280, 720));
    cv::Point maxLoc;
    cv::minMaxLoc(full, nullptr, nullptr, nullptr, &maxLoc);
    cv::Point2d expect = fit.toFrame(windowCentre(6, 4, 4, 4));
    EXPECT_LE(std::abs(maxLoc.x + 0.5 - expect.x), 1.5) << fitModeName(mode);
    EXPECT_LE(std::abs(maxLoc.y + 0.5 - expect.y), 1.5) << fitModeName(mode);
  }
}

TEST(Fusion, RankWeightsAndNegatives) {
  EXPECT_DOUBLE_EQ(rankWeight("inverse", 3, 5), 1.0 / 3);
  EXPECT_DOUBLE_EQ(rankWeight("linear", 1, 4), 1.0);
  EXPECT_DOUBLE_EQ(rankWeight("linear", 4, 4), 0.25);
  EXPECT_DOUBLE_EQ(rankWeight("equal", 2, 2), 1.0);
  EXPECT_THROW(rankWeight("inverse", 0, 2), Error);
  EXPECT_THROW(rankWeight("softmax", 1, 2), Error);

  cv::Mat a(2, 2, CV_32F, cv::Scalar(1.f)), b(2, 2, CV_32F, cv::Scalar(-0.5f)), n(2, 2, CV_32F, cv::Scalar(0.25f));
  cv::Mat f = fuseHeatmaps({{a, 1.0, false}, {b, 0.5, false}});
  EXPECT_NEAR(f.at<float>(0, 0), (1.0 - 0.25) / 1.5, 1e-6);  // weighted mean; negative values kept
  cv::Mat g = fuseHeatmaps({{a, 1.0, false}, {b, 0.5, false}, {n, 2.0, true}}, 3.0);
  EXPECT_NEAR(g.at<float>(0, 0), (1.0 - 0.25) / 1.5 - 3.0 * 0.25, 1e-6);
  EXPECT_LT(g.at<float>(1, 1), 0.f);  // no uint8 wrap: stays negative
  EXPECT_THROW(fuseHeatmaps({{n, 1.0, true}}), Error);
  EXPECT_THROW(fuseHeatmaps({{a, 0.0, false}}), Error);
  EXPECT_THROW(fuseHeatmaps({{a, 1.0, false}, {cv::Mat::zeros(3, 3, CV_32F), 1.0, false}}), Error);
}

}  // namespace
}  // namespace reef
