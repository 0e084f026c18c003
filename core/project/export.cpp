#include "core/project/export.h"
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

ExportFormat parseExportFormat(const std::string& name) {
  if (name == "csv") return ExportFormat::Csv;
  if (name == "imagefolder") return ExportFormat::ImageFolder;
  if (name == "coco") return ExportFormat::Coco;
  if (name == "coralnet") return ExportFormat::CoralNet;
  if (name == "viame") return ExportFormat::Viame;
  if (name == "biigle") return ExportFormat::Biigle;
  REEF_FAIL("unknown export format '", name, "' (choose csv, imagefolder, coco, coralnet, viame or biigle)");
}

std::string exportFormatName(ExportFormat format) {
  switch (format) {
    case ExportFormat::Csv: return "csv";
    case ExportFormat::ImageFolder: return "imagefolder";
    case ExportFormat::Coco: return "coco";
    case ExportFormat::CoralNet: return "coralnet";
    case ExportFormat::Viame: return "viame";
    case ExportFormat::Biigle: return "biigle";
  }
  return "?";
}

Json ExportReport::toJson() const {
  return Json::object()
      .set("format", format)
      .set("path", path)
      .set("clustering_id", clusteringId)
      .set("classes", classes)
      .set("clusters", clusters)
      .set("sequences", sequences)
      .set("patches", patches)
      .set("images", images)
      .set("bytes", bytes)
      .set("no_frames", noFrames)
      .set("frames_written", framesWritten)
      .set("files", [&] {
        Json a = Json::array();
        for (const auto& f : files) a.push(f);
        return a;
      }())
      .set("seconds", seconds);
}

std::string csvField(const std::string& value) {
  bool quote = !value.empty() && (value.front() == ' ' || value.back() == ' ');
  for (char c : value)
    if (c == ',' || c == '"' || c == '\n' || c == '\r') quote = true;
  if (!quote) return value;
  std::string out = "\"";
  for (char c : value) {
    if (c == '"') out += '"';
    out += c;
  }
  out += '"';
  return out;
}

std::string sanitizeFileName(const std::string& name) {
  std::string s;
  for (unsigned char c : name) {
    bool bad = c < 0x20 || c == 0x7f || c == '/' || c == '\\' || c == ':' || c == '*' || c == '?' || c == '"' ||
               c == '<' || c == '>' || c == '|';
    s += bad ? '_' : static_cast<char>(c);
  }
  size_t b = s.find_first_not_of(" .");
  size_t e = s.find_last_not_of(" .");
  s = b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
  if (s.empty()) return "_";
  return s;
}

