#include "core/embed/image_input.h"
#include "core/search/heatmap.h"

#include <opencv2/imgproc.hpp>

#include <Eigen/Dense>

#include <algorithm>
#include <map>
#include <cmath>
#include <functional>
#include <vector>

#include "core/util/error.h"

namespace reef {

namespace {

constexpr int kCell = 32;  // pixels per descriptor cell (kCellSize of core/embed)

void checkGrid(const GridView& g, const char* what) {
  REEF_CHECK(g.data != nullptr && g.channels > 0 && g.rows > 0 && g.cols > 0, "heatmap: empty ", what,
             " descriptor grid");
}

void checkPair(const GridView& frame, const GridView& exemplar) {
  checkGrid(frame, "frame");
  checkGrid(exemplar, "exemplar");
  REEF_CHECK(frame.channels == exemplar.channels, "heatmap: the exemplar has ", exemplar.channels,
             " channels and the frame ", frame.channels, " (descriptors of different backends?)");
  REEF_CHECK(exemplar.rows <= frame.rows && exemplar.cols <= frame.cols, "heatmap: the exemplar grid (",
             exemplar.rows, "x", exemplar.cols, " cells) is larger than the frame grid (", frame.rows, "x",
             frame.cols, ")");
}

// Bilinear interpolation from window values to n output positions whose continuous square
// coordinates are pos(k): between window centres first + step * t, clamped. Two taps per output
// (i0, i1 with weights w0, w1), the sparse form of the n x windows interpolation matrix.
struct Taps {
  std::vector<int> i0, i1;
  std::vector<float> w0, w1;
};

Taps interpolationTaps(int n, int windows, double first, double step, const std::function<double(int)>& pos) {
  Taps t;
  t.i0.resize(static_cast<std::size_t>(n));
  t.i1.resize(static_cast<std::size_t>(n));
  t.w0.resize(static_cast<std::size_t>(n));
  t.w1.resize(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) {
    double u = (pos(k) - first) / step;
    u = std::min(std::max(u, 0.0), static_cast<double>(windows - 1));
    const int i0 = std::min(static_cast<int>(std::floor(u)), windows - 1);
    const int i1 = std::min(i0 + 1, windows - 1);
    const double f = u - i0;
    const auto kk = static_cast<std::size_t>(k);
    t.i0[kk] = i0;
    t.i1[kk] = i1;
    t.w0[kk] = static_cast<float>(1.0 - f);
    t.w1[kk] = static_cast<float>(f);
  }
  return t;
}

// out = Ry * windows * Rx^T with the two-tap forms of Ry and Rx: rows first (outRows x windows'
// columns, cheap), then two taps per output pixel. 2 multiply-adds per pixel where the dense
// products took windows.cols of them (a 1080p frame: about 2 ms instead of 30).
cv::Mat separableUpsample(const cv::Mat& windows, int exemplarRows, int exemplarCols, int outRows, int outCols,
                          const std::function<double(int)>& rowPos, const std::function<double(int)>& colPos) {
  REEF_CHECK(!windows.empty() && windows.type() == CV_32F, "heatmap: window map must be CV_32F and non-empty");
  const double firstY = kCell * (exemplarRows / 2.0), firstX = kCell * (exemplarCols / 2.0);
  const Taps ry = interpolationTaps(outRows, windows.rows, firstY, kCell, rowPos);
  const Taps rx = interpolationTaps(outCols, windows.cols, firstX, kCell, colPos);
  const int nw = windows.cols;
  std::vector<float> tmp(static_cast<std::size_t>(nw));
  cv::Mat out(outRows, outCols, CV_32F);
  const int* x0 = rx.i0.data();
  const int* x1 = rx.i1.data();
  const float* a0 = rx.w0.data();
  const float* a1 = rx.w1.data();
  for (int y = 0; y < outRows; ++y) {
    const auto yy = static_cast<std::size_t>(y);
    const float* r0 = windows.ptr<float>(ry.i0[yy]);
    const float* r1 = windows.ptr<float>(ry.i1[yy]);
    const float b0 = ry.w0[yy], b1 = ry.w1[yy];
    for (int c = 0; c < nw; ++c) tmp[static_cast<std::size_t>(c)] = b0 * r0[c] + b1 * r1[c];
    float* o = out.ptr<float>(y);
    const float* t = tmp.data();
    for (int x = 0; x < outCols; ++x) o[x] = a0[x] * t[x0[x]] + a1[x] * t[x1[x]];
  }
  return out;
}

}  // namespace

const char* fitModeName(FitMode mode) {
  switch (mode) {
    case FitMode::Letterbox: return "letterbox";
    case FitMode::Crop: return "crop";
    case FitMode::Squash: return "squash";
  }
  return "?";
}

FitMode parseFitMode(const std::string& s) {
  if (s == "letterbox") return FitMode::Letterbox;
  if (s == "crop") return FitMode::Crop;
  if (s == "squash") return FitMode::Squash;
  REEF_FAIL("unknown frame fit '", s, "' (letterbox, crop or squash)");
}

FrameFit FrameFit::make(int width, int height, int size, FitMode mode) {
  REEF_CHECK(width > 0 && height > 0, "heatmap: empty frame");
  REEF_CHECK(size >= kCell && size % kCell == 0, "heatmap: the square size must be a positive multiple of ", kCell,
             " (got ", size, ")");
  FrameFit f;
  f.mode = mode;
  f.size = size;
  f.width = width;
  f.height = height;
  if (mode == FitMode::Squash) {
    f.sx = static_cast<double>(size) / width;
    f.sy = static_cast<double>(size) / height;
    return f;
  }
  const double s = (mode == FitMode::Letterbox) ? static_cast<double>(size) / std::max(width, height)
                                                 : static_cast<double>(size) / std::min(width, height);
  const int rw = std::max(1, static_cast<int>(std::lround(width * s)));
  const int rh = std::max(1, static_cast<int>(std::lround(height * s)));
  f.sx = static_cast<double>(rw) / width;  // what cv::resize to rw x rh does exactly
  f.sy = static_cast<double>(rh) / height;
  f.ox = std::floor((size - rw) / 2.0);     // >= 0 for letterbox (padding), <= 0 for crop
  f.oy = std::floor((size - rh) / 2.0);
  return f;
}

cv::Mat FrameFit::apply(const cv::Mat& frame) const {
  REEF_CHECK(!frame.empty() && frame.type() == CV_8UC3, "heatmap: the frame must be a non-empty BGR image");
  REEF_CHECK(frame.cols == width && frame.rows == height, "heatmap: frame is ", frame.cols, "x", frame.rows,
             ", the fit was made for ", width, "x", height);
  const int rw = static_cast<int>(std::lround(width * sx)), rh = static_cast<int>(std::lround(height * sy));
  const cv::Mat scaled = resizeForDescriptor(frame, cv::Size(rw, rh));
  if (mode == FitMode::Squash) return scaled.clone();
  cv::Mat out(size, size, CV_8UC3, cv::Scalar::all(0));
  // Intersection of the scaled frame placed at (ox, oy) with the square.
  const int x0 = static_cast<int>(ox), y0 = static_cast<int>(oy);
  const cv::Rect dst = cv::Rect(x0, y0, rw, rh) & cv::Rect(0, 0, size, size);
  scaled(cv::Rect(dst.x - x0, dst.y - y0, dst.width, dst.height)).copyTo(out(dst));
  return out;
}

cv::Point2d FrameFit::toSquare(cv::Point2d p) const { return {p.x * sx + ox, p.y * sy + oy}; }
cv::Point2d FrameFit::toFrame(cv::Point2d p) const { return {(p.x - ox) / sx, (p.y - oy) / sy}; }

cv::Mat slidingCosine(const GridView& frame, const GridView& exemplar) {
  return slidingCosineBatch(frame, {exemplar}).front();
}

std::vector<cv::Mat> slidingCosineBatch(const GridView& frame, const std::vector<GridView>& exemplars) {
  checkGrid(frame, "frame");
  const int C = frame.channels, H = frame.rows, W = frame.cols;
  std::vector<int> offset(exemplars.size() + 1, 0);
  for (std::size_t k = 0; k < exemplars.size(); ++k) {
    checkPair(frame, exemplars[k]);
    offset[k + 1] = offset[k] + exemplars[k].rows * exemplars[k].cols;
  }
  std::vector<cv::Mat> out;
  if (exemplars.empty()) return out;
  using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  Eigen::Map<const RowMat> f(frame.data, C, H * W);
  RowMat e(C, offset.back());
  for (std::size_t k = 0; k < exemplars.size(); ++k) {
    e.middleCols(offset[k], offset[k + 1] - offset[k]) =
        Eigen::Map<const RowMat>(exemplars[k].data, C, exemplars[k].rows * exemplars[k].cols);
    if (const float* a = exemplars[k].weights)  // sum_i a_i <window cell i, exemplar cell i>
      for (int q = 0; q < exemplars[k].rows * exemplars[k].cols; ++q) e.col(offset[k] + q) *= a[q];
  }
  // D(p, q) = <frame cell p, exemplar cell q>: (HW x C) * (C x Q).
  const RowMat d = f.transpose() * e;
  // Squared norm of every frame cell (double accumulation) and its 2-D prefix sums for window norms.
  std::vector<double> cellSq(static_cast<std::size_t>(H) * W, 0.0);
  for (int c = 0; c < C; ++c) {
    const float* row = frame.data + static_cast<std::size_t>(c) * H * W;
    for (int p = 0; p < H * W; ++p) cellSq[p] += static_cast<double>(row[p]) * row[p];
  }
  std::vector<double> prefix(static_cast<std::size_t>(H + 1) * (W + 1), 0.0);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      prefix[(y + 1) * (W + 1) + x + 1] = cellSq[y * W + x] + prefix[y * (W + 1) + x + 1] +
                                          prefix[(y + 1) * (W + 1) + x] - prefix[y * (W + 1) + x];
  // Weighted window norms, once per weights array (exemplars of one model and size share theirs).
  std::map<const float*, std::vector<double>> weightedSq;
  for (std::size_t k = 0; k < exemplars.size(); ++k) {
    const GridView& ex = exemplars[k];
    const int h = ex.rows, w = ex.cols, outH = H - h + 1, outW = W - w + 1;
    const float* a = ex.weights;
    const std::vector<double>* windowSq = nullptr;
    if (a) {
      auto [it, fresh] = weightedSq.try_emplace(a);
      if (fresh) {
        it->second.assign(static_cast<std::size_t>(outH) * static_cast<std::size_t>(outW), 0.0);
        for (int i = 0; i < outH; ++i)
          for (int j = 0; j < outW; ++j) {
            double sq = 0;
            for (int dy = 0; dy < h; ++dy)
              for (int dx = 0; dx < w; ++dx) sq += a[dy * w + dx] * cellSq[(i + dy) * W + j + dx];
            it->second[static_cast<std::size_t>(i) * outW + j] = sq;
          }
      }
      windowSq = &it->second;
    }
    double exSq = 0;
    for (std::size_t i = 0; i < static_cast<std::size_t>(C) * h * w; ++i)
      exSq += static_cast<double>(ex.data[i]) * ex.data[i] * (a ? a[i % (static_cast<std::size_t>(h) * w)] : 1.0f);
    const double exNorm = std::sqrt(exSq);
    cv::Mat m(outH, outW, CV_32F);
    for (int i = 0; i < outH; ++i) {
      for (int j = 0; j < outW; ++j) {
        double dot = 0;
        for (int dy = 0; dy < h; ++dy) {
          const float* drow = d.data() + static_cast<std::size_t>((i + dy) * W + j) * d.cols() + offset[k] + dy * w;
          for (int dx = 0; dx < w; ++dx) dot += drow[static_cast<std::size_t>(dx) * d.cols() + dx];
        }
        const double sq = windowSq ? (*windowSq)[static_cast<std::size_t>(i) * outW + j]
                                   : prefix[(i + h) * (W + 1) + j + w] - prefix[i * (W + 1) + j + w] -
                                         prefix[(i + h) * (W + 1) + j] + prefix[i * (W + 1) + j];
        const double denom = std::sqrt(std::max(sq, 0.0)) * exNorm;
        m.at<float>(i, j) = denom > 0 ? static_cast<float>(std::clamp(dot / denom, -1.0, 1.0)) : 0.0f;
      }
    }
    out.push_back(m);
  }
  return out;
}

cv::Mat slidingCosineReference(const GridView& frame, const GridView& exemplar) {
  checkPair(frame, exemplar);
  const int C = frame.channels, H = frame.rows, W = frame.cols, h = exemplar.rows, w = exemplar.cols;
  auto F = [&](int c, int y, int x) { return static_cast<double>(frame.data[(static_cast<std::size_t>(c) * H + y) * W + x]); };
  auto E = [&](int c, int y, int x) { return static_cast<double>(exemplar.data[(static_cast<std::size_t>(c) * h + y) * w + x]); };
  auto A = [&](int y, int x) { return exemplar.weights ? static_cast<double>(exemplar.weights[y * w + x]) : 1.0; };
  cv::Mat out(H - h + 1, W - w + 1, CV_32F);
  for (int i = 0; i + h <= H; ++i) {
    for (int j = 0; j + w <= W; ++j) {
      double dot = 0, nf = 0, ne = 0;
      for (int c = 0; c < C; ++c)
        for (int y = 0; y < h; ++y)
          for (int x = 0; x < w; ++x) {
            const double a = F(c, i + y, j + x), b = E(c, y, x), wt = A(y, x);
            dot += wt * a * b;
            nf += wt * a * a;
            ne += wt * b * b;
          }
      out.at<float>(i, j) = (nf > 0 && ne > 0) ? static_cast<float>(dot / std::sqrt(nf * ne)) : 0.0f;
    }
  }
  return out;
}

const char* centreName(Centre centre) { return centre == Centre::Frame ? "frame" : "none"; }

Centre parseCentre(const std::string& s) {
  if (s == "frame") return Centre::Frame;
  if (s == "none") return Centre::None;
  REEF_FAIL("unknown centring '", s, "' (expected frame or none)");
}

CentredGrids centreOnFrame(const GridView& frame, const std::vector<GridView>& exemplars) {
  REEF_CHECK(frame.data && frame.channels > 0 && frame.rows > 0 && frame.cols > 0, "heatmap: empty frame grid");
  const std::size_t cells = static_cast<std::size_t>(frame.rows) * static_cast<std::size_t>(frame.cols);
  std::vector<double> mean(static_cast<std::size_t>(frame.channels), 0.0);
  CentredGrids out;
  out.frame.assign(frame.data, frame.data + cells * static_cast<std::size_t>(frame.channels));
  for (int c = 0; c < frame.channels; ++c) {
    double sum = 0;
    float* row = out.frame.data() + static_cast<std::size_t>(c) * cells;
    for (std::size_t i = 0; i < cells; ++i) sum += row[i];
    mean[static_cast<std::size_t>(c)] = sum / static_cast<double>(cells);
    const float m = static_cast<float>(mean[static_cast<std::size_t>(c)]);
    for (std::size_t i = 0; i < cells; ++i) row[i] -= m;
  }
  out.exemplars.reserve(exemplars.size());
  for (const auto& e : exemplars) {
    REEF_CHECK(e.channels == frame.channels, "heatmap: the exemplar has ", e.channels, " channels, the frame ",
               frame.channels);
    const std::size_t ecells = static_cast<std::size_t>(e.rows) * static_cast<std::size_t>(e.cols);
    std::vector<float> g(e.data, e.data + ecells * static_cast<std::size_t>(e.channels));
    for (int c = 0; c < e.channels; ++c) {
      const float m = static_cast<float>(mean[static_cast<std::size_t>(c)]);
      float* row = g.data() + static_cast<std::size_t>(c) * ecells;
      for (std::size_t i = 0; i < ecells; ++i) row[i] -= m;
    }
    out.exemplars.push_back(std::move(g));
  }
  return out;
}

cv::Point2d windowCentre(int i, int j, int exemplarRows, int exemplarCols) {
  return {kCell * (j + exemplarCols / 2.0), kCell * (i + exemplarRows / 2.0)};
}

cv::Mat upsampleToSquare(const cv::Mat& windows, int exemplarRows, int exemplarCols, int size) {
  auto centre = [](int k) { return k + 0.5; };  // pixel k covers [k, k + 1)
  return separableUpsample(windows, exemplarRows, exemplarCols, size, size, centre, centre);
}

cv::Mat upsampleToFrame(const cv::Mat& windows, int exemplarRows, int exemplarCols, const FrameFit& fit) {
  auto row = [&](int y) { return (y + 0.5) * fit.sy + fit.oy; };
  auto col = [&](int x) { return (x + 0.5) * fit.sx + fit.ox; };
  return separableUpsample(windows, exemplarRows, exemplarCols, fit.height, fit.width, row, col);
}

double rankWeight(const std::string& rule, int rank, int count) {
  REEF_CHECK(rank >= 1 && count >= rank, "heatmap: rank ", rank, " of ", count);
  if (rule == "inverse") return 1.0 / rank;
  if (rule == "linear") return static_cast<double>(count - rank + 1) / count;
  if (rule == "equal") return 1.0;
  REEF_FAIL("unknown rank weighting '", rule, "' (inverse, linear or equal)");
}

cv::Mat fuseHeatmaps(const std::vector<WeightedMap>& maps, double negativeGain) {
  REEF_CHECK(std::isfinite(negativeGain) && negativeGain >= 0, "heatmap: the negative gain must be >= 0");
  cv::Mat pos, neg;
  double wp = 0, wn = 0;
  for (const auto& m : maps) {
    REEF_CHECK(!m.map.empty() && m.map.type() == CV_32F, "heatmap: fusion needs CV_32F maps");
    REEF_CHECK(std::isfinite(m.weight) && m.weight > 0, "heatmap: exemplar weights must be > 0 (got ", m.weight, ")");
    REEF_CHECK(m.map.size() == maps.front().map.size(), "heatmap: fusion needs maps of one size");
    cv::Mat& acc = m.negative ? neg : pos;
    if (acc.empty()) acc = cv::Mat::zeros(m.map.size(), CV_32F);
    cv::scaleAdd(m.map, m.weight, acc, acc);
    (m.negative ? wn : wp) += m.weight;
  }
  REEF_CHECK(wp > 0, "heatmap: at least one positive exemplar is needed");
  cv::Mat out = pos * (1.0 / wp);
  if (wn > 0 && negativeGain > 0) cv::scaleAdd(neg, -negativeGain / wn, out, out);
  return out;
}

}  // namespace reef
