#include "core/project/label_import.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <set>
#include <tuple>

#include "core/eval/classify.h"
#include "core/project/frames.h"
#include "core/project/import.h"
#include "core/project/project.h"
#include "core/store/database.h"
#include "core/util/csv.h"
#include "core/util/error.h"
#include "core/util/fileio.h"
#include "core/util/job.h"

namespace reef {

namespace {

const char* kPalette[] = {"#e6194b", "#3cb44b", "#ffe119", "#4363d8", "#f58231", "#911eb4",
                          "#46f0f0", "#f032e6", "#bcf60c", "#fabebe", "#008080", "#e6beff"};

// One labelled patch, ready to store.
struct Item {
  std::string label;
  std::int64_t frame = 0;  // the group
  cv::Rect box;            // in the source image
  std::vector<unsigned char> bytes;
};

std::vector<unsigned char> encodePatch(const cv::Mat& bgr, const std::string& encoding, const std::string& what) {
  std::vector<unsigned char> out;
  const bool ok = encoding == "png" ? cv::imencode(".png", bgr, out)
                                    : cv::imencode(".jpg", bgr, out, {cv::IMWRITE_JPEG_QUALITY, 95});
  REEF_CHECK(ok && !out.empty(), what, ": cannot encode the patch as ", encoding);
  return out;
}

cv::Mat readImage(const std::string& path, const std::string& what) {
  cv::Mat img;
  try {
    img = cv::imread(path, cv::IMREAD_COLOR);
  } catch (const cv::Exception&) {
    img.release();
  }
  REEF_CHECK(!img.empty(), what, ": cannot read or decode the image ", path);
  return img;
}

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.pop_back();
  std::size_t a = 0;  // (a UTF-8 byte-order mark is already gone: csvRecords skips it)
  while (a < s.size() && std::isspace(static_cast<unsigned char>(s[a]))) ++a;
  return s.substr(a);
}

bool parseInt(const std::string& text, long long* v) {
  std::string t = text;
  while (!t.empty() && std::isspace(static_cast<unsigned char>(t.back()))) t.pop_back();
  std::size_t a = 0;
  while (a < t.size() && std::isspace(static_cast<unsigned char>(t[a]))) ++a;
  t = t.substr(a);
  if (t.empty()) return false;
  char* end = nullptr;
  errno = 0;
  const long long x = std::strtoll(t.c_str(), &end, 10);
  if (errno || *end != '\0') return false;
  *v = x;
  return true;
}

std::vector<Item> readImageFolderItems(const LabelImportOptions& o, JobContext& ctx, std::int64_t* groups) {
  const PatchSet set = readImageFolder(o.imageFolder, o.groupBy, &ctx);
  std::vector<Item> items;
  items.reserve(set.size());
  for (std::size_t i = 0; i < set.size(); ++i) {
    ctx.checkCancelled();
    if (i % 64 == 0) ctx.report(static_cast<std::int64_t>(i), static_cast<std::int64_t>(set.size()), "reading labelled patches");
    const std::string path = set.root + "/" + set.paths[i];
    cv::Mat img = readImage(path, o.imageFolder);
    Item it;
    it.label = set.classes[static_cast<std::size_t>(set.labels[i])];
    it.frame = set.groups[i];
    it.box = cv::Rect(0, 0, img.cols, img.rows);
    it.bytes = encodePatch(img, o.encoding, path);
    items.push_back(std::move(it));
  }
  *groups = static_cast<std::int64_t>(set.groupNames.size());
  return items;
}

std::vector<Item> readCoralNetItems(const LabelImportOptions& o, JobContext& ctx, LabelImportReport& r) {
  const std::string& csv = o.coralnet;
  REEF_CHECK(pathExists(csv), csv, ": no such file");
  auto records = csvRecords(readFile(csv), csv);
  REEF_CHECK(!records.empty(), csv, ": empty; expected CoralNet's header Name,Row,Column,Label and one row per point");
  const auto& header = records[0].second;
  int cName = -1, cRow = -1, cCol = -1, cLabel = -1, cCode = -1;
  for (int i = 0; i < static_cast<int>(header.size()); ++i) {
    const std::string h = lower(header[static_cast<std::size_t>(i)]);
    if (h == "name") cName = i;
    else if (h == "row") cRow = i;
    else if (h == "column") cCol = i;
    else if (h == "label") cLabel = i;
    else if (h == "label code") cCode = i;
  }
  if (cLabel < 0) cLabel = cCode;
  std::string missing;
  for (const auto& [col, name] : {std::pair<int, const char*>{cName, "Name"}, {cRow, "Row"}, {cCol, "Column"},
                                  {cLabel, "Label (or Label code)"}})
    if (col < 0) missing += (missing.empty() ? "" : ", ") + std::string(name);
  REEF_CHECK(missing.empty(), csv, ":", records[0].first, ": the header lacks the column ", missing,
             " (CoralNet's export has Name, Row, Column, Label)");
  REEF_CHECK(records.size() > 1, csv, ": no labels at all (only the header)");
  REEF_CHECK(pathExists(o.images), o.images, ": the images folder does not exist");
  const std::vector<std::string> listing = listImageNames(o.images);
  std::map<std::string, std::int64_t> frameOf;
  for (std::size_t i = 0; i < listing.size(); ++i) frameOf[listing[i]] = static_cast<std::int64_t>(i);

  struct Point {
    int line;
    std::string name, label;
    long long row, col;
  };
  std::vector<Point> points;
  const int need = std::max({cName, cRow, cCol, cLabel}) + 1;
  for (std::size_t k = 1; k < records.size(); ++k) {
    const auto& [line, f] = records[k];
    REEF_CHECK(static_cast<int>(f.size()) >= need, csv, ":", line, ": ", f.size(), " fields, the header names ", need);
    Point p;
    p.line = line;
    p.name = f[static_cast<std::size_t>(cName)];
    p.label = f[static_cast<std::size_t>(cLabel)];
    while (!p.label.empty() && std::isspace(static_cast<unsigned char>(p.label.back()))) p.label.pop_back();
    REEF_CHECK(!p.name.empty(), csv, ":", line, ": empty image Name");
    REEF_CHECK(!p.label.empty(), csv, ":", line, ": empty label");
    REEF_CHECK(parseInt(f[static_cast<std::size_t>(cRow)], &p.row), csv, ":", line, ": Row '",
               f[static_cast<std::size_t>(cRow)], "' is not a whole number of pixels");
    REEF_CHECK(parseInt(f[static_cast<std::size_t>(cCol)], &p.col), csv, ":", line, ": Column '",
               f[static_cast<std::size_t>(cCol)], "' is not a whole number of pixels");
    REEF_CHECK(frameOf.count(p.name), csv, ":", line, ": image '", p.name, "' is not in ", o.images);
    points.push_back(std::move(p));
  }
  r.rowsRead = static_cast<std::int64_t>(points.size());
  // One image decoded at a time: points sorted by image (stable, so CSV order within an image).
  std::vector<std::size_t> order(points.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return frameOf[points[a].name] < frameOf[points[b].name];
  });
  const int half = o.patchSize / 2;
  std::vector<Item> items;
  std::string current;
  cv::Mat img, padded;
  std::set<std::int64_t> groups;
  for (std::size_t n = 0; n < order.size(); ++n) {
    const Point& p = points[order[n]];
    ctx.checkCancelled();
    if (n % 64 == 0) ctx.report(static_cast<std::int64_t>(n), static_cast<std::int64_t>(points.size()), "cutting patches at the points");
    if (p.name != current) {
      img = readImage(o.images + "/" + p.name, csv + ":" + std::to_string(p.line));
      padded.release();
      current = p.name;
    }
    REEF_CHECK(p.row >= 0 && p.col >= 0 && p.row <= img.rows && p.col <= img.cols, csv, ":", p.line, ": the point (row ",
               p.row, ", column ", p.col, ") is outside ", p.name, " (", img.cols, "x", img.rows, ")");
    // A point on the far edge (row == height, column == width: rounding in a downscaled export) is
    // the last pixel.
    const long long row = std::min<long long>(p.row, img.rows - 1), col = std::min<long long>(p.col, img.cols - 1);
    if (row != p.row || col != p.col) ++r.onEdge;
    const int x0 = static_cast<int>(col) - half, y0 = static_cast<int>(row) - half;
    cv::Rect box(x0, y0, o.patchSize, o.patchSize);
    cv::Mat patch;
    if (x0 >= 0 && y0 >= 0 && x0 + o.patchSize <= img.cols && y0 + o.patchSize <= img.rows) {
      patch = img(box);
    } else if (o.border == "pad") {
      if (padded.empty())
        cv::copyMakeBorder(img, padded, o.patchSize, o.patchSize, o.patchSize, o.patchSize, cv::BORDER_REFLECT_101);
      patch = padded(cv::Rect(x0 + o.patchSize, y0 + o.patchSize, o.patchSize, o.patchSize));
      box &= cv::Rect(0, 0, img.cols, img.rows);
      ++r.padded;
    } else {
      ++r.skippedBorder;
      continue;
    }
    Item it;
    it.label = p.label;
    it.frame = frameOf[p.name];
    it.box = box;
    it.bytes = encodePatch(patch.clone(), o.encoding, csv + ":" + std::to_string(p.line));
    groups.insert(it.frame);
    items.push_back(std::move(it));
  }
  r.groups = static_cast<std::int64_t>(groups.size());
  r.frames = static_cast<std::int64_t>(listing.size());
  REEF_CHECK(!items.empty(), csv, ": every one of the ", points.size(), " points is closer than ", half,
             " pixels to its image's border; use --border pad or a smaller --patch-size");
  return items;
}

}  // namespace

