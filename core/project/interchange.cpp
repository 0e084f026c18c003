#include "core/project/interchange.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>

#include "core/util/csv.h"
#include "core/util/error.h"
#include "core/util/json.h"

namespace reef {

const char* const kViameHeader =
    "# 1: Detection or Track-id,2: Video or Image Identifier,3: Unique Frame Identifier,4-7: Img-bbox(TL_x,TL_y,BR_x,"
    "BR_y),8: Detection or Length Confidence,9: Target Length (0 or -1 if invalid),10-11+: Repeated Species,Confidence "
    "Pairs or Attributes";
const char* const kBiigleVideoHeader =
    "video_annotation_label_id,label_id,label_name,label_hierarchy,user_id,firstname,lastname,video_id,video_filename,"
    "shape_id,shape_name,points,frames,annotation_id,created_at,attributes";
const char* const kBiigleImageHeader =
    "annotation_label_id,label_id,label_name,label_hierarchy,user_id,firstname,lastname,image_id,filename,shape_id,"
    "shape_name,points,attributes,annotation_id,created_at";

namespace {

std::string trim(const std::string& s) {
  std::size_t a = 0, b = s.size();
  while (a < b && std::isspace(static_cast<unsigned char>(s[a]))) ++a;
  while (b > a && std::isspace(static_cast<unsigned char>(s[b - 1]))) --b;
  return s.substr(a, b - a);
}

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return trim(s);
}

bool toDouble(const std::string& text, double* v) {
  const std::string t = trim(text);
  if (t.empty()) return false;
  char* end = nullptr;
  errno = 0;
  const double x = std::strtod(t.c_str(), &end);
  if (errno || *end != '\0' || !std::isfinite(x)) return false;
  *v = x;
  return true;
}

}  // namespace

bool parseWholeNumber(const std::string& text, std::int64_t* v) {
  const std::string t = trim(text);
  if (t.empty()) return false;
  char* end = nullptr;
  errno = 0;
  const long long x = std::strtoll(t.c_str(), &end, 10);
  if (errno || *end != '\0') return false;
  *v = x;
  return true;
}

namespace {

// The axis-aligned integer box around corner points (x0, y0, x1, y1, ...).
cv::Rect boundsOf(const std::vector<double>& xy) {
  double x0 = xy[0], x1 = xy[0], y0 = xy[1], y1 = xy[1];
  for (std::size_t i = 0; i + 1 < xy.size(); i += 2) {
    x0 = std::min(x0, xy[i]);
    x1 = std::max(x1, xy[i]);
    y0 = std::min(y0, xy[i + 1]);
    y1 = std::max(y1, xy[i + 1]);
  }
  const int ix = static_cast<int>(std::lround(x0)), iy = static_cast<int>(std::lround(y0));
  return cv::Rect(ix, iy, static_cast<int>(std::lround(x1)) - ix, static_cast<int>(std::lround(y1)) - iy);
}

}  // namespace

std::vector<int> findColumns(const std::vector<std::string>& header, const std::vector<std::string>& wanted) {
  std::vector<int> at(wanted.size(), -1);
  for (int i = 0; i < static_cast<int>(header.size()); ++i) {
    const std::string h = lower(header[static_cast<std::size_t>(i)]);
    for (std::size_t w = 0; w < wanted.size(); ++w)
      if (at[w] < 0 && h == wanted[w]) at[w] = i;
  }
  return at;
}

std::string viameTimestamp(double seconds) {
  if (seconds < 0) seconds = 0;
  const auto micro = static_cast<long long>(std::llround(seconds * 1e6));
  const long long s = micro / 1000000, us = micro % 1000000;
  char buf[48];
  std::snprintf(buf, sizeof buf, "%02lld:%02lld:%02lld.%06lld", s / 3600, (s / 60) % 60, s % 60, us);
  return buf;
}

