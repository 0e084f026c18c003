#pragma once
// Shared helpers of the core/search tests: temporary folders and synthetic frames.

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdlib>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/synth/synth_world.h"
#include "tests/common/temp_dir.h"

namespace reef::test {

// A temporary folder removed at exit.
inline std::string tempDir(const char* tag) { return scratchDir(std::string("reef_search_") + tag); }

// A piece of the synthetic seabed (zoom 1, no haze): real reef-like texture with ground truth.
inline cv::Mat seabed(cv::Point origin, cv::Size size, std::uint64_t seed = 3, cv::Mat* classes = nullptr) {
  cv::Mat cls, albedo;
  synth_detail::renderWorld(seed, origin, size, cls, albedo);
  if (classes) *classes = cls;
  return albedo;
}

// A 128x128 patch that looks like nothing on the seabed: coloured stripes and a disc.
inline cv::Mat oddPatch(int side = 128) {
  cv::Mat p(side, side, CV_8UC3);
  for (int y = 0; y < side; ++y)
    for (int x = 0; x < side; ++x)
      p.at<cv::Vec3b>(y, x) = ((x / 8 + y / 16) % 2) ? cv::Vec3b(20, 220, 250) : cv::Vec3b(200, 30, 160);
  cv::circle(p, {side / 2, side / 2}, side / 5, cv::Scalar(0, 255, 0), -1);
  return p;
}

}  // namespace reef::test
