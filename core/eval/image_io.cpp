#include "core/eval/image_io.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <map>
#include <sstream>

#include "core/util/error.h"
#include "core/util/options.h"
#include "core/util/fileio.h"

namespace reef {

namespace {
cv::Mat imreadSafe(const std::string& path, int flags) {
  cv::Mat img;
  try {
    img = cv::imread(path, flags);
  } catch (const cv::Exception&) {
    img.release();
  }
  return img;
}
}  // namespace

Palette Palette::index() {
  Palette p;
  p.kind = Kind::Index;
  p.source = "index";
  return p;
}

Palette Palette::suim() {
  Palette p;
  p.kind = Kind::Suim;
  p.names = {"water", "diver", "plant", "wreck", "robot", "reef", "fish", "seafloor"};
  p.source = "suim";
  return p;
}

Palette Palette::load(const std::string& spec) {
  if (spec == "suim") return suim();
  if (spec == "index" || spec.empty()) return index();
  const std::string text = readFile(spec);
  Palette p;
  p.kind = Kind::Colours;
  p.source = spec;
  std::istringstream in(text);
  std::string line;
  int lineNo = 0;
  std::map<std::string, int> byName;
  std::map<int, std::string> byColour;
  while (std::getline(in, line)) {
    ++lineNo;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.erase(hash);
    std::istringstream ls(line);
    std::string name;
    if (!(ls >> name)) continue;
    std::vector<long> v;
    long value = 0;
    while (ls >> value) v.push_back(value);
    std::string extra;
    ls.clear();
    REEF_CHECK(!(ls >> extra), spec, ":", lineNo, ": '", extra, "' is not a number");
    if (v.size() == 1) {  // "NAME VALUE": names for an index mask
      REEF_CHECK(p.colours.empty(), spec, ":", lineNo, ": 'NAME VALUE' lines cannot mix with 'NAME R G B' lines");
      REEF_CHECK(v[0] == static_cast<long>(p.names.size()), spec, ":", lineNo, ": expected value ", p.names.size(),
                 " (index classes are named in order 0, 1, 2, ...)");
      REEF_CHECK(name != "ignore" && v[0] < kIgnoreLabel, spec, ":", lineNo, ": 255 is always ignored");
      p.kind = Kind::Index;
      p.names.push_back(name);
      continue;
    }
    REEF_CHECK(p.kind == Kind::Colours, spec, ":", lineNo, ": 'NAME R G B' lines cannot mix with 'NAME VALUE' lines");
    const long r = v.size() == 3 ? v[0] : -1, g = v.size() == 3 ? v[1] : -1, b = v.size() == 3 ? v[2] : -1;
    const bool ok = v.size() == 3;
    REEF_CHECK(ok && r >= 0 && r <= 255 && g >= 0 && g <= 255 && b >= 0 && b <= 255, spec, ":", lineNo,
               ": expected 'NAME R G B' with R, G, B in 0-255");
    const int key = static_cast<int>((r << 16) | (g << 8) | b);
    REEF_CHECK(!byColour.count(key), spec, ":", lineNo, ": colour ", r, " ", g, " ", b, " is already class '",
               byColour[key], "'");
    byColour[key] = name;
    int label = kIgnoreLabel;
    if (name != "ignore") {
      auto it = byName.find(name);
      if (it == byName.end()) {  // a name may appear with several colours: one class
        REEF_CHECK(p.names.size() < static_cast<std::size_t>(kIgnoreLabel), spec, ": more than 254 classes");
        it = byName.emplace(name, static_cast<int>(p.names.size())).first;
        p.names.push_back(name);
      }
      label = it->second;
    }
    p.colours.emplace_back(static_cast<uchar>(r), static_cast<uchar>(g), static_cast<uchar>(b));
    p.labels.push_back(label);
  }
  REEF_CHECK(!p.names.empty(), spec, ": the palette names no class (lines 'NAME R G B' or 'NAME VALUE')");
  return p;
}

std::string Palette::describe() const {
  return kind == Kind::Suim || source == "index" ? source : "palette " + source;
}

cv::Mat decodeMask(const cv::Mat& raw, const Palette& palette, const std::string& what) {
  REEF_CHECK(!raw.empty(), what, ": empty mask");
  cv::Mat out(raw.size(), CV_8UC1);
  if (palette.kind == Palette::Kind::Index) {
    if (!(raw.channels() == 1 && (raw.depth() == CV_8U || raw.depth() == CV_16U)))
      throw OptionError::relation({what + ": an index mask must be a one-channel 8- or 16-bit image (got " +
                                       std::to_string(raw.channels()) + " channels); colour masks need ",
                                   "palette", ""});
    for (int y = 0; y < raw.rows; ++y)
      for (int x = 0; x < raw.cols; ++x) {
        const int v = raw.depth() == CV_8U ? raw.at<uchar>(y, x) : raw.at<std::uint16_t>(y, x);
        REEF_CHECK(v <= kIgnoreLabel, what, ": label ", v, " at pixel (", x, ", ", y, ") is above 255");
        out.at<uchar>(y, x) = static_cast<uchar>(v);
      }
    return out;
  }
  REEF_CHECK(raw.type() == CV_8UC3, what, ": a colour mask must be an 8-bit colour image");
  if (palette.kind == Palette::Kind::Suim) {
    for (int y = 0; y < raw.rows; ++y)
      for (int x = 0; x < raw.cols; ++x) {
        const cv::Vec3b bgr = raw.at<cv::Vec3b>(y, x);
        out.at<uchar>(y, x) = static_cast<uchar>(4 * (bgr[2] >= 128) + 2 * (bgr[1] >= 128) + (bgr[0] >= 128));
      }
    return out;
  }
  std::map<int, int> lut;
  for (std::size_t i = 0; i < palette.colours.size(); ++i) {
    const auto& c = palette.colours[i];
    lut[(c[0] << 16) | (c[1] << 8) | c[2]] = palette.labels[i];
  }
  int lastKey = -1, lastLabel = 0;
  for (int y = 0; y < raw.rows; ++y)
    for (int x = 0; x < raw.cols; ++x) {
      const cv::Vec3b bgr = raw.at<cv::Vec3b>(y, x);
      const int key = (bgr[2] << 16) | (bgr[1] << 8) | bgr[0];
      if (key != lastKey) {
        auto it = lut.find(key);
        REEF_CHECK(it != lut.end(), what, ": colour ", int(bgr[2]), " ", int(bgr[1]), " ", int(bgr[0]),
                   " (R G B) at pixel (", x, ", ", y, ") is not in ", palette.describe());
        lastKey = key;
        lastLabel = it->second;
      }
      out.at<uchar>(y, x) = static_cast<uchar>(lastLabel);
    }
  return out;
}

cv::Mat readMask(const std::string& path, const Palette& palette) {
  REEF_CHECK(pathExists(path), path, ": no such mask file");
  const int flags = palette.kind == Palette::Kind::Index ? cv::IMREAD_UNCHANGED : cv::IMREAD_COLOR;
  cv::Mat raw = imreadSafe(path, flags);
  REEF_CHECK(!raw.empty(), path, ": cannot read or decode the mask");
  if (palette.kind == Palette::Kind::Index && raw.channels() == 3) {
    // An index mask saved as grey RGB: accept when the three channels agree.
    std::vector<cv::Mat> ch;
    cv::split(raw, ch);
    if (cv::countNonZero(ch[0] != ch[1]) != 0 || cv::countNonZero(ch[1] != ch[2]) != 0)
      throw OptionError::relation({path + ": a colour mask; give ", "palette", " suim or a palette file"});
    raw = ch[0];
  }
  return decodeMask(raw, palette, path);
}

}  // namespace reef