void LabelImportOptions::check() const {
  const bool folder = !imageFolder.empty(), coral = !coralnet.empty();
  REEF_CHECK(folder != coral, "import: give either --imagefolder DIR or --coralnet annotations.csv --images DIR");
  REEF_CHECK(!coral || !images.empty(), "import: --coralnet needs --images DIR (the folder of the annotated images)");
  REEF_CHECK(coral || images.empty(), "import: --images goes with --coralnet");
  REEF_CHECK(folder || groupBy.empty(), "import: --group-by goes with --imagefolder (CoralNet points are grouped by image)");
  REEF_CHECK(patchSize >= 32 && patchSize <= 1024, "import: --patch-size must be in [32, 1024], got ", patchSize);
  REEF_CHECK(border == "skip" || border == "pad", "import: --border must be skip or pad, got '", border, "'");
  REEF_CHECK(encoding == "jpg" || encoding == "png", "import: --encoding must be jpg or png, got '", encoding, "'");
}

Json LabelImportOptions::toJson() const {
  Json j = Json::object().set("encoding", encoding);
  if (!imageFolder.empty()) j.set("imagefolder", imageFolder).set("group_by", groupBy);
  else j.set("coralnet", coralnet).set("images", images).set("patch_size", patchSize).set("border", border);
  return j;
}