InterchangeFile parseViameCsv(const std::string& text, const std::string& what) {
  InterchangeFile out;
  const auto records = csvRecords(text, what);
  std::map<std::string, std::size_t> trackAt;
  std::vector<std::map<std::string, double>> scores;  // per track: species -> summed confidence
  std::vector<std::vector<std::string>> firstSeen;    // per track: species in order of appearance
  for (const auto& [line, f] : records) {
    const std::string first = f.empty() ? std::string() : trim(f[0]);
    if (first.empty() && f.size() <= 1) continue;
    if (!first.empty() && first[0] == '#') {
      // "# metadata,fps: 5,..."
      for (const auto& field : f) {
        const std::string t = trim(field);
        if (t.rfind("fps:", 0) == 0) {
          double fps = 0;
          REEF_CHECK(toDouble(t.substr(4), &fps) && fps > 0, what, ":", line, ": bad frame rate '", t, "'");
          out.fps = fps;
        }
      }
      continue;
    }
    REEF_CHECK(f.size() >= 9, what, ":", line, ": ", f.size(),
               " fields; a VIAME row has at least 9 (track id, image, frame, TL_x, TL_y, BR_x, BR_y, confidence, "
               "length)");
    TrackBox b;
    b.line = line;
    b.image = trim(f[1]);
    std::int64_t frame = 0;
    REEF_CHECK(parseWholeNumber(f[2], &frame) && frame >= 0, what, ":", line, ": frame id '", f[2],
               "' is not a whole number >= 0");
    b.frame = frame;
    double c[4];
    static const char* names[4] = {"TL_x", "TL_y", "BR_x", "BR_y"};
    for (int k = 0; k < 4; ++k)
      REEF_CHECK(toDouble(f[static_cast<std::size_t>(3 + k)], &c[k]), what, ":", line, ": ", names[k], " '",
                 f[static_cast<std::size_t>(3 + k)], "' is not a number");
    REEF_CHECK(c[2] > c[0] && c[3] > c[1], what, ":", line, ": the box (", c[0], ", ", c[1], ") - (", c[2], ", ", c[3],
               ") is empty or inverted (BR must be right of and below TL)");
    b.box = boundsOf({c[0], c[1], c[2], c[3]});
    double conf = 0;
    REEF_CHECK(toDouble(f[7], &conf), what, ":", line, ": confidence '", f[7], "' is not a number");
    const std::string id = trim(f[0]);
    std::int64_t idNumber = 0;
    REEF_CHECK(parseWholeNumber(id, &idNumber), what, ":", line, ": track id '", f[0], "' is not a whole number");
    auto it = trackAt.find(id);
    if (it == trackAt.end()) {
      it = trackAt.emplace(id, out.tracks.size()).first;
      LabelledTrack t;
      t.id = id;
      t.line = line;
      out.tracks.push_back(std::move(t));
      scores.emplace_back();
      firstSeen.emplace_back();
    }
    const std::size_t k = it->second;
    for (std::size_t i = 9; i < f.size();) {
      const std::string species = trim(f[i]);
      if (species.empty()) {
        ++i;
        continue;
      }
      if (species[0] == '(') break;  // attributes, key points, polygons: the rest of the row
      double score = 0;
      REEF_CHECK(i + 1 < f.size() && toDouble(f[i + 1], &score), what, ":", line, ": species '", species,
                 "' has no confidence after it (species and confidence come in pairs)");
      if (!scores[k].count(species)) firstSeen[k].push_back(species);
      scores[k][species] += score;
      i += 2;
    }
    out.tracks[k].boxes.push_back(std::move(b));
    ++out.rows;
  }
  std::vector<LabelledTrack> kept;
  for (std::size_t k = 0; k < out.tracks.size(); ++k) {
    if (firstSeen[k].empty()) {
      ++out.unlabelledTracks;
      continue;
    }
    std::string best = firstSeen[k][0];
    for (const auto& s : firstSeen[k])
      if (scores[k][s] > scores[k][best]) best = s;
    out.tracks[k].label = best;
    kept.push_back(std::move(out.tracks[k]));
  }
  out.tracks = std::move(kept);
  return out;
}

