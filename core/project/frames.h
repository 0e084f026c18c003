#pragma once
// Looking up where a patch came from: its source, frame and box, and the frame itself (for the
// workbench's "show the frame" and for exemplars drawn on frames).

#include <opencv2/core.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace reef {

class Project;

struct PatchLocation {
  std::int64_t patchId = 0, sequenceId = 0, sourceId = 0;
  std::string sourcePath;
  std::string sourceKind;  // "video" or "image_folder"
  std::int64_t frameIndex = 0;
  cv::Rect box;            // in source frame pixels
};

// Throws reef::Error when the patch does not exist.
PatchLocation locatePatch(Project& project, std::int64_t patchId);

// listImageNames (an image-folder source's frames, in natural order) is core/video/frame_source.h's.

// Reads frame `frameIndex` of a source at its original resolution (BGR). Throws reef::Error naming
// the file when it has gone, cannot be decoded, or has fewer frames.
cv::Mat readSourceFrame(const std::string& path, const std::string& kind, std::int64_t frameIndex);
// The video file or image folder that holds a source's frames: the path itself, or for a labelled
// import "MEDIA#coralnet:CSV" / "MEDIA#viame:CSV" / "MEDIA#biigle:CSV" its MEDIA.
std::string sourceMediaPath(const std::string& sourcePath);
// False for the source of an ImageFolder import ("ROOT#imagefolder"): its patches are their own
// images and it has no frames to show (readSourceFrame refuses it in words; lists skip it).
bool sourceHasFrames(const std::string& path);

}  // namespace reef
