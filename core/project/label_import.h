#pragma once
// Importing the labels scientists already have: an ImageFolder of labelled patches, or a CoralNet
// point-annotation export with its images. Every labelled patch becomes a one-patch sequence of a
// new source; the classes are created (or reused by name) and a new current clustering holds the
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

namespace reef {

class Project;
class JobContext;

struct LabelImportOptions {
  std::string imageFolder;  // ImageFolder root, or
  std::string groupBy;      // with it: group pattern (std::regex, as eval classify --group-by)
  std::string coralnet;     // CoralNet annotations CSV, with
  std::string images;       // the folder of the images it names
  int patchSize = 128;      // CoralNet: the patch cut around each point (pixels)
  std::string border = "skip";    // CoralNet: points near the border: skip | pad
  std::string encoding = "jpg";   // stored patch encoding: jpg (quality 95) | png
  void check() const;             // reef::Error naming the bad field
  Json toJson() const;
};

struct LabelImportReport {
  std::string kind;  // "imagefolder" | "coralnet"
  std::string sourcePath;
  std::int64_t sourceId = 0, clusteringId = 0;
  std::int64_t patches = 0, groups = 0, rowsRead = 0;
  std::int64_t frames = 0;  // CoralNet: images in the folder (the source's frames)
  std::int64_t skippedBorder = 0, padded = 0;
  std::int64_t onEdge = 0;  // points at row == height or column == width, taken as the last pixel
  std::map<std::string, std::int64_t> perClass;
  std::vector<std::string> newClasses, reusedClasses;
  std::int64_t keptClusters = 0;  // clusters carried over from the previous current clustering
  double seconds = 0;
  Json toJson() const;
};

LabelImportReport importLabelledPatches(Project& project, const LabelImportOptions& options, JobContext& ctx);

}  // namespace reef