InterchangeFile parseBiigleCsv(const std::string& text, const std::string& what) {
  InterchangeFile out;
  const auto records = csvRecords(text, what);
  REEF_CHECK(!records.empty(), what, ": empty; expected a BIIGLE CSV report with its header line");
  const auto& header = records[0].second;
  const auto col = findColumns(header, {"label_name", "shape_id", "shape_name", "points", "frames", "annotation_id",
                                        "video_filename", "filename"});
  const int cLabel = col[0], cShapeId = col[1], cShape = col[2], cPoints = col[3], cFrames = col[4], cId = col[5],
            cVideo = col[6], cImage = col[7];
  out.video = cVideo >= 0;
  const int cFile = out.video ? cVideo : cImage;
  std::string missing;
  const std::vector<std::pair<int, const char*>> need = {
      {cLabel, "label_name"}, {cPoints, "points"}, {cId, "annotation_id"},
      {cFile, "video_filename (video report) or filename (image report)"}};
  for (const auto& [c, name] : need)
    if (c < 0) missing += (missing.empty() ? "" : ", ") + std::string(name);
  if (out.video && cFrames < 0) missing += (missing.empty() ? "" : ", ") + std::string("frames");
  if (cShapeId < 0 && cShape < 0) missing += (missing.empty() ? "" : ", ") + std::string("shape_name or shape_id");
  REEF_CHECK(missing.empty(), what, ":", records[0].first, ": the header lacks the column ", missing,
             " (a BIIGLE ", out.video ? "video" : "image", " annotation CSV report)");
  const int needFields = std::max({cLabel, cShapeId, cShape, cPoints, cFrames, cId, cFile}) + 1;
  std::map<std::string, std::size_t> annotationAt;
  for (std::size_t r = 1; r < records.size(); ++r) {
    const auto& [line, f] = records[r];
    REEF_CHECK(static_cast<int>(f.size()) >= needFields, what, ":", line, ": ", f.size(), " fields, the header names ",
               header.size());
    ++out.rows;
    const std::string id = trim(f[static_cast<std::size_t>(cId)]);
    REEF_CHECK(!id.empty(), what, ":", line, ": empty annotation_id");
    if (annotationAt.count(id)) {
      ++out.extraLabels;
      continue;
    }
    const std::string label = trim(f[static_cast<std::size_t>(cLabel)]);
    REEF_CHECK(!label.empty(), what, ":", line, ": empty label_name");
    // The shape: by name where given, else by BIIGLE's shape ids (1 point ... 5 rectangle, 4 circle).
    std::string shape = cShape >= 0 ? lower(f[static_cast<std::size_t>(cShape)]) : std::string();
    if (shape.empty() && cShapeId >= 0) {
      std::int64_t sid = 0;
      REEF_CHECK(parseWholeNumber(f[static_cast<std::size_t>(cShapeId)], &sid), what, ":", line, ": shape_id '",
                 f[static_cast<std::size_t>(cShapeId)], "' is not a whole number");
      shape = sid == 5 ? "rectangle" : sid == 4 ? "circle" : "other";
    }
    if (shape != "rectangle" && shape != "circle") {
      ++out.skippedShapes;
      continue;
    }
    const std::string place = what + ":" + std::to_string(line);
    Json points, frames;
    try {
      points = Json::parse(f[static_cast<std::size_t>(cPoints)], place + " points");
      if (out.video) frames = Json::parse(f[static_cast<std::size_t>(cFrames)], place + " frames");
    } catch (const Error& e) {
      REEF_FAIL(e.what());
    }
    REEF_CHECK(points.isArray(), place, ": points is not a JSON array");
    // One coordinate list per key frame (video), or the one list (image).
    std::vector<const Json*> lists;
    std::vector<double> times;
    if (out.video) {
      REEF_CHECK(frames.isArray() && frames.size() == points.size(), place, ": frames (", frames.size(),
                 " times) and points (", points.size(), " key frames) differ in length");
      for (std::size_t k = 0; k < points.size(); ++k) {
        if (frames[k].isNull()) continue;  // a gap in the annotation
        REEF_CHECK(frames[k].isNumber() && frames[k].asDouble() >= 0, place, ": key frame ", k + 1,
                   " has no time >= 0 in seconds");
        REEF_CHECK(points[k].isArray(), place, ": key frame ", k + 1, " has no coordinate list");
        lists.push_back(&points[k]);
        times.push_back(frames[k].asDouble());
      }
    } else {
      lists.push_back(&points);
      times.push_back(-1);
    }
    LabelledTrack t;
    t.id = id;
    t.label = label;
    t.line = line;
    for (std::size_t k = 0; k < lists.size(); ++k) {
      std::vector<double> xy;
      for (const auto& v : lists[k]->items()) {
        REEF_CHECK(v.isNumber(), place, ": a coordinate is not a number");
        xy.push_back(v.asDouble());
      }
      TrackBox b;
      b.line = line;
      b.seconds = times[k];
      b.image = trim(f[static_cast<std::size_t>(cFile)]);
      if (shape == "rectangle") {
        REEF_CHECK(xy.size() == 8, place, ": a rectangle has 4 corners (8 numbers), got ", xy.size());
        b.box = boundsOf(xy);
      } else {
        REEF_CHECK(xy.size() == 3 && xy[2] > 0, place, ": a circle is x, y, radius > 0");
        b.box = boundsOf({xy[0] - xy[2], xy[1] - xy[2], xy[0] + xy[2], xy[1] + xy[2]});
      }
      REEF_CHECK(b.box.width > 0 && b.box.height > 0, place, ": the shape has no area");
      t.boxes.push_back(std::move(b));
    }
    REEF_CHECK(!t.boxes.empty(), place, ": the annotation has no key frame");
    annotationAt[id] = out.tracks.size();
    out.tracks.push_back(std::move(t));
  }
  return out;
}

}  // namespace reef
