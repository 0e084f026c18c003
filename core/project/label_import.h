#pragma once
// Importing the labels scientists already have: an ImageFolder of labelled patches, a CoralNet
// point-annotation export with its images, or the tracks of a VIAME CSV (DIVE) or a BIIGLE CSV
// report with their video or image folder (core/project/interchange.h reads the files). Every
// labelled patch of an ImageFolder or CoralNet import becomes a one-patch sequence, every VIAME
// track or BIIGLE annotation one sequence of its boxes, of a new source; the classes are created (or reused by name) and a new current clustering holds the
// previous current clustering's clusters (with their classes, flags and members) plus one reviewed
// cluster per imported class, so the workbench shows the labelled set and `train --mode weak`
// trains on it.
//
//  - ImageFolder (`reefsearch import P --imagefolder DIR [--group-by REGEX]`): every image of
//    DIR/<class>/ (core/eval/classify.h's readImageFolder: the same listing and group rule as
//    `eval classify`). The group (e.g. one quadrat image; without --group-by every image is its
//    own group) is the sequence's frame index, which is what the training split keeps whole
//    (core/train/train_data.h), so no group is on both sides.
//  - CoralNet (`--coralnet annotations.csv --images DIR [--patch-size 128] [--border skip|pad]`):
//    columns Name, Row (pixel y), Column (pixel x) and Label or "Label code" (matched without case;
//    other columns ignored). A patch of patch-size pixels is cut centred on every point; a point
//    closer than half a patch to the border is skipped (counted) or, with --border pad, cut from
//    the image reflected at its border (counted). A point at row == height or column == width (the
//    far edge, as rounding in a downscaled export gives) is the last pixel (counted). Each image is a group; the frame index is the
//    image's place in DIR's natural-order listing, so the workbench's "show the frame" works.
//  - VIAME (`--viame tracks.csv --media VIDEO|DIR`): each track's boxes are cut from the frames
//    they name (a video: column 3, the frame number; an image folder: column 2, the image name, or
//    column 3 as its place in DIR's listing when the name is empty); the track's class is its
//    highest-scoring species. Tracks without a species are skipped (counted).
//  - BIIGLE (`--biigle report.csv --media VIDEO|DIR`): a video report's annotations on the video
//    named like VIDEO (others skipped, counted), each key frame at round(time x fps); an image
//    report's annotations on the images of DIR, one patch each.
//    A box partly outside its frame is clipped to it (counted); wholly outside, it is an error.
//    The source is "MEDIA#viame:CSV" / "MEDIA#biigle:CSV" (its frames are MEDIA's).
//
// Everything is read and checked before anything is written; one transaction stores it all. Bad
// input is a reef::Error naming the file (and CSV line) with nothing stored: a missing column, an
// image that is missing or unreadable, a point outside its image, a bad number, an empty label, no
// labels at all, a set imported already.

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/util/json.h"
#include "core/util/options.h"

namespace reef {

class Project;
class JobContext;

struct LabelImportOptions {
  std::string imageFolder;  // ImageFolder root, or
  std::string groupBy;      // with it: group pattern (std::regex, as eval classify --group-by)
  std::string coralnet;     // CoralNet annotations CSV, with
  std::string images;       // the folder of the images it names
  std::string viame;        // a VIAME CSV (DIVE), or
  std::string biigle;       // a BIIGLE video or image annotation CSV report, each with
  std::string media;        // the video file or image folder the tracks are on
  int patchSize = 128;      // CoralNet: the patch cut around each point (pixels)
  std::string border = "skip";    // CoralNet: points near the border: skip | pad
  std::string encoding = "jpg";   // stored patch encoding: jpg (quality 95) | png

  // Each field bound once. The record (toJson) holds the fields of the kind of import given:
  // encoding, then imagefolder + group_by, viame + media, biigle + media, or coralnet + images +
  // patch_size + border. The rules between fields: exactly one of imagefolder, coralnet, viame and
  // biigle; coralnet needs images, viame and biigle need media; group_by, images and media go only
  // with their kind.
  static const OptionTable<LabelImportOptions>& table();
  void check() const;  // the first bad field or broken rule, as an OptionError naming the keys
  Json toJson() const { return table().toJson(*this); }
  std::string kind() const;  // "imagefolder", "coralnet", "viame", "biigle" ("" when none is given)
};

struct LabelImportReport {
  std::string kind;  // "imagefolder" | "coralnet" | "viame" | "biigle"
  std::string sourcePath;
  std::int64_t sourceId = 0, clusteringId = 0;
  std::int64_t patches = 0, groups = 0, rowsRead = 0;
  std::int64_t frames = 0;  // CoralNet: images in the folder (the source's frames)
  std::int64_t skippedBorder = 0, padded = 0;
  std::int64_t onEdge = 0;  // points at row == height or column == width, taken as the last pixel
  std::int64_t tracks = 0;            // VIAME / BIIGLE: sequences made (one per track or annotation)
  std::int64_t clipped = 0;           // boxes partly outside their frame, clipped to it
  std::int64_t unlabelledTracks = 0;  // VIAME tracks without a species
  std::int64_t skippedShapes = 0;     // BIIGLE annotations that are neither rectangles nor circles
  std::int64_t extraLabels = 0;       // BIIGLE labels beyond an annotation's first
  std::int64_t otherMedia = 0;        // BIIGLE video annotations on another video than --media
  std::map<std::string, std::int64_t> perClass;
  std::vector<std::string> newClasses, reusedClasses;
  std::int64_t keptClusters = 0;  // clusters carried over from the previous current clustering
  double seconds = 0;
  Json toJson() const;
};

LabelImportReport importLabelledPatches(Project& project, const LabelImportOptions& options, JobContext& ctx);

}  // namespace reef
