#pragma once
// The Python reference data of the embed tests (make_reference.py, run once per test binary with
// Debian's interpreter REEF_PYTHON). referenceDir() is "" when the interpreter or torchvision is
// missing: tests that need it skip with the reason.

#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/util/npy.h"
#include "tests/common/temp_dir.h"

namespace reef::test {

// A temporary folder, removed when the test program exits (the reference data is ~220 MB).
inline std::string makeTempDir(const char* tag) {
  try {
    return scratchDir(std::string("reef_") + tag);
  } catch (const std::exception&) {
    return std::string();
  }
}

inline const std::string& referenceDir() {
  static const std::string dir = [] {
    std::string d = makeTempDir("embed_ref");
    if (d.empty()) return std::string();
    std::string cmd = std::string(REEF_PYTHON) + " " + REEF_SOURCE_DIR "/tests/core/embed/make_reference.py " + d +
                      " > " + d + "/log.txt 2>&1";
    if (std::system(cmd.c_str()) != 0) {
      std::fprintf(stderr, "make_reference.py failed (see %s/log.txt): parity tests skip\n", d.c_str());
      return std::string();
    }
    return d;
  }();
  return dir;
}

#define REEF_NEED_REFERENCE()                                                                 \
  do {                                                                                        \
    if (::reef::test::referenceDir().empty())                                                 \
      GTEST_SKIP() << "no reference data (" REEF_PYTHON " with torch/torchvision is needed)"; \
  } while (0)

// N x H x W x 3 uint8 .npy (BGR) -> N cv::Mat.
inline std::vector<cv::Mat> loadImages(const std::string& path) {
  NpyArray a = readNpy(path);
  std::vector<cv::Mat> out;
  const int n = static_cast<int>(a.shape[0]), h = static_cast<int>(a.shape[1]), w = static_cast<int>(a.shape[2]);
  for (int i = 0; i < n; ++i) {
    cv::Mat m(h, w, CV_8UC3);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        for (int c = 0; c < 3; ++c)
          m.at<cv::Vec3b>(y, x)[c] =
              static_cast<unsigned char>(a.data[((static_cast<size_t>(i) * h + y) * w + x) * 3 + c]);
    out.push_back(m);
  }
  return out;
}

}  // namespace reef::test
