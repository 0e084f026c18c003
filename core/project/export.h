#pragma once
// Exporting the person's labels: every patch of every sequence whose cluster (in the project's
// current clustering) has a class, junk clusters skipped, in one of three formats:
//
//   csv          one row per patch: sequence_id, patch_id, class, cluster_id, source, frame_index,
//                x, y, w, h (RFC 4180 quoting; written atomically)
//   imagefolder  OUT/<class name, sanitised>/<sequence id>_<patch id>.jpg|png: the stored encoded
//                bytes as they are (torchvision ImageFolder layout). OUT must not exist or be an empty
//                folder; the tree is written into a temporary sibling folder and renamed into place,
//                so a failure leaves no half export.
//   coco         COCO detection JSON of the labelled boxes on their source frames: one image per
//                (source, frame_index), file_name "<source path>#frame=<n>", width/height of the
//                source; one annotation per patch (id = patch id, bbox [x, y, w, h], area, iscrowd 0,
//                category_id = class id); categories = the project's classes (written atomically).
//
// Refusals (reef::Error, nothing written): no current clustering, no cluster with a class, an
// imagefolder target that exists and is not an empty folder, a csv/coco target that is a folder,
// an output that cannot be written.

#include <cstdint>
#include <string>

#include "core/util/json.h"

namespace reef {

class Project;
class JobContext;

enum class ExportFormat { Csv, ImageFolder, Coco };

// "csv", "imagefolder", "coco" (throws reef::Error naming the valid choices otherwise).
ExportFormat parseExportFormat(const std::string& name);
std::string exportFormatName(ExportFormat format);

struct ExportReport {
  std::string format;
  std::string path;               // what was written (file or folder)
  std::int64_t clusteringId = 0;
  std::int64_t classes = 0;       // classes that have at least one exported patch
  std::int64_t clusters = 0;      // labelled, non-junk clusters exported
  std::int64_t sequences = 0;
  std::int64_t patches = 0;       // rows / image files / annotations
  std::int64_t images = 0;        // coco: distinct (source, frame) images
  std::int64_t bytes = 0;         // bytes written
  double seconds = 0;
  Json toJson() const;
};

// Exports the labels of the current clustering. Reports progress per patch through ctx and
// honours cancellation (nothing is left behind when cancelled).
ExportReport exportLabels(Project& project, ExportFormat format, const std::string& out, JobContext& ctx);

// --- helpers (also used by the simulator and the synthetic project generator) ----------------

// One CSV field, quoted (RFC 4180) when it holds a comma, a quote, CR/LF or leading/trailing space.
std::string csvField(const std::string& value);
// A class name made safe as one folder name: path separators, control and shell-hostile characters
// become '_', leading/trailing spaces and dots are trimmed, "" / "." / ".." become "_".
std::string sanitizeFileName(const std::string& name);

}  // namespace reef
