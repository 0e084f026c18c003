#include "core/embed/image_input.h"
#include "core/project/frames.h"


#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include <algorithm>
#include <vector>

#include "core/project/project.h"
#include "core/store/database.h"
#include "core/util/error.h"
#include "core/util/fileio.h"
#include "core/video/frame_source.h"

namespace reef {

PatchLocation locatePatch(Project& project, std::int64_t patchId) {
  auto& q = project.db().prepare(
      "SELECT p.sequence_id, s.source_id, src.path, src.kind, p.frame_index, p.x, p.y, p.w, p.h "
      "FROM patches p JOIN sequences s ON s.id = p.sequence_id JOIN sources src ON src.id = s.source_id WHERE p.id = ?");
  q.bind(1, patchId);
  REEF_CHECK(q.step(), "no patch ", patchId, " in the project");
  PatchLocation l;
  l.patchId = patchId;
  l.sequenceId = q.int64(0);
  l.sourceId = q.int64(1);
  l.sourcePath = q.text(2);
  l.sourceKind = q.text(3);
  l.frameIndex = q.int64(4);
  l.box = cv::Rect(static_cast<int>(q.int64(5)), static_cast<int>(q.int64(6)), static_cast<int>(q.int64(7)),
                   static_cast<int>(q.int64(8)));
  q.reset();
  return l;
}

namespace {
const std::string kImageFolderTag = "#imagefolder";
}  // namespace

std::string sourceMediaPath(const std::string& sourcePath) {
  if (pathExists(sourcePath)) return sourcePath;
  for (const char* tag : {"#coralnet:", "#viame:", "#biigle:"}) {
    const std::size_t at = sourcePath.rfind(tag);
    if (at != std::string::npos) return sourcePath.substr(0, at);
  }
  return sourcePath;
}

bool sourceHasFrames(const std::string& path) {
  return pathExists(path) || path.size() <= kImageFolderTag.size() ||
         path.compare(path.size() - kImageFolderTag.size(), kImageFolderTag.size(), kImageFolderTag) != 0;
}

cv::Mat readSourceFrame(const std::string& sourcePath, const std::string& kind, std::int64_t frameIndex) {
  // A labelled import's source is "MEDIA#coralnet:CSV", "MEDIA#viame:CSV", "MEDIA#biigle:CSV" (its
  // frames are MEDIA's) or "ROOT#imagefolder" (core/project/label_import.h: patches without a frame).
  std::string path = sourcePath;
  if (!sourceHasFrames(path))
    REEF_FAIL(path.substr(0, path.size() - kImageFolderTag.size()),
              ": an imported labelled patch is its own image; it has no source frame to show");
  path = sourceMediaPath(path);
  REEF_CHECK(pathExists(path), path, ": the source is no longer there (moved or deleted?)");
  REEF_CHECK(frameIndex >= 0, path, ": bad frame index ", frameIndex);
  if (kind == "image_folder") {
    const std::vector<std::string> names = listImageNames(path);
    REEF_CHECK(frameIndex < static_cast<std::int64_t>(names.size()), path, ": has only ", names.size(),
               " images, no frame ", frameIndex);
    std::string file = path + "/" + names[static_cast<size_t>(frameIndex)];
    return readImageFile(file);
  }
  VideoFrameReader video(path);
  cv::Mat frame;
  std::int64_t present = 0;
  REEF_CHECK(video.read(frameIndex, frame, &present), path, ": the video ends after ", present,
             " frames; there is no frame ", frameIndex);
  return frame;
}

}  // namespace reef
