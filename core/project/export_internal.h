#pragma once
// What the writers of core/project/export.cpp (csv, coco, imagefolder) and
// export_interchange.cpp (coralnet, viame, biigle) share: the exported rows, the context of one
// export, and the checks of a target. Internal to those two files.

#include <cstdint>
#include <map>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "core/project/export.h"

namespace reef {

class Project;
class JobContext;

namespace export_detail {

// One exported patch (metadata only; the image bytes are streamed separately).
struct Row {
  std::int64_t sequence = 0, patch = 0, cluster = 0, classId = 0, source = 0;
  std::int64_t frame = 0, x = 0, y = 0, w = 0, h = 0;
  std::string encoding;
};

struct Context {
  Context(Project& p, JobContext& c) : project(p), ctx(c) {}
  Project& project;
  JobContext& ctx;
  std::int64_t clustering = 0;
  std::int64_t total = 0;  // patches to export
  std::map<std::int64_t, std::string> classNames;
  std::unordered_map<std::int64_t, std::string> sourcePaths;
  std::unordered_map<std::int64_t, std::pair<std::int64_t, std::int64_t>> sourceSizes;
  std::unordered_map<std::int64_t, std::string> sourceKinds;
  std::unordered_map<std::int64_t, double> sourceFps;
};

// Checks the preconditions shared by all formats and loads the small lookup tables.
void prepare(Context& c);
void tally(ExportReport& r, const std::vector<Row>& rows);
std::vector<Row> loadRows(Context& c);
// Checks a csv/coco target before any work: not a folder, in a folder that exists and is writable.
void checkFileTarget(const std::string& out);
void writeWhole(const std::string& path, const std::vector<unsigned char>& bytes);
std::string trimSlashes(std::string out);
// Checks an imagefolder target: new, or an empty folder (returns true for an existing one).
bool checkFolderTarget(const std::string& out);
void exportCsv(Context& c, const std::string& out, ExportReport& r);
void exportCoco(Context& c, const std::string& out, ExportReport& r);
void exportImageFolder(Context& c, const std::string& outIn, ExportReport& r);
// export_interchange.cpp
void exportCoralNet(Context& c, const std::string& out, const ExportOptions& o, ExportReport& r);
void exportViame(Context& c, const std::string& out, ExportReport& r);
void exportBiigle(Context& c, const std::string& out, ExportReport& r);

}  // namespace export_detail
}  // namespace reef
