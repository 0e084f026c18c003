// core/project/frames.h, tested directly: where a patch came from (locatePatch), an image folder's
// frames in natural order, a source's media path and whether it has frames, and reading a frame of
// an image folder or a video, with every failure named.

#include <gtest/gtest.h>

#include <sys/stat.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include <string>

#include "core/project/frames.h"
#include "core/video/frame_source.h"
#include "core/project/label_import.h"
#include "core/project/project.h"
#include "core/util/error.h"
#include "core/util/fileio.h"
#include "core/util/job.h"
#include "tests/common/error_of.h"
#include "tests/common/temp_dir.h"

namespace reef {
namespace {

// A frame whose colour says its index (uniform, so that JPEG keeps it within a few levels).
cv::Mat frameOf(int k, cv::Size size = {96, 64}) { return cv::Mat(size, CV_8UC3, cv::Scalar(20 + 40 * k, 200 - 30 * k, 90)); }

bool near(const cv::Mat& img, int k) {
  const cv::Scalar m = cv::mean(img), want = cv::mean(frameOf(k));
  for (int c = 0; c < 3; ++c)
    if (std::abs(m[c] - want[c]) > 12) return false;  // MJPEG moves a flat colour by up to ~7; frames differ by 30-40
  return true;
}

TEST(Frames, ImageNamesAreNaturallyOrderedImagesOnly) {
  TempDir tmp;
  for (const char* n : {"f10.png", "f2.png", "f1.jpg", "notes.txt", "F3.PNG"}) writeFileAtomic(tmp.path + "/" + n, "x");
  ::mkdir((tmp.path + "/sub.png").c_str(), 0755);  // a folder with an image's name is still a folder
  const auto names = listImageNames(tmp.path);
  ASSERT_EQ(names.size(), 4u) << testing::PrintToString(names);
  EXPECT_EQ(names[0], "f1.jpg");
  EXPECT_EQ(names[1], "f2.png");
  EXPECT_EQ(names[2], "F3.PNG");
  EXPECT_EQ(names[3], "f10.png");
  EXPECT_NE(errorOf([&] { listImageNames(tmp.path + "/missing"); }).find("missing: cannot list the folder"), std::string::npos);
}

TEST(Frames, MediaPathAndWhetherASourceHasFrames) {
  TempDir tmp;
  EXPECT_EQ(sourceMediaPath(tmp.path), tmp.path);  // a plain folder or video
  EXPECT_EQ(sourceMediaPath(tmp.path + "#coralnet:" + tmp.path + "/a.csv"), tmp.path);
  EXPECT_EQ(sourceMediaPath("/data/dive.mp4#viame:/data/tracks.csv"), "/data/dive.mp4");
  EXPECT_EQ(sourceMediaPath("/data/dive.mp4#biigle:/data/report.csv"), "/data/dive.mp4");
  EXPECT_TRUE(sourceHasFrames(tmp.path));
  EXPECT_TRUE(sourceHasFrames("/data/dive.mp4#viame:/data/tracks.csv"));
  EXPECT_FALSE(sourceHasFrames("/data/patches#imagefolder"));
  const std::string e = errorOf([] { readSourceFrame("/data/patches#imagefolder", "image_folder", 0); });
  EXPECT_NE(e.find("/data/patches: an imported labelled patch is its own image"), std::string::npos) << e;
}

TEST(Frames, ReadsAnImageFolderFrameAndNamesEveryFailure) {
  TempDir tmp;
  for (int k = 0; k < 3; ++k) cv::imwrite(tmp.path + "/img" + std::to_string(k + 1) + ".png", frameOf(k));
  const cv::Mat second = readSourceFrame(tmp.path, "image_folder", 1);
  EXPECT_EQ(second.size(), cv::Size(96, 64));
  EXPECT_TRUE(near(second, 1));
  std::string e = errorOf([&] { readSourceFrame(tmp.path, "image_folder", 3); });
  EXPECT_NE(e.find("has only 3 images, no frame 3"), std::string::npos) << e;
  e = errorOf([&] { readSourceFrame(tmp.path, "image_folder", -1); });
  EXPECT_NE(e.find("bad frame index -1"), std::string::npos) << e;
  writeFileAtomic(tmp.path + "/img4.png", "not a png");
  e = errorOf([&] { readSourceFrame(tmp.path, "image_folder", 3); });
  EXPECT_NE(e.find("img4.png: cannot read or decode the image"), std::string::npos) << e;
  e = errorOf([&] { readSourceFrame(tmp.path + "/gone", "image_folder", 0); });
  EXPECT_NE(e.find("the source is no longer there"), std::string::npos) << e;
}

// core/video's VideoFrameReader, which the preview and readSourceFrame share: reading on, grabbing
// over a short gap, seeking back and far ahead all give the frame asked for; past the end it says
// how many frames there are and keeps working.
TEST(Frames, TheVideoFrameReaderReadsInAnyOrder) {
  TempDir tmp;
  const std::string video = tmp.path + "/clip.avi";
  {
    cv::VideoWriter w(video, cv::CAP_OPENCV_MJPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10, cv::Size(96, 64), true);
    ASSERT_TRUE(w.isOpened());
    for (int k = 0; k < 30; ++k) w.write(frameOf(k % 5));
  }
  VideoFrameReader r(video);
  EXPECT_EQ(r.frameCountClaimed(), 30);
  EXPECT_NEAR(r.fps(), 10.0, 1e-6);
  cv::Mat f;
  for (int k : {0, 1, 2, 10, 5, 29, 23, 24}) {
    ASSERT_TRUE(r.read(k, f)) << "frame " << k;
    EXPECT_TRUE(near(f, k % 5)) << "frame " << k;
  }
  std::int64_t present = -1;
  EXPECT_FALSE(r.read(30, f, &present));
  EXPECT_EQ(present, 30);
  ASSERT_TRUE(r.read(3, f));
  EXPECT_TRUE(near(f, 3));
  EXPECT_NE(errorOf([&] { r.read(-1, f); }).find("bad frame index -1"), std::string::npos);
  EXPECT_NE(errorOf([&] { VideoFrameReader missing(tmp.path + "/none.avi"); }).find("cannot open the video"), std::string::npos);
}

TEST(Frames, ReadsAVideoFrameBySeekingAndRefusesPastTheEnd) {
  TempDir tmp;
  const std::string video = tmp.path + "/clip.avi";
  {
    cv::VideoWriter w(video, cv::CAP_OPENCV_MJPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10, cv::Size(96, 64), true);
    ASSERT_TRUE(w.isOpened());
    for (int k = 0; k < 5; ++k) w.write(frameOf(k));
  }
  for (int k : {3, 0, 4}) EXPECT_TRUE(near(readSourceFrame(video, "video", k), k)) << "frame " << k;
  const std::string e = errorOf([&] { readSourceFrame(video, "video", 5); });
  EXPECT_NE(e.find(video), std::string::npos) << e;
  EXPECT_NE(e.find("the video ends after 5 frames; there is no frame 5"), std::string::npos) << e;
  writeFileAtomic(tmp.path + "/broken.avi", "RIFF but not a video");
  EXPECT_NE(errorOf([&] { readSourceFrame(tmp.path + "/broken.avi", "video", 0); }).find("cannot open the video"),
            std::string::npos);
}

TEST(Frames, LocatesAnImportedPointPatchAndReadsItsFrame) {
  TempDir tmp;
  const std::string images = tmp.path + "/images";
  ::mkdir(images.c_str(), 0755);
  for (int k = 0; k < 2; ++k) cv::imwrite(images + "/img" + std::to_string(k + 1) + ".png", frameOf(k, {200, 160}));
  writeFileAtomic(tmp.path + "/a.csv", "Name,Row,Column,Label\nimg2.png,80,100,Coral\n");
  auto p = Project::create(tmp.path + "/p.reef");
  LabelImportOptions o;
  o.coralnet = tmp.path + "/a.csv";
  o.images = images;
  o.patchSize = 64;
  SilentJobContext ctx;
  ASSERT_EQ(importLabelledPatches(*p, o, ctx).patches, 1);
  const std::int64_t patch = p->db().queryInt("SELECT id FROM patches");
  const PatchLocation l = locatePatch(*p, patch);
  EXPECT_EQ(l.patchId, patch);
  EXPECT_EQ(l.sequenceId, p->db().queryInt("SELECT sequence_id FROM patches"));
  EXPECT_EQ(l.sourceKind, "image_folder");
  EXPECT_EQ(l.frameIndex, 1);                       // img2, the second image
  EXPECT_EQ(l.box, cv::Rect(100 - 32, 80 - 32, 64, 64));  // centred on (column 100, row 80)
  EXPECT_EQ(sourceMediaPath(l.sourcePath), images);
  EXPECT_TRUE(near(readSourceFrame(l.sourcePath, l.sourceKind, l.frameIndex), 1));
  EXPECT_NE(errorOf([&] { locatePatch(*p, patch + 1000); }).find("no patch"), std::string::npos);
}

}  // namespace
}  // namespace reef
