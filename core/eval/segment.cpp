#include "core/eval/segment.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <random>
#include <set>

#include "core/embed/descriptor.h"
#include "core/search/heatmap.h"
#include "core/util/error.h"
#include "core/util/job.h"

namespace reef {

namespace fs = std::filesystem;

namespace {

constexpr int kWindow = 128;  // exemplar window in square pixels (4 x 4 cells)
constexpr int kWindowCells = kWindow / kCellSize;
constexpr int kFrameChunk = 8;

std::map<std::string, std::string> imagesByStem(const std::string& dir, const char* what) {
  std::error_code ec;
  REEF_CHECK(fs::is_directory(dir, ec), dir, ": no such ", what, " folder");
  std::map<std::string, std::string> out;
  for (const auto& name : listImageNames(dir)) {  // core/video's one image-folder listing
    const fs::path path = fs::path(dir) / name;
    const std::string stem = path.stem().string();
    auto [pos, inserted] = out.emplace(stem, path.string());
    REEF_CHECK(inserted, dir, ": two ", what, " files share the name '", stem, "' (", pos->second, ", ", path.string(), ")");
  }
  REEF_CHECK(!out.empty(), dir, ": no ", what, " files in the folder");
  return out;
}

struct Prepared {
  std::string path;
  FrameFit fit;
  cv::Mat mask;        // original size, labels
  cv::Mat square;      // fitted image (kept for training windows)
  cv::Mat squareMask;  // labels in the square
  std::vector<float> grid;  // C x G x G
};

struct Window {
  int image = 0;  // index into the training pool
  int x = 0, y = 0;
};

}  // namespace

SegmentationImages pairImagesAndMasks(const std::string& imagesDir, const std::string& masksDir) {
  auto images = imagesByStem(imagesDir, "image");
  auto masks = imagesByStem(masksDir, "mask");
  SegmentationImages out;
  for (const auto& [stem, path] : images) {
    auto it = masks.find(stem);
    REEF_CHECK(it != masks.end(), path, ": no mask for this image in ", masksDir, " (expected ", stem, ".png)");
    out.images.push_back(path);
    out.masks.push_back(it->second);
  }
  return out;
}

cv::Mat maskToSquare(const cv::Mat& mask, int size) {
  REEF_CHECK(!mask.empty() && mask.type() == CV_8UC1, "maskToSquare: a CV_8UC1 mask is needed");
  const FrameFit fit = FrameFit::make(mask.cols, mask.rows, size, FitMode::Letterbox);
  const int rw = static_cast<int>(std::lround(mask.cols * fit.sx)), rh = static_cast<int>(std::lround(mask.rows * fit.sy));
  cv::Mat scaled;
  cv::resize(mask, scaled, cv::Size(rw, rh), 0, 0, cv::INTER_NEAREST);
  cv::Mat out(size, size, CV_8UC1, cv::Scalar(kIgnoreLabel));
  const int x0 = static_cast<int>(fit.ox), y0 = static_cast<int>(fit.oy);
  const cv::Rect dst = cv::Rect(x0, y0, rw, rh) & cv::Rect(0, 0, size, size);
  scaled(cv::Rect(dst.x - x0, dst.y - y0, dst.width, dst.height)).copyTo(out(dst));
  return out;
}

void addToConfusion(const cv::Mat& truth, const cv::Mat& prediction, std::vector<std::vector<std::int64_t>>& confusion) {
  REEF_CHECK(truth.type() == CV_8UC1 && prediction.type() == CV_8UC1 && truth.size() == prediction.size(),
             "confusion: truth and prediction must be label images of one size");
  const int k = static_cast<int>(confusion.size());
  for (int y = 0; y < truth.rows; ++y) {
    const uchar* t = truth.ptr<uchar>(y);
    const uchar* p = prediction.ptr<uchar>(y);
    for (int x = 0; x < truth.cols; ++x) {
      if (t[x] == kIgnoreLabel) continue;
      REEF_CHECK(t[x] < k && p[x] < k, "confusion: label ", int(t[x] < k ? p[x] : t[x]), " at (", x, ", ", y,
                 ") is not below ", k);
      ++confusion[t[x]][p[x]];
    }
  }
}

const OptionTable<SegmentOptions>& SegmentOptions::table() {
  using O = SegmentOptions;
  static const OptionTable<O> t =
      OptionTable<O>()
          .intList("shots", &O::shots, "exemplars per class", 1, 10000, 1, 1000)
          .integer("repeats", &O::repeats, "random draws of the exemplars per shot count", 1, 10000)
          .metavar("R")
          .uint64("seed", &O::seed, "seed of the exemplar draws")
          .metavar("S")
          .integer("frame_size", &O::frameSize, "square the images are letterboxed to", kWindow, 4096, kCellSize)
          .cliFlag("size")
          .real("purity", &O::purity, "share of one class in an exemplar window", 0.5, 1.0, true, false)
          .metavar("P")
          .named("centre", &O::centre, "heatmap centring: frame (against the image's mean descriptor, as searches) or none",
                 centreName, parseCentre, {"frame", "none"})
          .metavar("C");
  return t;
}

void SegmentOptions::check() const { table().check(*this); }

namespace {

// Reads, fits and (optionally) describes a labelled image set.
std::vector<Prepared> prepare(const SegmentationImages& set, const Palette& palette, int size, bool describe,
                              DescriptorBackend& backend, JobContext& ctx, const char* what, int& maxLabel) {
  std::vector<Prepared> out(set.images.size());
  for (std::size_t b = 0; b < set.images.size(); b += kFrameChunk) {
    ctx.checkCancelled();
    const std::size_t e = std::min(set.images.size(), b + kFrameChunk);
    std::vector<cv::Mat> squares;
    for (std::size_t i = b; i < e; ++i) {
      Prepared& p = out[i];
      p.path = set.images[i];
      cv::Mat img = readImageFile(set.images[i]);
      p.mask = readMask(set.masks[i], palette);
      REEF_CHECK(p.mask.size() == img.size(), set.masks[i], ": the mask is ", p.mask.cols, "x", p.mask.rows,
                 " but its image ", set.images[i], " is ", img.cols, "x", img.rows);
      for (int y = 0; y < p.mask.rows; ++y)
        for (int x = 0; x < p.mask.cols; ++x) {
          const int v = p.mask.at<uchar>(y, x);
          if (v == kIgnoreLabel) continue;
          if (palette.kind != Palette::Kind::Index || palette.classCount() > 0)
            REEF_CHECK(v < palette.classCount(), set.masks[i], ": label ", v, " at (", x, ", ", y, ") is not a class of ",
                       palette.describe());
          maxLabel = std::max(maxLabel, v);
        }
      p.fit = FrameFit::make(img.cols, img.rows, size, FitMode::Letterbox);
      p.square = p.fit.apply(img);
      p.squareMask = maskToSquare(p.mask, size);
      squares.push_back(p.square);
    }
    if (describe) {
      DescriptorBatch d = backend.describe(squares);
      for (std::size_t i = b; i < e; ++i) {
        const float* src = d.image(static_cast<int>(i - b));
        out[i].grid.assign(src, src + d.imageSize());
      }
    }
    ctx.report(static_cast<std::int64_t>(e), static_cast<std::int64_t>(set.images.size()),
               std::string("reading ") + what);
  }
  return out;
}

}  // namespace

SegmentResult evaluateSegmentation(const SegmentationImages& eval, const SegmentationImages& train, const Palette& palette,
                                   DescriptorBackend& backend, const SegmentOptions& options, JobContext& ctx) {
  options.check();
  REEF_CHECK(!eval.images.empty() && eval.images.size() == eval.masks.size(), "segment: no evaluation images");
  REEF_CHECK(train.images.size() == train.masks.size(), "segment: training images and masks differ in number");
  SegmentResult res;
  res.model = backend.modelName();
  res.dataset = fs::path(eval.images.front()).parent_path().string();
  res.palette = palette.describe();
  res.centre = centreName(options.centre);
  res.leaveOneOut = train.images.empty();
  const int size = options.frameSize;
  const int cells = size / kCellSize;

  int maxLabel = -1;
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<Prepared> evalSet = prepare(eval, palette, size, true, backend, ctx, "evaluation images", maxLabel);
  res.describeSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::vector<Prepared> trainOwn;
  if (!res.leaveOneOut) trainOwn = prepare(train, palette, size, false, backend, ctx, "training images", maxLabel);
  const std::vector<Prepared>& pool = res.leaveOneOut ? evalSet : trainOwn;
  res.images = static_cast<std::int64_t>(evalSet.size());
  res.trainImages = static_cast<std::int64_t>(pool.size());
  REEF_CHECK(maxLabel >= 0, "segment: every mask pixel is ignored (255)");

  int k = palette.classCount();
  if (palette.kind == Palette::Kind::Index && palette.names.empty()) {
    k = maxLabel + 1;
    for (int i = 0; i < k; ++i) res.classes.push_back(std::to_string(i));
  } else {
    res.classes = palette.names;
  }

  // Candidate windows per class over the training pool.
  std::vector<std::vector<Window>> windows(static_cast<std::size_t>(k));
  const int need = static_cast<int>(std::ceil(options.purity * kWindow * kWindow - 1e-9));
  for (std::size_t t = 0; t < pool.size(); ++t) {
    const cv::Mat& m = pool[t].squareMask;
    for (int y = 0; y + kWindow <= size; y += kCellSize)
      for (int x = 0; x + kWindow <= size; x += kCellSize) {
        std::vector<int> hist(256, 0);
        for (int yy = y; yy < y + kWindow; ++yy) {
          const uchar* row = m.ptr<uchar>(yy);
          for (int xx = x; xx < x + kWindow; ++xx) ++hist[row[xx]];
        }
        for (int c = 0; c < k; ++c)
          if (hist[static_cast<std::size_t>(c)] >= need)
            windows[static_cast<std::size_t>(c)].push_back({static_cast<int>(t), x, y});
      }
  }
  for (const auto& w : windows) res.windowsPerClass.push_back(static_cast<std::int64_t>(w.size()));
  std::vector<std::int64_t> truthPixels(static_cast<std::size_t>(k), 0);
  for (const Prepared& p : evalSet)
    for (int y = 0; y < p.mask.rows; ++y) {
      const uchar* row = p.mask.ptr<uchar>(y);
      for (int x = 0; x < p.mask.cols; ++x)
        if (row[x] < k) ++truthPixels[row[x]];
    }

  // Exemplar descriptors, described on first use and kept.
  std::map<std::tuple<int, int, int>, std::vector<float>> exemplarCache;
  const int channels = backend.channels();
  // A model's centre weighting weights every drawn window's cosine (descriptor.h).
  const std::vector<float> windowWeights = centreWeights(backend.centreSigma(), kWindowCells, kWindowCells);
  auto describeWindows = [&](const std::vector<const Window*>& ws) {
    std::vector<cv::Mat> crops;
    std::vector<std::tuple<int, int, int>> keys;
    for (const Window* w : ws) {
      auto key = std::make_tuple(w->image, w->x, w->y);
      if (exemplarCache.count(key) || std::find(keys.begin(), keys.end(), key) != keys.end()) continue;
      keys.push_back(key);
      crops.push_back(pool[static_cast<std::size_t>(w->image)].square(cv::Rect(w->x, w->y, kWindow, kWindow)).clone());
    }
    if (crops.empty()) return;
    DescriptorBatch d = backend.describe(crops);
    for (std::size_t i = 0; i < keys.size(); ++i)
      exemplarCache[keys[i]].assign(d.image(static_cast<int>(i)), d.image(static_cast<int>(i)) + d.imageSize());
  };

  const std::int64_t steps = static_cast<std::int64_t>(options.shots.size()) * options.repeats *
                             static_cast<std::int64_t>(evalSet.size());
  std::int64_t step = 0;
  for (int shots : options.shots) {
    const auto ts = std::chrono::steady_clock::now();
    SegmentShotResult r;
    r.shots = shots;
    r.confusion.assign(static_cast<std::size_t>(k), std::vector<std::int64_t>(static_cast<std::size_t>(k), 0));
    std::set<int> noted;
    for (int rep = 0; rep < options.repeats; ++rep) {
      std::vector<std::vector<std::int64_t>> conf(static_cast<std::size_t>(k),
                                                  std::vector<std::int64_t>(static_cast<std::size_t>(k), 0));
      for (std::size_t i = 0; i < evalSet.size(); ++i) {
        ctx.checkCancelled();
        const Prepared& img = evalSet[i];
        std::seed_seq seq{static_cast<std::uint32_t>(options.seed), static_cast<std::uint32_t>(options.seed >> 32),
                          static_cast<std::uint32_t>(rep), static_cast<std::uint32_t>(shots),
                          static_cast<std::uint32_t>(i)};
        std::mt19937_64 rng(seq);
        // Draw the exemplars of every class for this image.
        std::vector<std::vector<const Window*>> drawn(static_cast<std::size_t>(k));
        std::vector<const Window*> all;
        for (int c = 0; c < k; ++c) {
          std::vector<const Window*> cand;
          for (const Window& w : windows[static_cast<std::size_t>(c)])
            if (!res.leaveOneOut || w.image != static_cast<int>(i)) cand.push_back(&w);
          if (static_cast<int>(cand.size()) < shots) {
            if (!noted.count(c) && truthPixels[static_cast<std::size_t>(c)] > 0) {  // absent classes need no note
              noted.insert(c);
              const std::string note = "class " + res.classes[static_cast<std::size_t>(c)] + ": " +
                                       std::to_string(cand.size()) + " windows >= " +
                                       std::to_string(static_cast<int>(std::lround(options.purity * 100))) +
                                       "% pure in the training pool of " + fs::path(img.path).filename().string() +
                                       ", fewer than " + std::to_string(shots) + " shots: no heatmap there";
              r.notes.push_back(note);
              ctx.note(note);
            }
            continue;
          }
          for (int j = 0; j < shots; ++j) {
            std::uniform_int_distribution<std::size_t> pick(static_cast<std::size_t>(j), cand.size() - 1);
            std::swap(cand[static_cast<std::size_t>(j)], cand[pick(rng)]);
            drawn[static_cast<std::size_t>(c)].push_back(cand[static_cast<std::size_t>(j)]);
            all.push_back(cand[static_cast<std::size_t>(j)]);
          }
        }
        REEF_CHECK(!all.empty(), img.path, ": no class has ", shots, " exemplar windows in the training pool");
        describeWindows(all);
        // One fused heatmap per class, argmax per pixel.
        const GridView raw{img.grid.data(), channels, cells, cells};
        // Centring against this image's mean descriptor, as the search engine does.
        std::vector<GridView> drawnViews;
        for (int c = 0; c < k; ++c)
          for (const auto* w : drawn[static_cast<std::size_t>(c)]) {
            const auto& g = exemplarCache.at(std::make_tuple(w->image, w->x, w->y));
            drawnViews.push_back(GridView{g.data(), channels, kWindowCells, kWindowCells,
                                          windowWeights.empty() ? nullptr : windowWeights.data()});
          }
        CentredGrids centred;
        if (options.centre == Centre::Frame) centred = centreOnFrame(raw, drawnViews);
        const GridView frame = options.centre == Centre::Frame ? centred.frameView(raw) : raw;
        std::size_t drawnIndex = 0;
        cv::Mat best(img.mask.size(), CV_32F, cv::Scalar(-std::numeric_limits<float>::infinity()));
        cv::Mat label(img.mask.size(), CV_8UC1, cv::Scalar(0));
        for (int c = 0; c < k; ++c) {
          const auto& ex = drawn[static_cast<std::size_t>(c)];
          if (ex.empty()) continue;
          std::vector<WeightedMap> maps;
          for (std::size_t j = 0; j < ex.size(); ++j) {
            const GridView& view = drawnViews[drawnIndex];
            const GridView exemplar = options.centre == Centre::Frame ? centred.exemplarView(drawnIndex, view) : view;
            ++drawnIndex;
            WeightedMap wm;
            wm.map = slidingCosine(frame, exemplar);
            wm.weight = rankWeight("equal", static_cast<int>(j) + 1, static_cast<int>(ex.size()));
            maps.push_back(std::move(wm));
          }
          cv::Mat heat = upsampleToFrame(fuseHeatmaps(maps), kWindowCells, kWindowCells, img.fit);
          cv::Mat better = heat > best;
          heat.copyTo(best, better);
          label.setTo(cv::Scalar(c), better);
        }
        addToConfusion(img.mask, label, conf);
        ctx.report(++step, steps, "segmenting (" + std::to_string(shots) + " shots)");
      }
      for (int a = 0; a < k; ++a)
        for (int b = 0; b < k; ++b) r.confusion[static_cast<std::size_t>(a)][static_cast<std::size_t>(b)] +=
            conf[static_cast<std::size_t>(a)][static_cast<std::size_t>(b)];
      r.repeats.push_back(segmentationScores(conf));
    }
    auto series = [&](double SegmentationScores::*field) {
      std::vector<double> v;
      for (const auto& s : r.repeats) v.push_back(s.*field);
      return meanStd(v);
    };
    r.pixelAccuracy = series(&SegmentationScores::pixelAccuracy);
    r.meanAccuracy = series(&SegmentationScores::meanAccuracy);
    r.meanIoU = series(&SegmentationScores::meanIoU);
    r.frequencyWeightedIoU = series(&SegmentationScores::frequencyWeightedIoU);
    r.classIoU.assign(static_cast<std::size_t>(k), std::numeric_limits<double>::quiet_NaN());
    for (int c = 0; c < k; ++c) {
      std::vector<double> v;
      for (const auto& s : r.repeats)
        if (std::isfinite(s.iou[static_cast<std::size_t>(c)])) v.push_back(s.iou[static_cast<std::size_t>(c)]);
      if (!v.empty()) r.classIoU[static_cast<std::size_t>(c)] = meanStd(v).mean;
    }
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - ts).count();
    res.results.push_back(std::move(r));
  }
  return res;
}

