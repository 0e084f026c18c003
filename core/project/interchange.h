#pragma once
// The files of the tools reef scientists already use, as ReefSearch reads them (the label import,
// core/project/label_import.h) and writes them (the export, core/project/export.h). Only the text
// formats live here; cutting patches and storing them is the import's job.
//
//  - CoralNet annotations CSV: one point per row, `Name,Row,Column,Label` (Row = pixel y, Column =
//    pixel x; "Label code" accepted for Label; headers matched without case; other columns, such as
//    the machine suggestions, ignored). Labelset file: `"Label ID","Short Code"`.
//  - VIAME CSV (DIVE's import/export format): `#` lines are comments (the column header) or metadata
//    (`# metadata,fps: N,...`); every other row is one detection:
//      1 track id, 2 image name or video timestamp, 3 frame id, 4-7 TL_x,TL_y,BR_x,BR_y,
//      8 confidence, 9 target length, then species,confidence pairs, then `(atr) name value`,
//      `(trk-atr) ...`, `(kp) ...`, `(poly) ...` fields (ignored on import).
//    A track is every row with the same id; its class is the species with the highest summed
//    confidence over its rows (ties: the first seen). A track without any species is skipped and
//    counted.
//  - BIIGLE CSV reports. Video annotations: `video_annotation_label_id,label_id,label_name,
//    label_hierarchy,user_id,firstname,lastname,video_id,video_filename,shape_id,shape_name,points,
//    frames,annotation_id,created_at,attributes`, one row per (annotation, label); `points` is a JSON
//    array of key-frame coordinate lists, `frames` a JSON array of key-frame times in seconds (null
//    marks a gap). Image annotations: `annotation_label_id,label_id,label_name,label_hierarchy,
//    user_id,firstname,lastname,image_id,filename,shape_id,shape_name,points,attributes,
//    annotation_id,created_at`, `points` one flat coordinate list. Rectangles (4 corners, possibly
//    rotated: their axis-aligned bounds) and circles (x, y, r) become boxes; other shapes are
//    skipped and counted. An annotation with several labels takes the first (the others counted).
//
// Every parse error is a reef::Error naming the file and the line.

#include <opencv2/core/types.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace reef {

// The VIAME CSV column header line, exactly as DIVE writes it.
extern const char* const kViameHeader;
// The BIIGLE video / image annotation report headers.
extern const char* const kBiigleVideoHeader;
extern const char* const kBiigleImageHeader;

// One box of a labelled track: on frame `frame` (video frame number or, for images, -1 when only
// the name is known) or image `image` (a file name, "" for video timestamps), with the CSV line.
struct TrackBox {
  std::int64_t frame = -1;
  double seconds = -1;     // BIIGLE video key frames: the time (frame = round(seconds * fps) on import)
  std::string image;
  cv::Rect box;
  int line = 0;
};

struct LabelledTrack {
  std::string id;     // the file's track or annotation id
  std::string label;  // the class
  std::vector<TrackBox> boxes;
  int line = 0;       // the first line of the track
};

struct InterchangeFile {
  std::vector<LabelledTrack> tracks;
  std::int64_t rows = 0;            // data rows read
  double fps = 0;                   // VIAME: `# metadata,fps: N`; 0 when absent
  bool video = false;               // BIIGLE: a video report (else an image report)
  std::int64_t unlabelledTracks = 0;  // VIAME tracks without a species (skipped)
  std::int64_t skippedShapes = 0;     // BIIGLE annotations of other shapes (skipped)
  std::int64_t extraLabels = 0;       // BIIGLE annotation labels beyond each annotation's first
};

InterchangeFile parseViameCsv(const std::string& text, const std::string& what);
InterchangeFile parseBiigleCsv(const std::string& text, const std::string& what);

// Finds the columns named in `wanted` (matched without case and surrounding spaces) in a header
// record; -1 for those absent.
std::vector<int> findColumns(const std::vector<std::string>& header, const std::vector<std::string>& wanted);

// A whole number, surrounding spaces allowed (false for anything else, or out of range).
bool parseWholeNumber(const std::string& text, std::int64_t* v);

// "HH:MM:SS.ssssss" for a time in seconds (VIAME's video timestamps).
std::string viameTimestamp(double seconds);

}  // namespace reef
