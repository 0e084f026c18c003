#include "core/embed/classic.h"

#include <opencv2/imgproc.hpp>

#include <array>
#include <cmath>
#include <thread>

#include "core/util/error.h"

namespace reef {

namespace {

constexpr int kHueBins = 12, kLbpBins = 10, kOriBins = 8;
constexpr int kOffColour = 0, kOffHue = 6, kOffLbp1 = 18, kOffLbp2 = 28, kOffOri = 38, kOffEnergy = 46;
static_assert(kOffEnergy + 2 == kClassicChannels, "classic layout");
constexpr int kLbpThreshold = 3;  // grey levels (of 255) a neighbour must exceed the centre by
constexpr double kPi = 3.14159265358979323846;

// riu2 code of an 8-bit circular pattern: number of ones when it has <= 2 transitions, else 9.
const std::array<std::uint8_t, 256>& riu2Table() {
  static const std::array<std::uint8_t, 256> t = [] {
    std::array<std::uint8_t, 256> a{};
    for (int p = 0; p < 256; ++p) {
      int transitions = 0, ones = 0;
      for (int i = 0; i < 8; ++i) {
        int b = (p >> i) & 1, c = (p >> ((i + 1) % 8)) & 1;
        transitions += b != c;
        ones += b;
      }
      a[static_cast<size_t>(p)] = static_cast<std::uint8_t>(transitions <= 2 ? ones : 9);
    }
    return a;
  }();
  return t;
}

// Adds weight w at fractional circular position pos (bin centres at i + 0.5) of an n-bin histogram.
inline void circularVote(float* hist, int n, double pos, float w) {
  pos -= 0.5;
  double f = std::floor(pos);
  int i0 = static_cast<int>(f);
  float frac = static_cast<float>(pos - f);
  int a = ((i0 % n) + n) % n, b = (a + 1) % n;
  hist[a] += w * (1.0f - frac);
  hist[b] += w * frac;
}

// LBP riu2 codes at ring distance r (1: the 3x3 ring, 2: the 5x5 ring's corners and edge middles).
void lbpCells(const cv::Mat& grey8, int r, int cellsW, std::vector<float>& hist /* cells x 10 */) {
  cv::Mat padded;
  cv::copyMakeBorder(grey8, padded, r, r, r, r, cv::BORDER_REPLICATE);
  const auto& table = riu2Table();
  const int dy[8] = {-r, -r, -r, 0, r, r, r, 0};
  const int dx[8] = {-r, 0, r, r, r, 0, -r, -r};
  for (int y = 0; y < grey8.rows; ++y) {
    const unsigned char* rows[8];
    for (int k = 0; k < 8; ++k) rows[k] = padded.ptr<unsigned char>(y + r + dy[k]) + r + dx[k];
    const unsigned char* centre = padded.ptr<unsigned char>(y + r) + r;
    float* cellRow = hist.data() + static_cast<size_t>(y / kCellSize) * cellsW * kLbpBins;
    for (int x = 0; x < grey8.cols; ++x) {
      const int c = centre[x] + kLbpThreshold;
      int code = 0;
      for (int k = 0; k < 8; ++k) code |= (rows[k][x] >= c) << k;
      cellRow[(x / kCellSize) * kLbpBins + table[static_cast<size_t>(code)]] += 1.0f;
    }
  }
}

}  // namespace

void classicDescribe(const cv::Mat& bgr, float* out) {
  REEF_CHECK(bgr.type() == CV_8UC3 && bgr.rows % kCellSize == 0 && bgr.cols % kCellSize == 0 && !bgr.empty(),
             "classic: image must be BGR CV_8UC3 with sides multiples of ", kCellSize);
  const int H = bgr.rows / kCellSize, W = bgr.cols / kCellSize;
  const size_t cells = static_cast<size_t>(H) * W;
  const float pixelsPerCell = kCellSize * kCellSize;

  cv::Mat f, lab;
  bgr.convertTo(f, CV_32F, 1.0 / 255.0);
  cv::cvtColor(f, lab, cv::COLOR_BGR2Lab);  // L in [0, 100], a, b in about [-127, 127]
  std::vector<cv::Mat> labCh;
  cv::split(lab, labCh);
  cv::Mat chroma, hue;
  cv::cartToPolar(labCh[1], labCh[2], chroma, hue);  // hue in [0, 2 pi)

  cv::Mat grey8, grey, smooth, gx, gy, mag, ori;
  cv::cvtColor(bgr, grey8, cv::COLOR_BGR2GRAY);
  grey8.convertTo(grey, CV_32F, 1.0 / 255.0);
  cv::GaussianBlur(grey, smooth, cv::Size(0, 0), 1.0, 1.0, cv::BORDER_REFLECT);
  cv::Sobel(smooth, gx, CV_32F, 1, 0, 3, 1.0 / 8, 0, cv::BORDER_REFLECT);
  cv::Sobel(smooth, gy, CV_32F, 0, 1, 3, 1.0 / 8, 0, cv::BORDER_REFLECT);
  cv::cartToPolar(gx, gy, mag, ori);
  cv::Mat half, hgx, hgy, hmag;
  cv::resize(smooth, half, cv::Size(bgr.cols / 2, bgr.rows / 2), 0, 0, cv::INTER_AREA);
  cv::Sobel(half, hgx, CV_32F, 1, 0, 3, 1.0 / 8, 0, cv::BORDER_REFLECT);
  cv::Sobel(half, hgy, CV_32F, 0, 1, 3, 1.0 / 8, 0, cv::BORDER_REFLECT);
  cv::magnitude(hgx, hgy, hmag);

  std::vector<double> sum(cells * 3, 0.0), sq(cells * 3, 0.0);
  std::vector<float> hueHist(cells * kHueBins, 0.0f), chromaSum(cells, 0.0f);
  std::vector<float> oriHist(cells * kOriBins, 0.0f), magSum(cells, 0.0f), halfMagSum(cells, 0.0f);
  for (int y = 0; y < bgr.rows; ++y) {
    const float* L = labCh[0].ptr<float>(y);
    const float* A = labCh[1].ptr<float>(y);
    const float* B = labCh[2].ptr<float>(y);
    const float* C = chroma.ptr<float>(y);
    const float* Hu = hue.ptr<float>(y);
    const float* M = mag.ptr<float>(y);
    const float* O = ori.ptr<float>(y);
    const size_t rowCell = static_cast<size_t>(y / kCellSize) * W;
    for (int x = 0; x < bgr.cols; ++x) {
      const size_t c = rowCell + static_cast<size_t>(x / kCellSize);
      double* s = &sum[3 * c];
      double* q = &sq[3 * c];
      s[0] += L[x]; s[1] += A[x]; s[2] += B[x];
      q[0] += double(L[x]) * L[x]; q[1] += double(A[x]) * A[x]; q[2] += double(B[x]) * B[x];
      chromaSum[c] += C[x];
      circularVote(&hueHist[c * kHueBins], kHueBins, Hu[x] / (2 * kPi) * kHueBins, C[x]);
      double o = O[x] >= kPi ? O[x] - kPi : O[x];  // unsigned orientation
      circularVote(&oriHist[c * kOriBins], kOriBins, o / kPi * kOriBins, M[x]);
      magSum[c] += M[x];
    }
  }
  for (int y = 0; y < half.rows; ++y) {
    const float* M = hmag.ptr<float>(y);
    const size_t rowCell = static_cast<size_t>(y / (kCellSize / 2)) * W;
    for (int x = 0; x < half.cols; ++x) halfMagSum[rowCell + static_cast<size_t>(x / (kCellSize / 2))] += M[x];
  }
  std::vector<float> lbp1(cells * kLbpBins, 0.0f), lbp2(cells * kLbpBins, 0.0f);
  lbpCells(grey8, 1, W, lbp1);
  lbpCells(grey8, 2, W, lbp2);

  auto put = [&](int channel, size_t c, double v) { out[static_cast<size_t>(channel) * cells + c] = static_cast<float>(v); };
  const double scaleMean[3] = {100, 64, 64}, scaleStd[3] = {50, 32, 32};
  for (size_t c = 0; c < cells; ++c) {
    for (int k = 0; k < 3; ++k) {
      const double mean = sum[3 * c + k] / pixelsPerCell;
      const double var = std::max(0.0, sq[3 * c + k] / pixelsPerCell - mean * mean);
      put(kOffColour + k, c, mean / scaleMean[k]);
      put(kOffColour + 3 + k, c, std::sqrt(var) / scaleStd[k]);
    }
    const double hueNorm = chromaSum[c] + 2.0 * pixelsPerCell;
    for (int k = 0; k < kHueBins; ++k) put(kOffHue + k, c, std::sqrt(std::max(0.0f, hueHist[c * kHueBins + k]) / hueNorm));
    for (int k = 0; k < kLbpBins; ++k) {
      put(kOffLbp1 + k, c, std::sqrt(lbp1[c * kLbpBins + k] / pixelsPerCell));
      put(kOffLbp2 + k, c, std::sqrt(lbp2[c * kLbpBins + k] / pixelsPerCell));
    }
    const double oriNorm = magSum[c] + 0.02 * pixelsPerCell;
    for (int k = 0; k < kOriBins; ++k) put(kOffOri + k, c, std::sqrt(std::max(0.0f, oriHist[c * kOriBins + k]) / oriNorm));
    put(kOffEnergy, c, std::log1p(10.0 * magSum[c] / pixelsPerCell));
    put(kOffEnergy + 1, c, std::log1p(10.0 * halfMagSum[c] / (pixelsPerCell / 4)));
  }
}

ClassicBackend::ClassicBackend(const ClassicOptions& options) : m_options(options) {}

Json ClassicBackend::params() const {
  return Json::object()
      .set("backend", "classic")
      .set("version", kClassicVersion)
      .set("channels", kClassicChannels)
      .set("cell", kCellSize)
      .set("features", "Lab moments 6, chroma-weighted hue histogram 12, LBP riu2 r1 10 + r2 10, "
                       "gradient orientations 8, gradient energy 2");
}

DescriptorBatch ClassicBackend::describe(const std::vector<cv::Mat>& images) {
  checkDescriptorInput(images);
  DescriptorBatch out;
  out.n = static_cast<int>(images.size());
  out.channels = kClassicChannels;
  out.rows = images[0].rows / kCellSize;
  out.cols = images[0].cols / kCellSize;
  out.data.assign(static_cast<size_t>(out.n) * out.imageSize(), 0.0f);
  const int threads = std::min(resolveThreads(m_options.threads), out.n);
  if (threads <= 1) {
    for (int i = 0; i < out.n; ++i) classicDescribe(images[static_cast<size_t>(i)], out.image(i));
    return out;
  }
  std::vector<std::thread> pool;
  std::vector<std::exception_ptr> errors(static_cast<size_t>(threads));
  for (int t = 0; t < threads; ++t) {
    pool.emplace_back([&, t] {
      try {
        for (int i = t; i < out.n; i += threads) classicDescribe(images[static_cast<size_t>(i)], out.image(i));
      } catch (...) {
        errors[static_cast<size_t>(t)] = std::current_exception();
      }
    });
  }
  for (auto& th : pool) th.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
  return out;
}

}  // namespace reef
