// core/eval: the metrics against scikit-learn and hand-computed answers, the protocol's leakage
// rules (instrumented splits), mask decoding, the two evaluations end to end on small generated
// data, and bad input.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>

#include "core/embed/descriptor.h"
#include "core/eval/classify.h"
#include "core/eval/image_io.h"
#include "core/eval/metrics.h"
#include "core/eval/segment.h"
#include "core/search/heatmap.h"
#include "core/util/error.h"
#include "core/util/fileio.h"
#include "core/util/job.h"
#include "core/util/json.h"
#include "tests/common/centre_weighted_backend.h"
#include "tests/common/error_of.h"
#include "tests/common/temp_dir.h"

namespace fs = std::filesystem;
using namespace reef;

namespace {

void writeFile(const std::string& path, const std::string& text) {
  fs::create_directories(fs::path(path).parent_path());
  std::ofstream(path, std::ios::binary) << text;
}

// A patch of one colour family with noise: class c in {0: red, 1: green, 2: blue, 3: grey}.
cv::Mat colourPatch(int c, int size, std::mt19937& rng) {
  static const cv::Scalar base[] = {{40, 40, 200}, {40, 190, 50}, {200, 60, 40}, {128, 128, 128}};
  cv::Mat img(size, size, CV_8UC3, base[c]);
  cv::Mat noise(size, size, CV_8UC3);
  cv::randn(noise, cv::Scalar::all(0), cv::Scalar::all(25));
  cv::Mat out;
  cv::add(img, noise, out, cv::noArray(), CV_8UC3);
  (void)rng;
  return out;
}

// DIR/<class>/src<k>_<n>.png: `perClass[c]` patches of class c, `sources` source ids per class.
void makeImageFolder(const std::string& dir, const std::vector<int>& perClass, int sources, int size = 112) {
  std::mt19937 rng(5);
  const char* names[] = {"red", "green", "blue", "grey"};
  for (std::size_t c = 0; c < perClass.size(); ++c) {
    fs::create_directories(dir + "/" + names[c]);
    for (int n = 0; n < perClass[c]; ++n) {
      cv::Mat p = colourPatch(static_cast<int>(c), size, rng);
      cv::imwrite(dir + "/" + names[c] + "/src" + std::to_string(n % sources + 10 * static_cast<int>(c)) + "_" +
                      std::to_string(n) + ".png",
                  p);
    }
  }
}

std::unique_ptr<DescriptorBackend> classic() {
  BackendOptions o;
  o.backend = "classic";
  o.threads = 1;
  return createBackend(o);
}

// ---------------------------------------------------------------------------------------------
// Metrics against scikit-learn.

std::vector<std::pair<std::vector<int>, std::vector<int>>> metricCases() {
  std::vector<std::pair<std::vector<int>, std::vector<int>>> cases;
  std::mt19937 rng(42);
  // Imbalanced classes with noisy predictions biased towards class 0.
  {
    std::vector<int> t, p;
    const int counts[] = {60, 15, 4};
    for (int c = 0; c < 3; ++c)
      for (int i = 0; i < counts[c]; ++i) {
        t.push_back(c);
        const int r = static_cast<int>(rng() % 10);
        p.push_back(r < 6 ? c : (r < 9 ? 0 : static_cast<int>(rng() % 3)));
      }
    cases.emplace_back(t, p);
  }
  // A true class that is never predicted (precision 0/0 -> 0) and a label only predicted (recall 0/0).
  {
    std::vector<int> t, p;
    for (int i = 0; i < 40; ++i) {
      const int c = static_cast<int>(rng() % 4);
      t.push_back(c);
      int q = static_cast<int>(rng() % 3);  // never 3
      if (i % 13 == 0) q = 5;               // 5 is never true
      p.push_back(q);
    }
    cases.emplace_back(t, p);
  }
  // Nothing right at all, gaps in the labels.
  cases.push_back({{1, 1, 4, 4, 7}, {4, 7, 1, 7, 4}});
  // Perfect, one sample.
  cases.push_back({{2}, {2}});
  // Random, many classes.
  {
    std::vector<int> t, p;
    for (int i = 0; i < 300; ++i) {
      t.push_back(static_cast<int>(rng() % 9));
      p.push_back(rng() % 3 == 0 ? t.back() : static_cast<int>(rng() % 9));
    }
    cases.emplace_back(t, p);
  }
  return cases;
}

TEST(Metrics, ClassificationReportMatchesScikitLearn) {
  TempDir tmp("reef_eval");
  const auto cases = metricCases();
  std::string in;
  for (const auto& [t, p] : cases) {
    for (int v : t) in += std::to_string(v) + " ";
    in += ";";
    for (int v : p) in += std::to_string(v) + " ";
    in += "\n";
  }
  writeFile(tmp.path + "/in.txt", in);
  const std::string cmd = std::string(REEF_PYTHON) + " " + REEF_SOURCE_DIR + "/tests/core/eval/sklearn_report.py " +
                          tmp.path + "/in.txt " + tmp.path + "/out.json";
  const int rc = std::system(cmd.c_str());
  if (WIFEXITED(rc) && WEXITSTATUS(rc) == 3) GTEST_SKIP() << "scikit-learn is not installed for " << REEF_PYTHON;
  ASSERT_EQ(rc, 0) << cmd;
  const Json ref = Json::parse(readFile(tmp.path + "/out.json"));
  ASSERT_EQ(ref.items().size(), cases.size());
  for (std::size_t i = 0; i < cases.size(); ++i) {
    SCOPED_TRACE("case " + std::to_string(i));
    const ClassificationReport r = classificationReport(cases[i].first, cases[i].second);
    const Json& s = ref[i];
    EXPECT_NEAR(r.accuracy, s["accuracy"].asDouble(), 1e-9);
    EXPECT_NEAR(r.macroPrecision, s["macro avg"]["precision"].asDouble(), 1e-9);
    EXPECT_NEAR(r.macroRecall, s["macro avg"]["recall"].asDouble(), 1e-9);
    EXPECT_NEAR(r.macroF1, s["macro avg"]["f1-score"].asDouble(), 1e-9);
    EXPECT_NEAR(r.weightedPrecision, s["weighted avg"]["precision"].asDouble(), 1e-9);
    EXPECT_NEAR(r.weightedRecall, s["weighted avg"]["recall"].asDouble(), 1e-9);
    EXPECT_NEAR(r.weightedF1, s["weighted avg"]["f1-score"].asDouble(), 1e-9);
    // Same labels in the report (3 members besides the classes: accuracy, macro avg, weighted avg).
    ASSERT_EQ(r.perClass.size() + 3, s.members().size());
    for (const auto& c : r.perClass) {
      const Json& sc = s[std::to_string(c.label)];
      EXPECT_NEAR(c.precision, sc["precision"].asDouble(), 1e-9) << "label " << c.label;
      EXPECT_NEAR(c.recall, sc["recall"].asDouble(), 1e-9) << "label " << c.label;
      EXPECT_NEAR(c.f1, sc["f1-score"].asDouble(), 1e-9) << "label " << c.label;
      EXPECT_EQ(static_cast<double>(c.support), sc["support"].asDouble()) << "label " << c.label;
    }
  }
}

TEST(Metrics, ZeroDivisionAndImbalanceByHand) {
  // Class 2 is true twice and never predicted; class 0 dominates.
  const std::vector<int> t = {0, 0, 0, 0, 1, 2, 2};
  const std::vector<int> p = {0, 0, 0, 1, 1, 0, 1};
  const ClassificationReport r = classificationReport(t, p);
  ASSERT_EQ(r.perClass.size(), 3u);
  EXPECT_DOUBLE_EQ(r.accuracy, 4.0 / 7);
  EXPECT_DOUBLE_EQ(r.perClass[0].precision, 3.0 / 4);
  EXPECT_DOUBLE_EQ(r.perClass[0].recall, 3.0 / 4);
  EXPECT_DOUBLE_EQ(r.perClass[1].precision, 1.0 / 3);
  EXPECT_DOUBLE_EQ(r.perClass[2].precision, 0.0);
  EXPECT_DOUBLE_EQ(r.perClass[2].f1, 0.0);
  EXPECT_NEAR(r.weightedRecall, r.accuracy, 1e-15);  // weighted recall is always the accuracy
  EXPECT_NEAR(r.macroPrecision, (0.75 + 1.0 / 3 + 0) / 3, 1e-15);
  const auto m = confusionMatrix(t, p, 3);
  EXPECT_EQ(m[2][0], 1);
  EXPECT_EQ(m[2][1], 1);
  EXPECT_EQ(m[2][2], 0);
  EXPECT_THROW(classificationReport({}, {}), Error);
  EXPECT_THROW(classificationReport({0, 1}, {0}), Error);
}

TEST(Metrics, SegmentationOnHandMadeMasks) {
  // truth: row 0 class 0, row 1 class 1, last column ignored; class 2 only predicted, class 3 absent.
  cv::Mat truth = (cv::Mat_<uchar>(2, 5) << 0, 0, 0, 0, 255, 1, 1, 1, 1, 255);
  cv::Mat pred = (cv::Mat_<uchar>(2, 5) << 0, 0, 0, 1, 3, 1, 1, 2, 2, 0);
  std::vector<std::vector<std::int64_t>> conf(4, std::vector<std::int64_t>(4, 0));
  addToConfusion(truth, pred, conf);
  EXPECT_EQ(conf[0][0], 3);
  EXPECT_EQ(conf[0][1], 1);
  EXPECT_EQ(conf[1][1], 2);
  EXPECT_EQ(conf[1][2], 2);
  const SegmentationScores s = segmentationScores(conf);
  EXPECT_EQ(s.pixels, 8);
  EXPECT_DOUBLE_EQ(s.pixelAccuracy, 5.0 / 8);
  EXPECT_DOUBLE_EQ(s.meanAccuracy, (3.0 / 4 + 2.0 / 4) / 2);  // classes 2, 3 are never true
  EXPECT_DOUBLE_EQ(s.iou[0], 3.0 / 4);                          // 3 / (4 + 3 - 3)
  EXPECT_DOUBLE_EQ(s.iou[1], 2.0 / 5);                          // 2 / (4 + 3 - 2)
  EXPECT_DOUBLE_EQ(s.iou[2], 0.0);                              // predicted, never true
  EXPECT_TRUE(std::isnan(s.iou[3]));                            // neither: left out of the mean
  EXPECT_DOUBLE_EQ(s.meanIoU, (0.75 + 0.4 + 0.0) / 3);
  EXPECT_DOUBLE_EQ(s.frequencyWeightedIoU, (4 * 0.75 + 4 * 0.4) / 8);
  // A label beyond the matrix is refused.
  cv::Mat bad = pred.clone();
  bad.at<uchar>(0, 0) = 4;
  EXPECT_THROW(addToConfusion(truth, bad, conf), Error);
  std::vector<std::vector<std::int64_t>> empty(2, std::vector<std::int64_t>(2, 0));
  EXPECT_THROW(segmentationScores(empty), Error);
}

TEST(Metrics, MeanStdIsPopulation) {
  const MeanStd m = meanStd({1, 2, 3, 4});
  EXPECT_DOUBLE_EQ(m.mean, 2.5);
  EXPECT_DOUBLE_EQ(m.std, std::sqrt(1.25));
}

// ---------------------------------------------------------------------------------------------
// The protocol.

// The evaluation options' tables name the bad field (each front end words it: the CLI's flags).
TEST(Protocol, OptionTablesNameTheBadField) {
  auto field = [](auto check) {
    try {
      check();
    } catch (const OptionError& e) {
      return e.field() + " | " + e.what();
    }
    return std::string("ok");
  };
  ClassifyOptions c;
  EXPECT_EQ(field([&] { c.check(); }), "ok");
  c.shots.clear();
  EXPECT_EQ(field([&] { c.check(); }), "shots | shots takes 1 to 1000 values, got 0");
  c = ClassifyOptions();
  c.repeats = 0;
  EXPECT_EQ(field([&] { c.check(); }), "repeats | repeats must be in [1, 100000], got 0");
  SegmentOptions s;
  EXPECT_EQ(field([&] { s.check(); }), "ok");
  s.frameSize = 500;
  EXPECT_EQ(field([&] { s.check(); }), "frame_size | frame_size must be a multiple of 32 in [128, 4096], got 500");
  s = SegmentOptions();
  s.purity = 0.5;
  EXPECT_EQ(field([&] { s.check(); }), "purity | purity must be in (0.5, 1], got 0.5");
  s = SegmentOptions();
  s.centre = Centre::None;
  const SegmentOptions back = SegmentOptions::table().fromJson(SegmentOptions::table().toJson(s));
  EXPECT_EQ(back.centre, Centre::None);
  EXPECT_EQ(SegmentOptions::table().toJson(s).dump(),
            "{\"shots\":[1,5,10],\"repeats\":3,\"seed\":0,\"frame_size\":512,\"purity\":0.9,\"centre\":\"none\"}");
}

TEST(Protocol, QueriesNeverAreOrShareAGroupWithAnExemplar) {
  TempDir tmp("reef_eval");
  // 4 classes, 3 source groups per class, one class (grey) too small for 5 shots.
  makeImageFolder(tmp.path, {14, 9, 12, 5}, 3, 32);
  const PatchSet set = readImageFolder(tmp.path, "^[^/]+/src(\\d+)_");
  ASSERT_EQ(set.classes, (std::vector<std::string>{"blue", "green", "grey", "red"}));
  ASSERT_EQ(set.size(), 40u);
  ASSERT_EQ(set.groupNames.size(), 12u);
  for (int shots : {1, 2, 5}) {
    std::set<std::vector<int>> distinctDraws;
    for (int rep = 0; rep < 40; ++rep) {
      std::vector<int> skipped;
      const Split s = drawSplit(set, shots, 7, rep, &skipped);
      std::set<int> exemplars, exemplarGroups;
      for (int c : s.keptClasses) {
        ASSERT_EQ(static_cast<int>(s.exemplars[static_cast<std::size_t>(c)].size()), shots);
        for (int i : s.exemplars[static_cast<std::size_t>(c)]) {
          EXPECT_EQ(set.labels[static_cast<std::size_t>(i)], c);
          exemplars.insert(i);
          exemplarGroups.insert(set.groups[static_cast<std::size_t>(i)]);
        }
      }
      distinctDraws.insert(std::vector<int>(exemplars.begin(), exemplars.end()));
      for (int q : s.queries) {
        EXPECT_FALSE(exemplars.count(q)) << "patch " << q << " is its own exemplar";
        EXPECT_FALSE(exemplarGroups.count(set.groups[static_cast<std::size_t>(q)])) << "patch " << q;
      }
      // Every patch of a kept class outside the exemplars' groups is classified.
      std::size_t expected = 0;
      for (std::size_t i = 0; i < set.size(); ++i)
        if (std::find(s.keptClasses.begin(), s.keptClasses.end(), set.labels[i]) != s.keptClasses.end() &&
            !exemplarGroups.count(set.groups[i]))
          ++expected;
      EXPECT_EQ(s.queries.size(), expected);
      if (shots == 5) {
        EXPECT_EQ(skipped, std::vector<int>{2}) << "grey has 5 patches: not enough for 5 shots + 1 query";
        for (int q : s.queries) EXPECT_NE(set.labels[static_cast<std::size_t>(q)], 2);
      } else {
        EXPECT_TRUE(skipped.empty());
      }
    }
    EXPECT_GT(distinctDraws.size(), 10u) << "the repeats must draw different exemplars";
  }
  // Without a group pattern each patch is its own group: only the exemplars themselves are excluded.
  const PatchSet plain = readImageFolder(tmp.path);
  ASSERT_EQ(plain.groupNames.size(), plain.size());
  const Split s = drawSplit(plain, 2, 1, 0);
  EXPECT_EQ(s.queries.size(), plain.size() - 2 * s.keptClasses.size());
}

// eval classify's patch descriptors carry a centre-weighted model's weights (descriptor.h): each row
// is the unweighted row with every cell scaled by sqrt(a), normalised again.
TEST(Protocol, PatchDescriptorsCarryTheModelsCentreWeighting) {
  TempDir tmp("reef_eval_centre");
  makeImageFolder(tmp.path, {3, 3}, 2, 112);
  const PatchSet set = readImageFolder(tmp.path);
  SilentJobContext ctx;
  auto plainBackend = classic();
  test::CentreWeightedClassic weighted(0.375);
  const PatchDescriptors p = describePatches(set, *plainBackend, ctx), w = describePatches(set, weighted, ctx);
  ASSERT_EQ(p.n, w.n);
  ASSERT_EQ(p.dim, w.dim);
  const std::vector<float> a = centreWeights(0.375, 4, 4);
  double worst = 0, moved = 0;
  for (int i = 0; i < p.n; ++i) {
    std::vector<double> v(static_cast<std::size_t>(p.dim));
    double sq = 0;
    for (int k = 0; k < p.dim; ++k) {
      v[static_cast<std::size_t>(k)] = p.row(i)[k] * std::sqrt(double(a[static_cast<std::size_t>(k % 16)]));
      sq += v[static_cast<std::size_t>(k)] * v[static_cast<std::size_t>(k)];
    }
    for (int k = 0; k < p.dim; ++k) {
      worst = std::max(worst, std::fabs(v[static_cast<std::size_t>(k)] / std::sqrt(sq) - w.row(i)[k]));
      moved = std::max(moved, std::fabs(double(p.row(i)[k]) - w.row(i)[k]));
    }
  }
  EXPECT_LT(worst, 1e-5);
  EXPECT_GT(moved, 1e-3);
}

TEST(Protocol, ClassificationUsesTheInstrumentedSplits) {
  TempDir tmp("reef_eval");
  makeImageFolder(tmp.path, {12, 8, 10}, 4, 112);
  const PatchSet set = readImageFolder(tmp.path, "^[^/]+/src(\\d+)_");
  auto backend = classic();
  SilentJobContext ctx;
  const PatchDescriptors d = describePatches(set, *backend, ctx);
  ASSERT_EQ(d.n, 30);
  for (int i = 0; i < d.n; ++i) {
    double sq = 0;
    for (int k = 0; k < d.dim; ++k) sq += double(d.row(i)[k]) * d.row(i)[k];
    EXPECT_NEAR(sq, 1.0, 1e-5);
  }
  ClassifyOptions o;
  o.shots = {1, 3};
  o.repeats = 6;
  o.seed = 3;
  std::vector<std::vector<Split>> splits;
  const auto results = classifyPatches(set, d, o, ctx, &splits);
  ASSERT_EQ(results.size(), 2u);
  ASSERT_EQ(splits.size(), 2u);
  for (std::size_t k = 0; k < results.size(); ++k) {
    ASSERT_EQ(splits[k].size(), 6u);
    std::int64_t confusionTotal = 0;
    for (const auto& row : results[k].confusion)
      for (auto v : row) confusionTotal += v;
    std::int64_t queries = 0;
    for (int rep = 0; rep < 6; ++rep) {
      const Split again = drawSplit(set, o.shots[k], o.seed, rep);
      EXPECT_EQ(again.queries, splits[k][static_cast<std::size_t>(rep)].queries);
      EXPECT_EQ(again.exemplars, splits[k][static_cast<std::size_t>(rep)].exemplars);
      EXPECT_EQ(results[k].repeats[static_cast<std::size_t>(rep)].samples,
                static_cast<std::int64_t>(again.queries.size()));
      queries += static_cast<std::int64_t>(again.queries.size());
    }
    EXPECT_EQ(confusionTotal, queries);
    // Colour families are trivially separable by the classic backend's colour statistics.
    EXPECT_DOUBLE_EQ(results[k].accuracy.mean, 1.0);
    EXPECT_DOUBLE_EQ(results[k].macroF1.mean, 1.0);
  }
}

TEST(Protocol, LabelsAreTheClassFoldersNotTheColours) {
  // The same colour in two class folders cannot be told apart: accuracy must drop to chance-ish,
  // which a classifier reading anything but the descriptors (e.g. paths) would not show.
  TempDir tmp("reef_eval");
  std::mt19937 rng(1);
  for (const char* c : {"a", "b"}) {
    fs::create_directories(tmp.path + "/" + c);
    for (int i = 0; i < 20; ++i) cv::imwrite(tmp.path + "/" + c + "/" + std::to_string(i) + ".png", colourPatch(0, 64, rng));
  }
  auto backend = classic();
  SilentJobContext ctx;
  ClassifyOptions o;
  o.shots = {1};
  o.repeats = 20;
  const ClassifyResult r = evaluateClassification(tmp.path, "", *backend, o, ctx);
  EXPECT_LT(r.results[0].accuracy.mean, 0.75);
  EXPECT_GT(r.results[0].accuracy.mean, 0.25);
}

// ---------------------------------------------------------------------------------------------
// Masks and palettes.

TEST(Masks, SuimCodeIsThresholdedPerChannel) {
  // BGR pixels: reef (R, B high) with noise, water (all low), fish (R, G high), seafloor (all high).
  cv::Mat raw(1, 4, CV_8UC3);
  raw.at<cv::Vec3b>(0, 0) = {240, 20, 250};   // B G R -> 101 reef
  raw.at<cv::Vec3b>(0, 1) = {10, 127, 100};   // 000 water (127 is below the threshold)
  raw.at<cv::Vec3b>(0, 2) = {3, 200, 128};    // 110 fish (128 is at the threshold)
  raw.at<cv::Vec3b>(0, 3) = {255, 255, 255};  // 111 seafloor
  const Palette p = Palette::suim();
  cv::Mat m = decodeMask(raw, p, "test");
  EXPECT_EQ(p.names[m.at<uchar>(0, 0)], "reef");
  EXPECT_EQ(p.names[m.at<uchar>(0, 1)], "water");
  EXPECT_EQ(p.names[m.at<uchar>(0, 2)], "fish");
  EXPECT_EQ(p.names[m.at<uchar>(0, 3)], "seafloor");
  EXPECT_EQ(Palette::load("suim").names.size(), 8u);
}

TEST(Masks, PaletteFileColoursNamesAndIgnore) {
  TempDir tmp("reef_eval");
  writeFile(tmp.path + "/p.txt", "# my classes\nsand 200 180 120\ncoral 255 0 255\ncoral 250 0 250  # a second shade\nignore 0 0 0\n");
  const Palette p = Palette::load(tmp.path + "/p.txt");
  ASSERT_EQ(p.names, (std::vector<std::string>{"sand", "coral"}));
  cv::Mat raw(1, 4, CV_8UC3);
  raw.at<cv::Vec3b>(0, 0) = {120, 180, 200};  // BGR of sand
  raw.at<cv::Vec3b>(0, 1) = {250, 0, 250};
  raw.at<cv::Vec3b>(0, 2) = {0, 0, 0};
  raw.at<cv::Vec3b>(0, 3) = {255, 0, 255};
  cv::imwrite(tmp.path + "/m.png", raw);
  cv::Mat m = readMask(tmp.path + "/m.png", p);
  EXPECT_EQ(m.at<uchar>(0, 0), 0);
  EXPECT_EQ(m.at<uchar>(0, 1), 1);
  EXPECT_EQ(m.at<uchar>(0, 2), kIgnoreLabel);
  EXPECT_EQ(m.at<uchar>(0, 3), 1);
  raw.at<cv::Vec3b>(0, 2) = {1, 2, 3};
  const std::string e = errorOf([&] { decodeMask(raw, p, "mask.png"); });
  EXPECT_NE(e.find("mask.png"), std::string::npos) << e;
  EXPECT_NE(e.find("3 2 1"), std::string::npos) << e;
  EXPECT_NE(e.find("(2, 0)"), std::string::npos) << e;
  writeFile(tmp.path + "/bad.txt", "sand 200 180\n");
  const std::string e2 = errorOf([&] { Palette::load(tmp.path + "/bad.txt"); });
  EXPECT_NE(e2.find("bad.txt:1"), std::string::npos) << e2;
  writeFile(tmp.path + "/mixed.txt", "a 0\nb 1 2 3\n");
  EXPECT_NE(errorOf([&] { Palette::load(tmp.path + "/mixed.txt"); }).find("mixed.txt:2"), std::string::npos);
  writeFile(tmp.path + "/gap.txt", "a 0\nb 2\n");
  EXPECT_NE(errorOf([&] { Palette::load(tmp.path + "/gap.txt"); }).find("gap.txt:2"), std::string::npos);
  writeFile(tmp.path + "/dup.txt", "a 1 2 3\nb 1 2 3\n");
  EXPECT_NE(errorOf([&] { Palette::load(tmp.path + "/dup.txt"); }).find("dup.txt:2"), std::string::npos);
}

TEST(Masks, IndexMasksAndLetterboxedSquares) {
  TempDir tmp("reef_eval");
  cv::Mat m(60, 120, CV_8UC1, cv::Scalar(1));
  m(cv::Rect(0, 0, 60, 60)).setTo(0);
  m.at<uchar>(5, 100) = 255;
  cv::imwrite(tmp.path + "/m.png", m);
  cv::Mat back = readMask(tmp.path + "/m.png", Palette::index());
  EXPECT_EQ(cv::countNonZero(back != m), 0);
  cv::Mat colour(4, 4, CV_8UC3, cv::Scalar(0, 0, 255));
  cv::imwrite(tmp.path + "/c.png", colour);
  // The core names the option by its key (each front end words it: the CLI "--palette").
  EXPECT_NE(errorOf([&] { readMask(tmp.path + "/c.png", Palette::index()); }).find("colour mask; give palette suim or a palette file"),
            std::string::npos);
  // Names for index values.
  writeFile(tmp.path + "/names.txt", "sand 0\ncoral 1  # index 1\n");
  const Palette named = Palette::load(tmp.path + "/names.txt");
  EXPECT_EQ(named.kind, Palette::Kind::Index);
  EXPECT_EQ(named.names, (std::vector<std::string>{"sand", "coral"}));
  EXPECT_EQ(cv::countNonZero(readMask(tmp.path + "/m.png", named) != m), 0);
  // 120 x 60 into 128: scale 128/120, height 64, centred: rows [32, 96) hold the mask.
  cv::Mat sq = maskToSquare(m, 128);
  ASSERT_EQ(sq.size(), cv::Size(128, 128));
  EXPECT_EQ(sq.at<uchar>(10, 64), kIgnoreLabel);
  EXPECT_EQ(sq.at<uchar>(120, 64), kIgnoreLabel);
  EXPECT_EQ(sq.at<uchar>(40, 10), 0);
  EXPECT_EQ(sq.at<uchar>(40, 120), 1);
}

// ---------------------------------------------------------------------------------------------
// Segmentation end to end.

// Images of three colour classes in vertical bands (widths vary), index masks, 255 on a border.
void makeSegmentationSet(const std::string& dir, int images) {
  fs::create_directories(dir + "/images");
  fs::create_directories(dir + "/masks");
  std::mt19937 rng(9);
  for (int i = 0; i < images; ++i) {
    const int w = 320, h = 256;
    cv::Mat img(h, w, CV_8UC3), mask(h, w, CV_8UC1);
    const int a = 96 + 16 * (i % 3), b = 208 + 8 * (i % 2);
    const int order[3] = {i % 3, (i + 1) % 3, (i + 2) % 3};
    for (int band = 0; band < 3; ++band) {
      const int x0 = band == 0 ? 0 : (band == 1 ? a : b), x1 = band == 0 ? a : (band == 1 ? b : w);
      const cv::Rect r(x0, 0, x1 - x0, h);
      colourPatch(order[band], h, rng)(cv::Rect(0, 0, x1 - x0, h)).copyTo(img(r));
      mask(r).setTo(order[band]);
    }
    mask.row(0).setTo(255);
    cv::imwrite(dir + "/images/im" + std::to_string(i) + ".jpg", img);
    cv::imwrite(dir + "/masks/im" + std::to_string(i) + ".png", mask);
  }
}

TEST(Segment, ColourBandsAreSegmentedLeaveOneOut) {
  TempDir tmp("reef_eval");
  makeSegmentationSet(tmp.path, 4);
  const SegmentationImages set = pairImagesAndMasks(tmp.path + "/images", tmp.path + "/masks");
  ASSERT_EQ(set.images.size(), 4u);
  auto backend = classic();
  SilentJobContext ctx;
  SegmentOptions o;
  o.shots = {1, 3};
  o.repeats = 2;
  const SegmentResult r = evaluateSegmentation(set, {}, Palette::index(), *backend, o, ctx);
  ASSERT_EQ(r.classes.size(), 3u);
  ASSERT_EQ(r.results.size(), 2u);
  for (auto w : r.windowsPerClass) EXPECT_GT(w, 0);
  for (const auto& s : r.results) {
    // Every labelled pixel is counted once per repeat (row 0 ignored).
    for (const auto& rep : s.repeats) EXPECT_EQ(rep.pixels, 4 * 255 * 320);
    // Colour bands: only the band borders (half a window of blur) may be wrong.
    EXPECT_GT(s.pixelAccuracy.mean, 0.85) << s.shots << " shots";
    EXPECT_GT(s.meanIoU.mean, 0.75) << s.shots << " shots";
  }
  // Named index classes: the names are used, and a mask value beyond them is refused.
  writeFile(tmp.path + "/two.txt", "a 0\nb 1\n");
  const std::string e = errorOf([&] { evaluateSegmentation(set, {}, Palette::load(tmp.path + "/two.txt"), *backend, o, ctx); });
  EXPECT_NE(e.find("label 2"), std::string::npos) << e;
  writeFile(tmp.path + "/three.txt", "red 0\ngreen 1\nblue 2\n");
  o.shots = {1};
  o.repeats = 1;
  EXPECT_EQ(evaluateSegmentation(set, {}, Palette::load(tmp.path + "/three.txt"), *backend, o, ctx).classes,
            (std::vector<std::string>{"red", "green", "blue"}));
  // Training windows from a separate set give the same kind of result.
  TempDir train;
  makeSegmentationSet(train.path, 2);
  const SegmentationImages t = pairImagesAndMasks(train.path + "/images", train.path + "/masks");
  o.shots = {2};
  o.repeats = 1;
  const SegmentResult r2 = evaluateSegmentation(set, t, Palette::index(), *backend, o, ctx);
  EXPECT_FALSE(r2.leaveOneOut);
  EXPECT_EQ(r2.trainImages, 2);
  EXPECT_GT(r2.results[0].meanIoU.mean, 0.75);
}

TEST(Segment, FusingWindowMapsBeforeUpsamplingIsExact) {
  std::mt19937 rng(3);
  std::normal_distribution<float> n;
  std::vector<float> f(8 * 16 * 16);
  for (auto& v : f) v = n(rng);
  const FrameFit fit = FrameFit::make(640, 480);
  std::vector<WeightedMap> windows, full;
  for (int e = 0; e < 3; ++e) {
    std::vector<float> ex(8 * 16);
    for (auto& v : ex) v = n(rng);
    WeightedMap w;
    w.map = slidingCosine({f.data(), 8, 16, 16}, {ex.data(), 8, 4, 4});
    windows.push_back(w);
    WeightedMap u;
    u.map = upsampleToFrame(w.map, 4, 4, fit);
    full.push_back(u);
  }
  cv::Mat a = upsampleToFrame(fuseHeatmaps(windows), 4, 4, fit), b = fuseHeatmaps(full);
  EXPECT_LT(cv::norm(a, b, cv::NORM_INF), 1e-5);
}

// ---------------------------------------------------------------------------------------------
// Bad input: clear errors that name the thing.

TEST(BadInput, FoldersImagesAndMasks) {
  TempDir tmp("reef_eval");
  SilentJobContext ctx;
  auto backend = classic();
  ClassifyOptions o;
  o.shots = {1};
  o.repeats = 1;
  // Missing and empty folders.
  EXPECT_NE(errorOf([&] { readImageFolder(tmp.path + "/nope"); }).find("no such folder"), std::string::npos);
  fs::create_directories(tmp.path + "/empty");
  EXPECT_NE(errorOf([&] { readImageFolder(tmp.path + "/empty"); }).find("no class folders"), std::string::npos);
  fs::create_directories(tmp.path + "/noimages/a");
  EXPECT_NE(errorOf([&] { readImageFolder(tmp.path + "/noimages"); }).find("no images"), std::string::npos);
  // A split root.
  makeImageFolder(tmp.path + "/split/test", {3, 3}, 3, 32);
  EXPECT_NE(errorOf([&] { readImageFolder(tmp.path + "/split"); }).find("split root"), std::string::npos);
  // An undecodable image is named.
  makeImageFolder(tmp.path + "/broken", {4, 4}, 4, 32);
  writeFile(tmp.path + "/broken/green/zz_bad.png", "not a png");
  const std::string e = errorOf([&] { evaluateClassification(tmp.path + "/broken", "", *backend, o, ctx); });
  EXPECT_NE(e.find("green/zz_bad.png"), std::string::npos) << e;
  EXPECT_NE(errorOf([&] { readImageFolder(tmp.path + "/broken", "(["); }).find("regular expression"),
            std::string::npos);
  // Segmentation: a missing mask and a mask of the wrong size are named.
  makeSegmentationSet(tmp.path + "/seg", 2);
  fs::remove(tmp.path + "/seg/masks/im1.png");
  const std::string e2 = errorOf([&] { pairImagesAndMasks(tmp.path + "/seg/images", tmp.path + "/seg/masks"); });
  EXPECT_NE(e2.find("im1.jpg"), std::string::npos) << e2;
  EXPECT_NE(e2.find("no mask"), std::string::npos) << e2;
  cv::imwrite(tmp.path + "/seg/masks/im1.png", cv::Mat(10, 10, CV_8UC1, cv::Scalar(0)));
  const SegmentationImages set = pairImagesAndMasks(tmp.path + "/seg/images", tmp.path + "/seg/masks");
  SegmentOptions so;
  so.shots = {1};
  so.repeats = 1;
  const std::string e3 = errorOf([&] { evaluateSegmentation(set, {}, Palette::index(), *backend, so, ctx); });
  EXPECT_NE(e3.find("im1.png"), std::string::npos) << e3;
  EXPECT_NE(e3.find("10x10"), std::string::npos) << e3;
  // Too few classes with enough patches.
  makeImageFolder(tmp.path + "/tiny", {2, 2}, 2, 32);
  o.shots = {2};
  EXPECT_NE(errorOf([&] { evaluateClassification(tmp.path + "/tiny", "", *backend, o, ctx); }).find("fewer than two"),
            std::string::npos);
}

}  // namespace