Json LabelImportReport::toJson() const {
  Json classes = Json::object();
  for (const auto& [k, v] : perClass) classes.set(k, v);
  Json created = Json::array(), reused = Json::array();
  for (const auto& c : newClasses) created.push(c);
  for (const auto& c : reusedClasses) reused.push(c);
  return Json::object()
      .set("kind", kind)
      .set("source", sourcePath)
      .set("source_id", sourceId)
      .set("clustering_id", clusteringId)
      .set("patches", patches)
      .set("groups", groups)
      .set("rows_read", rowsRead)
      .set("skipped_border", skippedBorder)
      .set("padded", padded)
      .set("on_far_edge", onEdge)
      .set("per_class", classes)
      .set("new_classes", created)
      .set("reused_classes", reused)
      .set("kept_clusters", keptClusters)
      .set("seconds", seconds);
}

LabelImportReport importLabelledPatches(Project& project, const LabelImportOptions& o, JobContext& ctx) {
  o.check();
  const auto t0 = std::chrono::steady_clock::now();
  Database& db = project.db();
  LabelImportReport r;
  std::vector<Item> items;
  const bool folder = !o.imageFolder.empty();
  r.kind = folder ? "imagefolder" : "coralnet";
  const std::string& input = folder ? o.imageFolder : o.coralnet;
  REEF_CHECK(pathExists(input), input, folder ? ": no such folder" : ": no such file");
  r.sourcePath = folder ? canonicalSourcePath(o.imageFolder) + "#imagefolder"
                        : canonicalSourcePath(o.images) + "#coralnet:" + canonicalSourcePath(o.coralnet);
  REEF_CHECK(db.queryInt("SELECT COUNT(*) FROM sources WHERE path = ?", r.sourcePath) == 0, r.sourcePath,
             ": imported into this project already");
  if (folder) {
    items = readImageFolderItems(o, ctx, &r.groups);
    r.rowsRead = static_cast<std::int64_t>(items.size());
  } else {
    items = readCoralNetItems(o, ctx, r);
  }
  REEF_CHECK(!items.empty(), input, ": no labelled patch to import");
  for (const auto& it : items) ++r.perClass[it.label];
  ctx.checkCancelled();
  ctx.report(0, 0, "storing " + std::to_string(items.size()) + " labelled patches");

  int width = 0, height = 0;
  for (const auto& it : items) {
    width = std::max(width, it.box.x + it.box.width);
    height = std::max(height, it.box.y + it.box.height);
  }
  Transaction tx(db);
  {
    auto& s = db.prepare(
        "INSERT INTO sources(path, kind, width, height, fps, frame_count, frames_read, frames_sampled, params) VALUES "
        "(?, 'image_folder', ?, ?, 0, ?, ?, ?, ?)");
    // CoralNet: the frames are the folder's images (frame index = place in its listing); an
    // ImageFolder import: its groups.
    const std::int64_t frames = r.frames > 0 ? r.frames : r.groups;
    s.bind(1, r.sourcePath).bind(2, width).bind(3, height).bind(4, frames).bind(5, frames).bind(6, frames);
    s.bind(7, o.toJson().set("import", r.kind).dump()).run();
    r.sourceId = db.lastInsertId();
  }
  // Classes: reused by name, else created with the next palette colour.
  std::map<std::string, std::int64_t> classId;
  {
    const std::int64_t existing = db.queryInt("SELECT COUNT(*) FROM classes");
    int colour = static_cast<int>(existing);
    for (const auto& [name, count] : r.perClass) {
      (void)count;
      const std::int64_t id = db.queryInt("SELECT id FROM classes WHERE name = ?", name);
      if (id) {
        classId[name] = id;
        r.reusedClasses.push_back(name);
        continue;
      }
      auto& s = db.prepare("INSERT INTO classes(name, color) VALUES (?, ?)");
      s.bind(1, name).bind(2, kPalette[colour++ % 12]).run();
      classId[name] = db.lastInsertId();
      r.newClasses.push_back(name);
    }
  }
  // The new current clustering: the previous current one carried over, plus a cluster per class.
  const std::int64_t previous = db.queryInt("SELECT id FROM clusterings WHERE is_current = 1 ORDER BY id DESC LIMIT 1");
  {
    Json params = Json::object().set("method", "labelled import").set("import", o.toJson()).set("source_id", r.sourceId);
    if (previous) params.set("carried_over_from", previous);
    auto& s = db.prepare(
        "INSERT INTO clusterings(model_id, params, dendrogram, is_current) VALUES ((SELECT model_id FROM clusterings "
        "WHERE id = ?), ?, NULL, 1)");
    s.bind(1, previous).bind(2, params.dump()).run();
    r.clusteringId = db.lastInsertId();
    db.prepare("UPDATE clusterings SET is_current = 0 WHERE id != ?").bind(1, r.clusteringId).run();
  }
  std::int64_t maxLabel = -1;
  if (previous) {
    std::vector<std::pair<std::int64_t, std::int64_t>> mapping;  // old cluster -> new cluster
    auto& q = db.prepare("SELECT id FROM clusters WHERE clustering_id = ? ORDER BY id");
    q.bind(1, previous);
    std::vector<std::int64_t> old;
    while (q.step()) old.push_back(q.int64(0));
    q.reset();
    auto& copy = db.prepare(
        "INSERT INTO clusters(clustering_id, name, class_id, reviewed, junk, label) SELECT ?, name, class_id, reviewed, "
        "junk, label FROM clusters WHERE id = ?");
    for (auto id : old) {
      copy.bind(1, r.clusteringId).bind(2, id).run();
      mapping.emplace_back(id, db.lastInsertId());
    }
    auto& mem = db.prepare(
        "INSERT INTO cluster_members(clustering_id, sequence_id, cluster_id) SELECT ?, sequence_id, ? FROM "
        "cluster_members WHERE clustering_id = ? AND cluster_id = ?");
    for (const auto& [from, to] : mapping) mem.bind(1, r.clusteringId).bind(2, to).bind(3, previous).bind(4, from).run();
    std::map<std::int64_t, std::int64_t> to;
    for (const auto& m : mapping) to[m.first] = m.second;
    auto& ql = db.prepare("SELECT a, b, kind FROM cluster_links WHERE clustering_id = ?");
    ql.bind(1, previous);
    std::vector<std::tuple<std::int64_t, std::int64_t, std::string>> kept;
    while (ql.step()) kept.emplace_back(ql.int64(0), ql.int64(1), ql.text(2));
    ql.reset();
    auto& il = db.prepare("INSERT OR IGNORE INTO cluster_links(clustering_id, a, b, kind) VALUES (?, ?, ?, ?)");
    for (const auto& [a, b, kind] : kept) {
      if (!to.count(a) || !to.count(b)) continue;
      const std::int64_t x = std::min(to[a], to[b]), y = std::max(to[a], to[b]);
      il.bind(1, r.clusteringId).bind(2, x).bind(3, y).bind(4, kind).run();
    }
    r.keptClusters = static_cast<std::int64_t>(mapping.size());
    maxLabel = db.queryInt("SELECT COALESCE(MAX(label), -1) FROM clusters WHERE clustering_id = ?", r.clusteringId);
  }
  std::map<std::string, std::int64_t> clusterOf;
  {
    auto& s = db.prepare("INSERT INTO clusters(clustering_id, name, class_id, reviewed, label) VALUES (?, ?, ?, 1, ?)");
    for (const auto& [name, id] : classId) {
      s.bind(1, r.clusteringId).bind(2, name).bind(3, id).bind(4, ++maxLabel).run();
      clusterOf[name] = db.lastInsertId();
    }
  }
  {
    auto& seq = db.prepare("INSERT INTO sequences(source_id, kind, first_frame, last_frame, length) VALUES (?, 'tracked', ?, ?, 1)");
    auto& patch = db.prepare(
        "INSERT INTO patches(sequence_id, ord, frame_index, x, y, w, h, encoding, image) VALUES (?, 0, ?, ?, ?, ?, ?, ?, ?)");
    auto& member = db.prepare("INSERT INTO cluster_members(clustering_id, sequence_id, cluster_id) VALUES (?, ?, ?)");
    for (const auto& it : items) {
      seq.bind(1, r.sourceId).bind(2, it.frame).bind(3, it.frame).run();
      const std::int64_t sid = db.lastInsertId();
      patch.bind(1, sid).bind(2, it.frame).bind(3, it.box.x).bind(4, it.box.y).bind(5, it.box.width).bind(6, it.box.height);
      patch.bind(7, o.encoding).bindBlob(8, it.bytes.data(), it.bytes.size()).run();
      member.bind(1, r.clusteringId).bind(2, sid).bind(3, clusterOf.at(it.label)).run();
    }
  }
  tx.commit();
  r.patches = static_cast<std::int64_t>(items.size());
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace reef
