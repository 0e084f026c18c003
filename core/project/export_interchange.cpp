// CoralNet, VIAME and BIIGLE exports (core/project/export.h).
#include "core/project/export_internal.h"

#include <sys/stat.h>
#include <unistd.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <ctime>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <set>
#include <unordered_map>
#include <vector>

#include "core/project/embed_service.h"
#include "core/project/frames.h"
#include "core/project/interchange.h"
#include "core/project/project.h"
#include "core/store/database.h"
#include "core/util/error.h"
#include "core/util/fileio.h"
#include "core/util/job.h"
#include "core/video/frame_source.h"

namespace reef {

namespace fs = std::filesystem;

namespace export_detail {

namespace {

std::string fmtNumber(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

std::string stemOf(const std::string& path) {
  std::string name = fs::path(sourceMediaPath(path)).filename().string();
  const std::size_t dot = name.rfind('.');
  if (dot != std::string::npos && dot > 0) name = name.substr(0, dot);
  return sanitizeFileName(name);
}

// OUT with `suffix` put before its extension: ("a/b.csv", "_x") -> "a/b_x.csv".
std::string withSuffix(const std::string& out, const std::string& suffix) {
  fs::path p(out);
  const std::string ext = p.extension().string();
  return (p.parent_path() / (p.stem().string() + suffix + (ext.empty() ? ".csv" : ext))).string();
}

// The rows whose source has frames; the others are counted in r.noFrames.
std::vector<Row> rowsWithFrames(Context& c, ExportReport& r) {
  std::vector<Row> rows = loadRows(c), kept;
  kept.reserve(rows.size());
  for (auto& x : rows) {
    if (sourceHasFrames(c.sourcePaths[x.source])) kept.push_back(std::move(x));
    else ++r.noFrames;
  }
  REEF_CHECK(!kept.empty(), c.project.path(), ": every labelled patch is an imported ImageFolder patch, which has no ",
             "source frame to place it on; nothing to export in this format");
  return kept;
}

// The image name of every (source, frame) the rows use: an image folder's file name, or
// "<video stem>_<frame>.png"; names two sources share get "<source id>_" in front.
std::map<std::pair<std::int64_t, std::int64_t>, std::string> frameNames(Context& c, const std::vector<Row>& rows) {
  std::map<std::pair<std::int64_t, std::int64_t>, std::string> names;
  std::map<std::int64_t, std::vector<std::string>> listings;
  for (const auto& x : rows) {
    auto key = std::make_pair(x.source, x.frame);
    if (names.count(key)) continue;
    const std::string& path = c.sourcePaths[x.source];
    if (c.sourceKinds[x.source] == "image_folder") {
      auto it = listings.find(x.source);
      if (it == listings.end()) it = listings.emplace(x.source, listImageNames(sourceMediaPath(path))).first;
      REEF_CHECK(x.frame >= 0 && x.frame < static_cast<std::int64_t>(it->second.size()), sourceMediaPath(path),
                 ": has no image ", x.frame, " any more (the folder changed since it was tracked)");
      names[key] = it->second[static_cast<std::size_t>(x.frame)];
    } else {
      char buf[32];
      std::snprintf(buf, sizeof buf, "_%06lld.png", static_cast<long long>(x.frame));
      names[key] = stemOf(path) + buf;
    }
  }
  std::map<std::string, std::set<std::int64_t>> owners;
  for (const auto& [key, name] : names) owners[name].insert(key.first);
  for (auto& [key, name] : names)
    if (owners[name].size() > 1) name = std::to_string(key.first) + "_" + name;
  return names;
}

// Suggestions: per exported sequence, the classes by cosine to each class's mean embedding.
struct Suggestions {
  std::map<std::int64_t, std::vector<std::pair<std::int64_t, int>>> top;  // sequence -> (class, percent), best first
};

Suggestions suggestClasses(Context& c, const std::vector<Row>& rows) {
  Database& db = c.project.db();
  const std::int64_t model = db.queryInt("SELECT COALESCE(model_id, 0) FROM clusterings WHERE id = ?", c.clustering);
  REEF_CHECK(model != 0, c.project.path(), ": the current clustering has no embedding model, so there are no class ",
             "similarities to suggest (export without the suggestions, or embed and cluster first)");
  std::map<std::int64_t, std::int64_t> classOf;  // sequence -> class
  for (const auto& x : rows) classOf[x.sequence] = x.classId;
  std::vector<std::int64_t> ids;
  for (const auto& kv : classOf) ids.push_back(kv.first);
  EmbeddingMatrix e = loadEmbeddings(db, model, &ids);
  REEF_CHECK(!e.sequenceIds.empty(), c.project.path(), ": no exported sequence has an embedding of the clustering's ",
             "model; run reefsearch embed");
  const auto d = static_cast<std::size_t>(e.cols);
  std::vector<float> unit(e.data.size());
  for (std::size_t i = 0; i < e.sequenceIds.size(); ++i) {
    double n = 0;
    for (std::size_t k = 0; k < d; ++k) n += double(e.data[i * d + k]) * e.data[i * d + k];
    const double inv = n > 0 ? 1.0 / std::sqrt(n) : 0.0;
    for (std::size_t k = 0; k < d; ++k) unit[i * d + k] = static_cast<float>(e.data[i * d + k] * inv);
  }
  std::map<std::int64_t, std::vector<double>> centroid;
  for (std::size_t i = 0; i < e.sequenceIds.size(); ++i) {
    auto& m = centroid[classOf[e.sequenceIds[i]]];
    m.resize(d, 0.0);
    for (std::size_t k = 0; k < d; ++k) m[k] += unit[i * d + k];
  }
  for (auto& [cls, m] : centroid) {
    double n = 0;
    for (double v : m) n += v * v;
    for (double& v : m) v = n > 0 ? v / std::sqrt(n) : 0.0;
  }
  constexpr double kTemperature = 0.05;
  Suggestions out;
  for (std::size_t i = 0; i < e.sequenceIds.size(); ++i) {
    std::vector<std::pair<double, std::int64_t>> sim;
    for (const auto& [cls, m] : centroid) {
      double dot = 0;
      for (std::size_t k = 0; k < d; ++k) dot += unit[i * d + k] * m[k];
      sim.emplace_back(dot, cls);
    }
    std::sort(sim.begin(), sim.end(), [](const auto& a, const auto& b) { return a.first > b.first || (a.first == b.first && a.second < b.second); });
    double z = 0;
    for (const auto& s : sim) z += std::exp((s.first - sim[0].first) / kTemperature);
    auto& top = out.top[e.sequenceIds[i]];
    for (std::size_t k = 0; k < sim.size() && k < 5; ++k)
      top.emplace_back(sim[k].second,
                       static_cast<int>(std::floor(100.0 * std::exp((sim[k].first - sim[0].first) / kTemperature) / z)));
  }
  return out;
}

// Writes every (source, frame) named into `dir` (new or empty; built in a temporary sibling and
// renamed into place): image-folder images copied byte for byte, video frames decoded to PNG.
std::int64_t writeFrames(Context& c, const std::map<std::pair<std::int64_t, std::int64_t>, std::string>& names,
                         const std::string& dirIn, ExportReport& r) {
  const std::string dir = trimSlashes(dirIn);
  const bool existed = checkFolderTarget(dir);
  std::error_code ec;
  const std::string tmp = dir + ".tmp-export-" + std::to_string(::getpid());
  fs::remove_all(tmp, ec);
  if (::mkdir(tmp.c_str(), 0755) != 0) REEF_FAIL(dir, ": cannot write here (", std::strerror(errno), ")");
  std::int64_t written = 0;
  try {
    std::int64_t openSource = -1, at = 0;
    cv::VideoCapture cap;
    std::vector<std::string> listing;
    for (const auto& [key, name] : names) {  // (source, frame) order: each video read forward once
      c.ctx.checkCancelled();
      const std::string media = sourceMediaPath(c.sourcePaths[key.first]);
      const std::string target = tmp + "/" + name;
      if (c.sourceKinds[key.first] == "image_folder") {
        if (openSource != key.first) listing = listImageNames(media);
        openSource = key.first;
        const std::string bytes = readFile(media + "/" + listing[static_cast<std::size_t>(key.second)]);
        writeWhole(target, std::vector<unsigned char>(bytes.begin(), bytes.end()));
        r.bytes += static_cast<std::int64_t>(bytes.size());
      } else {
        if (openSource != key.first || at > key.second) {
          cap.release();
          REEF_CHECK(openVideoFile(cap, media), media, ": cannot open the video to write its frames");
          openSource = key.first;
          at = 0;
        }
        for (; at < key.second; ++at) REEF_CHECK(cap.grab(), media, ": the video ends before frame ", key.second);
        cv::Mat frame;
        REEF_CHECK(cap.read(frame) && !frame.empty(), media, ": cannot decode frame ", key.second);
        ++at;
        std::vector<unsigned char> png;
        REEF_CHECK(cv::imencode(".png", frame, png), target, ": cannot encode the frame");
        writeWhole(target, png);
        r.bytes += static_cast<std::int64_t>(png.size());
      }
      if (++written % 16 == 0) c.ctx.report(written, static_cast<std::int64_t>(names.size()), "writing frames");
    }
    if (existed && ::rmdir(dir.c_str()) != 0) REEF_FAIL(dir, ": cannot replace the empty folder (", std::strerror(errno), ")");
    if (::rename(tmp.c_str(), dir.c_str()) != 0) {
      const int e = errno;
      if (existed) ::mkdir(dir.c_str(), 0755);
      REEF_FAIL(dir, ": cannot move the frames into place (", std::strerror(e), ")");
    }
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
  return written;
}

}  // namespace

void exportCoralNet(Context& c, const std::string& out, const ExportOptions& o, ExportReport& r) {
  const std::string labelset = o.labelset.empty() ? withSuffix(out, "_labelset") : o.labelset;
  checkFileTarget(labelset);
  if (!o.framesDir.empty()) checkFolderTarget(trimSlashes(o.framesDir));
  std::vector<Row> rows = rowsWithFrames(c, r);
  const auto names = frameNames(c, rows);
  Suggestions sug;
  if (o.withSuggestions) sug = suggestClasses(c, rows);
  std::string text = "Name,Row,Column,Label";
  if (o.withSuggestions) {
    for (int k = 1; k <= 5; ++k) text += ",Machine suggestion " + std::to_string(k);
    for (int k = 1; k <= 5; ++k) text += ",Machine confidence " + std::to_string(k);
  }
  text += '\n';
  for (const auto& x : rows) {
    text += csvField(names.at({x.source, x.frame}));
    text += ',' + std::to_string(x.y + x.h / 2) + ',' + std::to_string(x.x + x.w / 2) + ',';
    text += csvField(c.classNames[x.classId]);
    if (o.withSuggestions) {
      auto it = sug.top.find(x.sequence);
      std::string classes, percents;
      for (int k = 0; k < 5; ++k) {
        const bool has = it != sug.top.end() && k < static_cast<int>(it->second.size());
        classes += ',' + (has ? csvField(c.classNames[it->second[static_cast<std::size_t>(k)].first]) : std::string());
        percents += ',' + (has ? std::to_string(it->second[static_cast<std::size_t>(k)].second) : std::string());
      }
      text += classes + percents;
    }
    text += '\n';
  }
  std::string labels = "\"Label ID\",\"Short Code\"\n";
  for (const auto& [id, name] : c.classNames) labels += std::to_string(id) + ',' + csvField(name) + '\n';
  c.ctx.checkCancelled();
  if (!o.framesDir.empty()) r.framesWritten = writeFrames(c, names, o.framesDir, r);
  writeFileAtomic(labelset, labels);
  writeFileAtomic(out, text);
  r.files = {out, labelset};
  tally(r, rows);
  r.images = static_cast<std::int64_t>(names.size());
  r.bytes += static_cast<std::int64_t>(text.size() + labels.size());
}

void exportViame(Context& c, const std::string& out, ExportReport& r) {
  std::vector<Row> rows = rowsWithFrames(c, r);
  const auto names = frameNames(c, rows);
  std::map<std::int64_t, std::string> texts;  // per source
  for (const auto& x : rows) {
    std::string& t = texts[x.source];
    const bool video = c.sourceKinds[x.source] == "video";
    const double fps = c.sourceFps[x.source];
    if (t.empty()) {
      t = std::string(kViameHeader) + "\n";
      if (video && fps > 0) t += "# metadata,fps: " + fmtNumber(fps) + ",\"exported_by: ReefSearch\"\n";
    }
    t += std::to_string(x.sequence) + ',';
    t += csvField(video ? (fps > 0 ? viameTimestamp(static_cast<double>(x.frame) / fps) : std::string())
                        : names.at({x.source, x.frame}));
    t += ',' + std::to_string(x.frame);
    for (auto v : {x.x, x.y, x.x + x.w, x.y + x.h}) t += ',' + std::to_string(v);
    t += ",1,-1," + csvField(c.classNames[x.classId]) + ",1,(atr) cluster_id " + std::to_string(x.cluster) + '\n';
  }
  std::map<std::int64_t, std::string> files;
  std::set<std::string> used;
  for (const auto& [source, text] : texts) {
    std::string f = texts.size() == 1 ? out : withSuffix(out, "_" + stemOf(c.sourcePaths[source]));
    if (!used.insert(f).second) f = withSuffix(out, "_" + std::to_string(source));
    used.insert(f);
    checkFileTarget(f);
    files[source] = f;
  }
  c.ctx.checkCancelled();
  for (const auto& [source, text] : texts) {
    writeFileAtomic(files[source], text);
    r.files.push_back(files[source]);
    r.bytes += static_cast<std::int64_t>(text.size());
  }
  tally(r, rows);
  r.images = static_cast<std::int64_t>(names.size());
}

std::string nowUtc() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S", &tm);
  return buf;
}

Json rectangle(const Row& x) {
  return Json::array().push(x.x).push(x.y).push(x.x + x.w).push(x.y).push(x.x + x.w).push(x.y + x.h).push(x.x).push(x.y + x.h);
}

void exportBiigle(Context& c, const std::string& out, ExportReport& r) {
  std::vector<Row> rows = rowsWithFrames(c, r);
  const auto names = frameNames(c, rows);
  const std::string created = nowUtc();
  std::string video = std::string(kBiigleVideoHeader) + "\n", image = std::string(kBiigleImageHeader) + "\n";
  bool anyVideo = false, anyImage = false;
  std::map<std::pair<std::int64_t, std::int64_t>, std::int64_t> imageIds;
  for (const auto& [key, name] : names) imageIds.emplace(key, static_cast<std::int64_t>(imageIds.size()) + 1);
  auto labelFields = [&](const Row& x, std::int64_t rowId) {
    const std::string& name = c.classNames[x.classId];
    return std::to_string(rowId) + ',' + std::to_string(x.classId) + ',' + csvField(name) + ',' + csvField(name) +
           ",0,ReefSearch,,";
  };
  for (std::size_t i = 0; i < rows.size();) {
    const Row& x = rows[i];
    if (c.sourceKinds[x.source] == "video") {
      std::size_t j = i;
      const double fps = c.sourceFps[x.source];
      REEF_CHECK(fps > 0, c.sourcePaths[x.source], ": the video has no frame rate, so its frames have no times for BIIGLE");
      Json points = Json::array(), frames = Json::array();
      for (; j < rows.size() && rows[j].sequence == x.sequence; ++j) {
        points.push(rectangle(rows[j]));
        frames.push(static_cast<double>(rows[j].frame) / fps);
      }
      const auto size = c.sourceSizes[x.source];
      video += labelFields(x, x.sequence) + std::to_string(x.source) + ',' +
               csvField(fs::path(sourceMediaPath(c.sourcePaths[x.source])).filename().string()) + ",5,Rectangle," +
               csvField(points.dump()) + ',' + csvField(frames.dump()) + ',' + std::to_string(x.sequence) + ',' +
               created + ',' +
               csvField(Json::object().set("width", size.first).set("height", size.second).set("fps", fps).dump()) + '\n';
      anyVideo = true;
      i = j;
    } else {
      image += labelFields(x, x.patch) + std::to_string(imageIds.at({x.source, x.frame})) + ',' +
               csvField(names.at({x.source, x.frame})) + ",5,Rectangle," + csvField(rectangle(x).dump()) + ',' +
               csvField(Json::object().set("sequence_id", x.sequence).set("cluster_id", x.cluster).dump()) + ',' +
               std::to_string(x.patch) + ',' + created + '\n';
      anyImage = true;
      ++i;
    }
  }
  const std::string imageFile = anyVideo ? withSuffix(out, "_images") : out;
  if (anyImage) checkFileTarget(imageFile);
  c.ctx.checkCancelled();
  if (anyVideo) {
    writeFileAtomic(out, video);
    r.files.push_back(out);
    r.bytes += static_cast<std::int64_t>(video.size());
  }
  if (anyImage) {
    writeFileAtomic(imageFile, image);
    r.files.push_back(imageFile);
    r.bytes += static_cast<std::int64_t>(image.size());
  }
  tally(r, rows);
  r.images = static_cast<std::int64_t>(names.size());
}

}  // namespace export_detail
}  // namespace reef
