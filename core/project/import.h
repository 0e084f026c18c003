#pragma once
// Importing sources into a project: track each video or image folder into patch sequences and store
// sources, sequences and encoded patches with the parameters used. One transaction per source: a
// failure or cancel leaves the sources already finished intact and no half source.

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/track/tracker.h"
#include "core/util/json.h"
#include "core/video/frame_source.h"

namespace reef {

class Project;
class JobContext;

struct ImportOptions {
  FrameSourceOptions frames;
  TrackOptions track;
  bool replace = false;       // re-import a source the project already has (its old data is removed)
  std::string encoding = "jpg";  // patch image encoding: "jpg" (quality 95) or "png" (lossless)
  // The frame source's and the tracker's tables nested, then the encoding (core/util/options.h).
  static const OptionTable<ImportOptions>& table();
  void check() const;  // the first bad field, as an OptionError whose message starts with its key
  Json toJson() const;  // the record stored with each source
};

struct ImportReport {
  std::string path;          // canonical absolute path as stored
  bool skipped = false;      // already in the project and not replaced
  bool replaced = false;
  std::int64_t sourceId = 0;
  SourceInfo info;
  TrackStats stats;
  bool truncated = false;
  Json toJson() const;
};

// Canonical absolute form of a source path (how sources are recognised as "already imported").
std::string canonicalSourcePath(const std::string& path);

// Imports one source. Opens and checks it before writing anything; a bad source throws reef::Error
// naming the file and leaves the project unchanged.
ImportReport importSource(Project& project, const std::string& path, const ImportOptions& options,
                          JobContext& ctx);

}  // namespace reef