namespace export_detail {


const char* kSelect =
    "SELECT p.sequence_id, p.id, c.id, c.class_id, q.source_id, p.frame_index, p.x, p.y, p.w, p.h, p.encoding%s "
    "FROM cluster_members m "
    "JOIN clusters c ON c.id = m.cluster_id "
    "JOIN sequences q ON q.id = m.sequence_id "
    "JOIN patches p ON p.sequence_id = m.sequence_id "
    "WHERE m.clustering_id = ? AND c.class_id IS NOT NULL AND c.junk = 0 "
    "ORDER BY p.sequence_id, p.ord";

std::string selectSql(bool withImage) {
  char buf[1024];
  std::snprintf(buf, sizeof buf, kSelect, withImage ? ", p.image" : "");
  return buf;
}

Row readRow(const Statement& q) {
  Row r;
  r.sequence = q.int64(0);
  r.patch = q.int64(1);
  r.cluster = q.int64(2);
  r.classId = q.int64(3);
  r.source = q.int64(4);
  r.frame = q.int64(5);
  r.x = q.int64(6);
  r.y = q.int64(7);
  r.w = q.int64(8);
  r.h = q.int64(9);
  r.encoding = q.text(10);
  return r;
}


// Checks the preconditions shared by all formats and loads the small lookup tables.
void prepare(Context& c) {
  Database& db = c.project.db();
  c.clustering = db.queryInt("SELECT id FROM clusterings WHERE is_current = 1 ORDER BY id DESC LIMIT 1");
  REEF_CHECK(c.clustering != 0, c.project.path(),
             ": the project has no current clustering, so there are no labels to export (run reefsearch cluster)");
  {
    auto& q = db.prepare("SELECT id, name FROM classes ORDER BY id");
    while (q.step()) c.classNames[q.int64(0)] = q.text(1);
    q.reset();
  }
  REEF_CHECK(!c.classNames.empty(), c.project.path(), ": the project has no classes yet; create classes and assign clusters to them before exporting");
  auto& n = db.prepare(
      "SELECT count(*) FROM cluster_members m JOIN clusters c ON c.id = m.cluster_id "
      "JOIN patches p ON p.sequence_id = m.sequence_id "
      "WHERE m.clustering_id = ? AND c.class_id IS NOT NULL AND c.junk = 0");
  n.bind(1, c.clustering);
  n.step();
  c.total = n.int64(0);
  n.reset();
  REEF_CHECK(c.total > 0, c.project.path(),
             ": no cluster of the current clustering has been assigned a class (or they hold no patches); nothing to export");
  auto& s = db.prepare("SELECT id, path, width, height, kind, fps FROM sources");
  while (s.step()) {
    c.sourcePaths[s.int64(0)] = s.text(1);
    c.sourceSizes[s.int64(0)] = {s.int64(2), s.int64(3)};
    c.sourceKinds[s.int64(0)] = s.text(4);
    c.sourceFps[s.int64(0)] = s.real(5);
  }
  s.reset();
}

void tally(ExportReport& r, const std::vector<Row>& rows) {
  std::set<std::int64_t> classes, clusters, sequences;
  for (const auto& x : rows) {
    classes.insert(x.classId);
    clusters.insert(x.cluster);
    sequences.insert(x.sequence);
  }
  r.classes = static_cast<std::int64_t>(classes.size());
  r.clusters = static_cast<std::int64_t>(clusters.size());
  r.sequences = static_cast<std::int64_t>(sequences.size());
  r.patches = static_cast<std::int64_t>(rows.size());
}

std::vector<Row> loadRows(Context& c) {
  std::vector<Row> rows;
  rows.reserve(static_cast<size_t>(c.total));
  auto& q = c.project.db().prepare(selectSql(false));
  q.bind(1, c.clustering);
  try {
    while (q.step()) {
      rows.push_back(readRow(q));
      if (rows.size() % 4096 == 0) {
        c.ctx.checkCancelled();
        c.ctx.report(static_cast<std::int64_t>(rows.size()), c.total, "reading labels");
      }
    }
  } catch (...) {
    q.reset();
    throw;
  }
  q.reset();
  return rows;
}

// Checks a csv/coco target before any work: not a folder, in a folder that exists and is writable.
void checkFileTarget(const std::string& out) {
  struct stat st {};
  if (::stat(out.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) REEF_FAIL(out, ": is a folder; give a file name to write");
  fs::path parent = fs::path(out).parent_path();
  std::string dir = parent.empty() ? "." : parent.string();
  if (::stat(dir.c_str(), &st) != 0) REEF_FAIL(out, ": cannot write (", dir, ": ", std::strerror(errno), ")");
  REEF_CHECK(S_ISDIR(st.st_mode), out, ": cannot write (", dir, " is not a folder)");
  REEF_CHECK(::access(dir.c_str(), W_OK) == 0, out, ": cannot write (", dir, ": ", std::strerror(errno), ")");
}

void exportCsv(Context& c, const std::string& out, ExportReport& r) {
  checkFileTarget(out);
  std::vector<Row> rows = loadRows(c);
  std::string text = "sequence_id,patch_id,class,cluster_id,source,frame_index,x,y,w,h\n";
  text.reserve(rows.size() * 64 + 128);
  for (const auto& x : rows) {
    text += std::to_string(x.sequence);
    text += ',';
    text += std::to_string(x.patch);
    text += ',';
    text += csvField(c.classNames[x.classId]);
    text += ',';
    text += std::to_string(x.cluster);
    text += ',';
    text += csvField(c.sourcePaths[x.source]);
    for (auto v : {x.frame, x.x, x.y, x.w, x.h}) {
      text += ',';
      text += std::to_string(v);
    }
    text += '\n';
  }
  c.ctx.checkCancelled();
  writeFileAtomic(out, text);
  tally(r, rows);
  r.bytes = static_cast<std::int64_t>(text.size());
}

void exportCoco(Context& c, const std::string& out, ExportReport& r) {
  checkFileTarget(out);
  std::vector<Row> rows = loadRows(c);
  // Images: one per (source, frame), numbered in (source, frame) order.
  std::map<std::pair<std::int64_t, std::int64_t>, std::int64_t> imageIds;
  for (const auto& x : rows) imageIds.emplace(std::make_pair(x.source, x.frame), 0);
  std::int64_t next = 1;
  for (auto& [key, id] : imageIds) id = next++;

  // The document is written piecewise (each element through the Json writer) so that hundreds of
  // thousands of annotations never live as one Json tree.
  std::string text;
  text.reserve(rows.size() * 160 + imageIds.size() * 120 + 1024);
  text += "{\"info\":";
  text += Json::object()
              .set("description", "ReefSearch labels of clustering " + std::to_string(c.clustering))
              .set("version", "1.0")
              .set("contributor", "ReefSearch")
              .dump();
  text += ",\"licenses\":[],\"images\":[";
  bool first = true;
  for (const auto& [key, id] : imageIds) {
    auto size = c.sourceSizes[key.first];
    if (!first) text += ',';
    first = false;
    text += Json::object()
                .set("id", id)
                .set("file_name", c.sourcePaths[key.first] + "#frame=" + std::to_string(key.second))
                .set("width", size.first)
                .set("height", size.second)
                .set("frame_index", key.second)
                .dump();
  }
  text += "],\"annotations\":[";
  first = true;
  std::int64_t done = 0;
  for (const auto& x : rows) {
    if (!first) text += ',';
    first = false;
    text += Json::object()
                .set("id", x.patch)
                .set("image_id", imageIds[{x.source, x.frame}])
                .set("category_id", x.classId)
                .set("bbox", Json::array().push(x.x).push(x.y).push(x.w).push(x.h))
                .set("area", x.w * x.h)
                .set("iscrowd", 0)
                .set("sequence_id", x.sequence)
                .set("cluster_id", x.cluster)
                .dump();
    if (++done % 8192 == 0) {
      c.ctx.checkCancelled();
      c.ctx.report(done, c.total, "writing COCO annotations");
    }
  }
  text += "],\"categories\":[";
  first = true;
  for (const auto& [id, name] : c.classNames) {
    if (!first) text += ',';
    first = false;
    text += Json::object().set("id", id).set("name", name).set("supercategory", "reef").dump();
  }
  text += "]}\n";
  c.ctx.checkCancelled();
  writeFileAtomic(out, text);
  tally(r, rows);
  r.images = static_cast<std::int64_t>(imageIds.size());
  r.bytes = static_cast<std::int64_t>(text.size());
}

void writeWhole(const std::string& path, const std::vector<unsigned char>& bytes) {
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) REEF_FAIL(path, ": cannot write (", std::strerror(errno), ")");
  size_t n = bytes.empty() ? 0 : std::fwrite(bytes.data(), 1, bytes.size(), f);
  int e = errno;
  bool ok = n == bytes.size();
  if (std::fclose(f) != 0) ok = false;
  if (!ok) REEF_FAIL(path, ": write failed (", std::strerror(e), ")");
}

std::string trimSlashes(std::string out) {
  while (out.size() > 1 && out.back() == '/') out.pop_back();
  return out;
}

// Checks an imagefolder target: new, or an empty folder (returns true for an existing one).
bool checkFolderTarget(const std::string& out) {
  std::error_code ec;
  struct stat st {};
  if (::stat(out.c_str(), &st) == 0) {
    REEF_CHECK(S_ISDIR(st.st_mode), out, ": exists and is not a folder; the imagefolder export needs a new or empty folder");
    REEF_CHECK(fs::is_empty(out, ec) && !ec, out, ": the folder is not empty; choose a new or empty folder (nothing was written)");
    return true;
  }
  REEF_CHECK(errno == ENOENT, out, ": ", std::strerror(errno));
  return false;
}

void exportImageFolder(Context& c, const std::string& outIn, ExportReport& r) {
  const std::string out = trimSlashes(outIn);
  std::error_code ec;
  const bool existed = checkFolderTarget(out);
  fs::path target(out);
  fs::path parent = target.has_parent_path() ? target.parent_path() : fs::path(".");
  if (!fs::exists(parent, ec)) {
    fs::create_directories(parent, ec);
    REEF_CHECK(!ec, out, ": cannot create the parent folder (", ec.message(), ")");
  }
  // Everything goes into a temporary sibling first; it is renamed into place at the end.
  std::string tmp = out + ".tmp-export-" + std::to_string(::getpid());
  fs::remove_all(tmp, ec);
  if (::mkdir(tmp.c_str(), 0755) != 0) REEF_FAIL(out, ": cannot write here (", std::strerror(errno), ")");
  try {
    // One folder per class, collisions of sanitised names resolved with the class id.
    std::map<std::int64_t, std::string> folder;
    std::set<std::string> used;
    for (const auto& [id, name] : c.classNames) {
      std::string f = sanitizeFileName(name);
      if (!used.insert(f).second) {
        f += "_" + std::to_string(id);
        used.insert(f);
      }
      folder[id] = f;
    }
    std::set<std::int64_t> made;
    std::vector<Row> rows;
    rows.reserve(static_cast<size_t>(c.total));
    auto& q = c.project.db().prepare(selectSql(true));
    q.bind(1, c.clustering);
    try {
      while (q.step()) {
        Row x = readRow(q);
        std::string dir = tmp + "/" + folder[x.classId];
        if (made.insert(x.classId).second && ::mkdir(dir.c_str(), 0755) != 0)
          REEF_FAIL(dir, ": cannot create (", std::strerror(errno), ")");
        const char* ext = x.encoding == "png" ? ".png" : ".jpg";
        std::vector<unsigned char> bytes = q.blob(11);
        writeWhole(dir + "/" + std::to_string(x.sequence) + "_" + std::to_string(x.patch) + ext, bytes);
        r.bytes += static_cast<std::int64_t>(bytes.size());
        rows.push_back(std::move(x));
        if (rows.size() % 1024 == 0) {
          c.ctx.checkCancelled();
          c.ctx.report(static_cast<std::int64_t>(rows.size()), c.total, "writing patch images");
        }
      }
    } catch (...) {
      q.reset();
      throw;
    }
    q.reset();
    if (existed && ::rmdir(out.c_str()) != 0) REEF_FAIL(out, ": cannot replace the empty folder (", std::strerror(errno), ")");
    if (::rename(tmp.c_str(), out.c_str()) != 0) {
      int e = errno;
      if (existed) ::mkdir(out.c_str(), 0755);
      REEF_FAIL(out, ": cannot move the export into place (", std::strerror(e), ")");
    }
    tally(r, rows);
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
}

}  // namespace export_detail

using namespace export_detail;


const OptionTable<ExportOptions>& ExportOptions::table() {
  using O = ExportOptions;
  static const OptionTable<O> t =
      OptionTable<O>()
          .flag("with_suggestions", &O::withSuggestions, "coralnet: add the operator's five most likely classes with confidences")
          .text("frames_dir", &O::framesDir, "coralnet: write every frame the CSV names into DIR (new or empty)")
          .metavar("DIR")
          .text("labelset", &O::labelset, "coralnet: the labelset file (default: PATH's stem + _labelset.csv)")
          .metavar("FILE");
  return t;
}

void ExportOptions::checkFor(ExportFormat format) const {
  table().check(*this);
  if (format == ExportFormat::CoralNet || (!withSuggestions && framesDir.empty() && labelset.empty())) return;
  throw OptionError::relation({"", "with_suggestions", ", ", "frames_dir", " and ", "labelset", " go with the coralnet format"});
}

ExportReport exportLabels(Project& project, ExportFormat format, const std::string& out, JobContext& ctx) {
  return exportLabels(project, format, out, ExportOptions{}, ctx);
}

ExportReport exportLabels(Project& project, ExportFormat format, const std::string& out, const ExportOptions& options,
                          JobContext& ctx) {
  options.checkFor(format);
  REEF_CHECK(!out.empty(), "export: no output path given");
  auto t0 = std::chrono::steady_clock::now();
  // Cheap checks of the target first, so a bad path fails before any work.
  if (format == ExportFormat::ImageFolder) checkFolderTarget(trimSlashes(out));
  else checkFileTarget(out);
  Context c(project, ctx);
  prepare(c);
  ExportReport r;
  r.format = exportFormatName(format);
  r.path = out;
  r.clusteringId = c.clustering;
  switch (format) {
    case ExportFormat::Csv: exportCsv(c, out, r); break;
    case ExportFormat::ImageFolder: exportImageFolder(c, out, r); break;
    case ExportFormat::Coco: exportCoco(c, out, r); break;
    case ExportFormat::CoralNet: exportCoralNet(c, out, options, r); break;
    case ExportFormat::Viame: exportViame(c, out, r); break;
    case ExportFormat::Biigle: exportBiigle(c, out, r); break;
  }
  if (r.files.empty()) r.files.push_back(out);
  ctx.report(c.total, c.total, "exported");
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace reef