Json SegmentResult::toJson() const {
  auto ms = [](const MeanStd& m) { return Json::object().set("mean", m.mean).set("std", m.std); };
  Json classesJ = Json::array();
  for (std::size_t c = 0; c < classes.size(); ++c)
    classesJ.push(Json::object().set("name", classes[c]).set("windows", windowsPerClass[c]));
  Json rows = Json::array();
  for (const auto& r : results) {
    Json iou = Json::object();
    for (std::size_t c = 0; c < classes.size(); ++c)
      iou.set(classes[c], std::isfinite(r.classIoU[c]) ? Json(r.classIoU[c]) : Json());
    Json confusionJ = Json::array();
    for (const auto& row : r.confusion) {
      Json rj = Json::array();
      for (auto v : row) rj.push(v);
      confusionJ.push(rj);
    }
    Json notesJ = Json::array();
    for (const auto& n : r.notes) notesJ.push(n);
    Json reps = Json::array();
    for (const auto& s : r.repeats) reps.push(s.toJson(classes));
    rows.push(Json::object()
                  .set("model", model)
                  .set("shots", r.shots)
                  .set("repeats", static_cast<int>(r.repeats.size()))
                  .set("mean_accuracy", ms(r.meanAccuracy))
                  .set("mean_iou", ms(r.meanIoU))
                  .set("frequency_weighted_iou", ms(r.frequencyWeightedIoU))
                  .set("pixel_accuracy", ms(r.pixelAccuracy))
                  .set("class_iou", iou)
                  .set("confusion", confusionJ)
                  .set("notes", notesJ)
                  .set("seconds", r.seconds)
                  .set("per_repeat", reps));
  }
  return Json::object()
      .set("task", "segment")
      .set("dataset", dataset)
      .set("model", model)
      .set("palette", palette)
      .set("centre", centre)
      .set("images", images)
      .set("train_images", trainImages)
      .set("leave_one_out", leaveOneOut)
      .set("classes", classesJ)
      .set("describe_seconds", describeSeconds)
      .set("results", rows);
}

}  // namespace reef
