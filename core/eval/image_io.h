#pragma once
// Image and mask files of the evaluation: reading with errors that name the file, resizing the way
// the descriptors expect, and decoding label masks (index PNGs or colour codes with a palette).

#include <opencv2/core.hpp>

#include <string>
#include <vector>

#include "core/embed/image_input.h"  // readImageFile, resizeForDescriptor: the one input path
#include "core/video/frame_source.h"  // isImageFileName: .jpg .jpeg .png .bmp .tif .tiff, any case

namespace reef {

constexpr int kIgnoreLabel = 255;  // mask value (or palette entry "ignore") excluded from all metrics

// How the pixels of a mask file become class labels.
//  - Index: a one-channel (8- or 16-bit) PNG whose values are the labels; 255 = ignore. Class names
//    are the label numbers ("index"), or from a palette file of lines "NAME VALUE" naming the values
//    0, 1, 2, ... in order (a value beyond them is then a reef::Error).
//  - Colours: exact RGB colours from a palette file, one class per line in label order:
//        # comment
//        NAME R G B        (0-255 each; NAME without spaces; NAME "ignore" marks ignored pixels)
//    A colour that is not in the palette is a reef::Error naming the mask, the pixel and the colour.
//  - Suim (built-in "suim"): SUIM's 3-bit code, every channel thresholded at 128, label = 4R + 2G + B:
//        0 water, 1 diver, 2 plant, 3 wreck, 4 robot, 5 reef, 6 fish, 7 seafloor
//    (JPEG-like noise in the masks is tolerated by the threshold).
struct Palette {
  enum class Kind { Index, Colours, Suim };
  Kind kind = Kind::Index;
  std::vector<std::string> names;  // per label
  std::vector<cv::Vec3b> colours;  // Colours: RGB per entry
  std::vector<int> labels;         // Colours: label per entry (kIgnoreLabel for "ignore")

  static Palette index();
  static Palette suim();
  // "suim", "index", or a palette file of "NAME R G B" or of "NAME VALUE" lines (reef::Error naming
  // the file and line for a bad line).
  static Palette load(const std::string& spec);
  int classCount() const { return static_cast<int>(names.size()); }
  std::string describe() const;  // "suim", "index", "palette FILE"
  std::string source;
};

// Decodes a mask file into CV_8UC1 labels (kIgnoreLabel = ignore). Errors name the file.
cv::Mat readMask(const std::string& path, const Palette& palette);
// The same for a mask already in memory (BGR CV_8UC3 for Colours/Suim, CV_8UC1/CV_16UC1 for Index).
cv::Mat decodeMask(const cv::Mat& raw, const Palette& palette, const std::string& what);

}  // namespace reef
