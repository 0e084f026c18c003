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
//   coralnet     CoralNet's annotations CSV: one point per patch at its centre in source-frame
//                pixels, `Name,Row,Column,Label` (Row = y, Column = x; Name = the frame's image: an
//                image-folder source's file name, "<video stem>_<frame, 6 digits>.png" for a video
//                frame; names that two sources share get "<source id>_" in front). With
//                suggestions: `Machine suggestion 1..5,Machine confidence 1..5`, the five classes
//                most like the sequence (cosine of its embedding to each class's mean embedding in
//                the clustering's model; confidence = integer percent of a softmax over the
//                cosines, temperature 0.05). Beside it the labelset, `"Label ID","Short Code"`
//                (ExportOptions::labelset, default OUT's stem + "_labelset.csv"). With a frames
//                folder, every frame named is written there as an image, so the folder and the CSV
//                can go to CoralNet (and back: `import --coralnet OUT --images FRAMES`).
//   viame        VIAME CSV (DIVE): one row per patch, every sequence one track (id = sequence id):
//                image name (image folders) or timestamp (videos), frame, TL/BR box, confidence 1,
//                target length -1, `class,1`, `(atr) cluster_id N`; `# metadata,fps: N` for a video.
//                One file per source: with several, OUT's stem gets "_<source stem>" per source.
//   biigle       BIIGLE's video annotation CSV report for video sources (one rectangle annotation
//                per sequence: its key-frame boxes in `points`, their times in seconds in
//                `frames`), the image annotation report for image-folder sources (a rectangle per
//                patch). Sources of both kinds: the image report goes to OUT's stem + "_images.csv".
//
// Sources without frames (an ImageFolder import: the patches are their own images) are left out of
// coralnet, viame and biigle exports and counted.
//
// Refusals (reef::Error, nothing written): no current clustering, no cluster with a class, an
// imagefolder target that exists and is not an empty folder, a csv/coco target that is a folder,
// an output that cannot be written.

#include <cstdint>
#include <string>
#include <vector>

#include "core/util/json.h"
#include "core/util/options.h"

namespace reef {

class Project;
class JobContext;

enum class ExportFormat { Csv, ImageFolder, Coco, CoralNet, Viame, Biigle };

// "csv", "imagefolder", "coco", "coralnet", "viame", "biigle" (throws reef::Error naming the valid
// choices otherwise).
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
  std::int64_t noFrames = 0;      // coralnet/viame/biigle: patches left out (their source has no frames)
  std::int64_t framesWritten = 0; // coralnet with a frames folder: images written there
  std::vector<std::string> files; // every file written (coralnet: the CSV and the labelset; viame: one per source)
  double seconds = 0;
  Json toJson() const;
};

struct ExportOptions {
  bool withSuggestions = false;  // coralnet: the machine suggestion and confidence columns
  std::string framesDir;         // coralnet: write every frame named into this folder (new or empty)
  std::string labelset;          // coralnet: the labelset file ("" = OUT's stem + "_labelset.csv")

  static const OptionTable<ExportOptions>& table();  // each field bound once
  // These options go with the coralnet format only: an OptionError naming them otherwise.
  void checkFor(ExportFormat format) const;
};

// Exports the labels of the current clustering. Reports progress per patch through ctx and
// honours cancellation (nothing is left behind when cancelled).
ExportReport exportLabels(Project& project, ExportFormat format, const std::string& out, JobContext& ctx);
ExportReport exportLabels(Project& project, ExportFormat format, const std::string& out, const ExportOptions& options,
                          JobContext& ctx);

// --- helpers (also used by the simulator and the synthetic project generator) ----------------

// One CSV field, quoted (RFC 4180) when it holds a comma, a quote, CR/LF or leading/trailing space.
std::string csvField(const std::string& value);
// A class name made safe as one folder name: path separators, control and shell-hostile characters
// become '_', leading/trailing spaces and dots are trimmed, "" / "." / ".." become "_".
std::string sanitizeFileName(const std::string& name);

}  // namespace reef
