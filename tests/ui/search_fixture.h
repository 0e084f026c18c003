#pragma once
// What the search tab's QtTests share: a still with two pasted textures at known places, and the
// main window opened on the search tab.

#include <QString>
#include <QRect>
#include <QtTest>

#include <opencv2/imgcodecs.hpp>

#include <random>

#include "tests/common/ui_fixture.h"
#include "ui/main_window.h"

namespace reef::test {

// Regions of the synthetic test image (640x480): a noisy blue-grey background with two textures.
const QRect kRegionA(64, 96, 160, 160);    // orange-red stripes
const QRect kRegionB(416, 256, 160, 160);  // green and white checkers

inline void writeTestImage(const QString& path) {
  cv::Mat img(480, 640, CV_8UC3);
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> noise(-18, 18);
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x)
      img.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uchar>(150 + noise(rng)), static_cast<uchar>(120 + noise(rng)),
                                          static_cast<uchar>(90 + noise(rng)));
  for (int y = kRegionA.top(); y <= kRegionA.bottom(); ++y)
    for (int x = kRegionA.left(); x <= kRegionA.right(); ++x)
      img.at<cv::Vec3b>(y, x) = ((x + y) / 6) % 2 ? cv::Vec3b(20, 90, 240) : cv::Vec3b(10, 40, 140);
  for (int y = kRegionB.top(); y <= kRegionB.bottom(); ++y)
    for (int x = kRegionB.left(); x <= kRegionB.right(); ++x)
      img.at<cv::Vec3b>(y, x) = ((x / 10) + (y / 10)) % 2 ? cv::Vec3b(40, 200, 40) : cv::Vec3b(235, 235, 235);
  QVERIFY(cv::imwrite(path.toStdString(), img));
}

// The window at the tests' size on `path`, showing the search tab.
inline bool openOnSearch(ui::MainWindow& w, const QString& path) {
  w.resize(1280, 820);
  showActive(w);
  if (!w.openProject(path)) return false;
  w.showSearch();
  return true;
}

}  // namespace reef::test
