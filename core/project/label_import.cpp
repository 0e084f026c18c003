#include "core/embed/image_input.h"
#include "core/project/label_import.h"

#include <sys/stat.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <set>
#include <tuple>

#include "core/eval/classify.h"
#include "core/project/frames.h"
#include "core/project/import.h"
#include "core/project/interchange.h"
#include "core/project/project.h"
#include "core/store/database.h"
#include "core/util/csv.h"
#include "core/util/error.h"
#include "core/util/fileio.h"
#include "core/util/job.h"
#include "core/video/frame_source.h"

namespace reef {

namespace {

const char* kPalette[] = {"#e6194b", "#3cb44b", "#ffe119", "#4363d8", "#f58231", "#911eb4",
                          "#46f0f0", "#f032e6", "#bcf60c", "#fabebe", "#008080", "#e6beff"};

// One labelled patch, ready to store.
struct Patch {
  std::int64_t frame = 0;  // the group (ImageFolder), the image's place (CoralNet), the frame (tracks)
  cv::Rect box;            // in the source image
  std::vector<unsigned char> bytes;
};
// One labelled sequence: a single patch (ImageFolder, CoralNet) or a track's boxes in frame order.
struct Item {
  std::string label;
  std::vector<Patch> patches;
};

Item onePatch(std::string label, std::int64_t frame, cv::Rect box, std::vector<unsigned char> bytes) {
  Item it;
  it.label = std::move(label);
  it.patches.push_back(Patch{frame, box, std::move(bytes)});
  return it;
}

std::vector<unsigned char> encodePatch(const cv::Mat& bgr, const std::string& encoding, const std::string& what) {
  std::vector<unsigned char> out;
  const bool ok = encoding == "png" ? cv::imencode(".png", bgr, out)
                                    : cv::imencode(".jpg", bgr, out, {cv::IMWRITE_JPEG_QUALITY, 95});
  REEF_CHECK(ok && !out.empty(), what, ": cannot encode the patch as ", encoding);
  return out;
}

cv::Mat readImage(const std::string& path, const std::string& what) {
  try {
    return readImageFile(path);
  } catch (const Error& e) {
    REEF_FAIL(what, ": ", e.what());
  }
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
    items.push_back(onePatch(set.classes[static_cast<std::size_t>(set.labels[i])], set.groups[i],
                             cv::Rect(0, 0, img.cols, img.rows), encodePatch(img, o.encoding, path)));
  }
  *groups = static_cast<std::int64_t>(set.groupNames.size());
  return items;
}

std::vector<Item> readCoralNetItems(const LabelImportOptions& o, JobContext& ctx, LabelImportReport& r) {
  const std::string& csv = o.coralnet;
  REEF_CHECK(pathExists(csv), csv, ": no such file");
  auto records = csvRecords(readFile(csv), csv);
  REEF_CHECK(!records.empty(), csv, ": empty; expected CoralNet's header Name,Row,Column,Label and one row per point");
  const auto col = findColumns(records[0].second, {"name", "row", "column", "label", "label code"});
  const int cName = col[0], cRow = col[1], cCol = col[2], cLabel = col[3] >= 0 ? col[3] : col[4];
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
    std::int64_t row, col;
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
    REEF_CHECK(parseWholeNumber(f[static_cast<std::size_t>(cRow)], &p.row), csv, ":", line, ": Row '",
               f[static_cast<std::size_t>(cRow)], "' is not a whole number of pixels");
    REEF_CHECK(parseWholeNumber(f[static_cast<std::size_t>(cCol)], &p.col), csv, ":", line, ": Column '",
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
    const std::int64_t row = std::min<std::int64_t>(p.row, img.rows - 1), col = std::min<std::int64_t>(p.col, img.cols - 1);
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
    groups.insert(frameOf[p.name]);
    items.push_back(onePatch(p.label, frameOf[p.name], box, encodePatch(patch.clone(), o.encoding, csv + ":" + std::to_string(p.line))));
  }
  r.groups = static_cast<std::int64_t>(groups.size());
  r.frames = static_cast<std::int64_t>(listing.size());
  if (items.empty())
    throw OptionError::relation({csv + ": every one of the " + std::to_string(points.size()) + " points is closer than " +
                                     std::to_string(half) + " pixels to its image's border; use ",
                                 "border", " pad or a smaller ", "patch_size", ""});
  return items;
}


// The media a VIAME or BIIGLE file's tracks are on: its size, frame rate and frame count, and, for
// an image folder, its listing.
struct Media {
  bool video = false;
  std::string path;
  std::vector<std::string> images;  // image folder: natural order (frame index = place)
  int width = 0, height = 0;
  double fps = 0;
  std::int64_t frames = 0;
};

Media openMedia(const std::string& path) {
  Media m;
  m.path = path;
  if (!pathExists(path)) throw OptionError::relation({path + ": no such video or image folder (", "media", ")"});
  struct stat st {};
  m.video = ::stat(path.c_str(), &st) == 0 && !S_ISDIR(st.st_mode);
  if (m.video) {
    cv::VideoCapture cap;
    REEF_CHECK(openVideoFile(cap, path), path, ": cannot open the video");
    m.width = static_cast<int>(cap.get(cv::CAP_PROP_FRAME_WIDTH));
    m.height = static_cast<int>(cap.get(cv::CAP_PROP_FRAME_HEIGHT));
    m.fps = cap.get(cv::CAP_PROP_FPS);
    m.frames = static_cast<std::int64_t>(cap.get(cv::CAP_PROP_FRAME_COUNT));
  } else {
    m.images = listImageNames(path);
    m.frames = static_cast<std::int64_t>(m.images.size());
  }
  return m;
}

std::string baseName(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

// The boxes of a VIAME or BIIGLE file, cut from the frames of `media`.
std::vector<Item> readTrackItems(const LabelImportOptions& o, const Media& media, JobContext& ctx, LabelImportReport& r) {
  const bool viame = !o.viame.empty();
  const std::string& file = viame ? o.viame : o.biigle;
  REEF_CHECK(pathExists(file), file, ": no such file");
  InterchangeFile parsed = viame ? parseViameCsv(readFile(file), file) : parseBiigleCsv(readFile(file), file);
  r.rowsRead = parsed.rows;
  r.unlabelledTracks = parsed.unlabelledTracks;
  r.skippedShapes = parsed.skippedShapes;
  r.extraLabels = parsed.extraLabels;
  REEF_CHECK(parsed.rows > 0, file, ": no labels at all (no data rows)");
  if (!viame) {
    REEF_CHECK(parsed.video == media.video, file, ": a BIIGLE ", parsed.video ? "video" : "image",
               " report needs as its media ", parsed.video ? "the annotated video file" : "the folder of its images");
  }
  REEF_CHECK(media.video || !media.images.empty(), media.path, ": the folder holds no images");
  std::map<std::string, std::int64_t> frameOf;
  for (std::size_t i = 0; i < media.images.size(); ++i) frameOf[media.images[i]] = static_cast<std::int64_t>(i);
  const std::string mediaName = baseName(media.path);
  double fps = media.fps > 0 ? media.fps : parsed.fps;
  // Where each box is: (frame, item, patch), sorted by frame so every frame is decoded once.
  struct Cut {
    std::int64_t frame;
    std::size_t item, patch;
    int line;
  };
  std::vector<Item> items;
  std::vector<Cut> cuts;
  for (auto& t : parsed.tracks) {
    if (!viame && parsed.video && t.boxes.front().image != mediaName) {
      ++r.otherMedia;
      continue;
    }
    Item it;
    it.label = t.label;
    for (const auto& b : t.boxes) {
      const std::string at = file + ":" + std::to_string(b.line);
      std::int64_t frame = b.frame;
      if (!media.video) {
        if (!b.image.empty()) {
          auto f = frameOf.find(b.image);
          REEF_CHECK(f != frameOf.end(), at, ": image '", b.image, "' is not in ", media.path);
          frame = f->second;
        }
        REEF_CHECK(frame >= 0 && frame < media.frames, at, ": frame ", frame, " is not an image of ", media.path, " (",
                   media.frames, " images)");
      } else if (b.seconds >= 0) {
        REEF_CHECK(fps > 0, media.path, ": the video reports no frame rate, so BIIGLE's times cannot be placed");
        frame = static_cast<std::int64_t>(std::llround(b.seconds * fps));
      }
      REEF_CHECK(!media.video || media.frames <= 0 || frame < media.frames, at, ": frame ", frame, " is past the end of ",
                 media.path, " (", media.frames, " frames)");
      cuts.push_back(Cut{frame, items.size(), it.patches.size(), b.line});
      it.patches.push_back(Patch{frame, b.box, {}});
    }
    items.push_back(std::move(it));
  }
  REEF_CHECK(!items.empty(), file, ": no labelled track on ", media.path,
             r.otherMedia ? " (every annotation is on another video; the media must be the video the report names)" : "");
  std::stable_sort(cuts.begin(), cuts.end(), [](const Cut& a, const Cut& b) { return a.frame < b.frame; });
  cv::VideoCapture cap;
  std::int64_t at = 0;  // video: the next frame read() returns
  if (media.video) REEF_CHECK(openVideoFile(cap, media.path), media.path, ": cannot open the video");
  cv::Mat img;
  std::int64_t current = -1;
  for (std::size_t n = 0; n < cuts.size(); ++n) {
    const Cut& c = cuts[n];
    ctx.checkCancelled();
    if (n % 64 == 0) ctx.report(static_cast<std::int64_t>(n), static_cast<std::int64_t>(cuts.size()), "cutting the tracks' boxes");
    const std::string where = file + ":" + std::to_string(c.line);
    if (c.frame != current) {
      if (media.video) {
        for (; at < c.frame; ++at) REEF_CHECK(cap.grab(), where, ": ", media.path, " ends before frame ", c.frame);
        REEF_CHECK(cap.read(img) && !img.empty(), where, ": cannot decode frame ", c.frame, " of ", media.path);
        ++at;
      } else {
        img = readImage(media.path + "/" + media.images[static_cast<std::size_t>(c.frame)], where);
      }
      current = c.frame;
    }
    Patch& p = items[c.item].patches[c.patch];
    const cv::Rect inside = p.box & cv::Rect(0, 0, img.cols, img.rows);
    REEF_CHECK(inside.area() > 0, where, ": the box (", p.box.x, ", ", p.box.y, ", ", p.box.width, "x", p.box.height,
               ") is outside frame ", c.frame, " (", img.cols, "x", img.rows, ")");
    if (inside != p.box) ++r.clipped;
    p.box = inside;
    p.bytes = encodePatch(img(inside).clone(), o.encoding, where);
  }
  for (auto& it : items)
    std::stable_sort(it.patches.begin(), it.patches.end(), [](const Patch& a, const Patch& b) { return a.frame < b.frame; });
  std::set<std::int64_t> frames;
  for (const auto& c : cuts) frames.insert(c.frame);
  r.groups = static_cast<std::int64_t>(frames.size());
  r.frames = media.frames;
  r.tracks = static_cast<std::int64_t>(items.size());
  return items;
}

}  // namespace

const OptionTable<LabelImportOptions>& LabelImportOptions::table() {
  using O = LabelImportOptions;
  const auto folder = [](const O& o) { return !o.imageFolder.empty(); };
  const auto coral = [](const O& o) { return o.imageFolder.empty() && !o.coralnet.empty(); };
  const auto tracks = [](const O& o) { return o.imageFolder.empty() && o.coralnet.empty() && (!o.viame.empty() || !o.biigle.empty()); };
  static const OptionTable<O> t =
      OptionTable<O>()
          .text("encoding", &O::encoding, "stored patch encoding: jpg (quality 95) or png", {"jpg", "png"})
          .metavar("E")
          .text("imagefolder", &O::imageFolder, "an ImageFolder of labelled patches: DIR/<class>/<image>")
          .metavar("DIR")
          .storedIf(folder)
          .text("group_by", &O::groupBy,
                "the group of each image of the ImageFolder, searched in its path (capture group 1 or the whole "
                "match), as eval classify's")
          .metavar("REGEX")
          .storedIf(folder)
          .text("viame", &O::viame, "a VIAME CSV of tracks (as DIVE exports them)")
          .metavar("CSV")
          .storedIf([](const O& o) { return !o.viame.empty(); })
          .text("biigle", &O::biigle, "a BIIGLE video or image annotation CSV report")
          .metavar("CSV")
          .storedIf([](const O& o) { return o.viame.empty() && !o.biigle.empty(); })
          .text("media", &O::media, "the video file or image folder the VIAME or BIIGLE annotations are on")
          .metavar("PATH")
          .storedIf(tracks)
          .text("coralnet", &O::coralnet, "a CoralNet annotation export (Name, Row, Column, Label)")
          .metavar("CSV")
          .storedIf(coral)
          .text("images", &O::images, "the folder of the images the CoralNet CSV names")
          .metavar("DIR")
          .storedIf(coral)
          .integer("patch_size", &O::patchSize, "CoralNet: patch side in pixels, centred on each point", 32, 1024)
          .storedIf(coral)
          .text("border", &O::border, "CoralNet: a point closer than half a patch to the border: skip or pad (reflect)",
                {"skip", "pad"})
          .metavar("B")
          .storedIf(coral)
          .exactlyOne({"imagefolder", "coralnet", "viame", "biigle"})
          .needs("coralnet", "images", "the folder of the annotated images")
          .needs("viame", "media", "the video file or image folder the annotations are on")
          .needs("biigle", "media", "the video file or image folder the annotations are on")
          .onlyWith("group_by", {"imagefolder"}, "CoralNet points are grouped by image")
          .onlyWith("images", {"coralnet"})
          .onlyWith("media", {"viame", "biigle"});
  return t;
}

void LabelImportOptions::check() const { table().check(*this); }

std::string LabelImportOptions::kind() const {
  if (!imageFolder.empty()) return "imagefolder";
  if (!coralnet.empty()) return "coralnet";
  if (!viame.empty()) return "viame";
  if (!biigle.empty()) return "biigle";
  return "";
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
      .set("tracks", tracks)
      .set("clipped", clipped)
      .set("unlabelled_tracks", unlabelledTracks)
      .set("skipped_shapes", skippedShapes)
      .set("extra_labels", extraLabels)
      .set("other_media", otherMedia)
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
  const bool folder = !o.imageFolder.empty(), coral = !o.coralnet.empty();
  r.kind = o.kind();
  const std::string& input = folder ? o.imageFolder : coral ? o.coralnet : !o.viame.empty() ? o.viame : o.biigle;
  REEF_CHECK(pathExists(input), input, folder ? ": no such folder" : ": no such file");
  Media media;  // VIAME / BIIGLE: the video or image folder
  if (folder) r.sourcePath = canonicalSourcePath(o.imageFolder) + "#imagefolder";
  else if (coral) r.sourcePath = canonicalSourcePath(o.images) + "#coralnet:" + canonicalSourcePath(o.coralnet);
  else r.sourcePath = canonicalSourcePath(o.media) + "#" + r.kind + ":" + canonicalSourcePath(input);
  REEF_CHECK(db.queryInt("SELECT COUNT(*) FROM sources WHERE path = ?", r.sourcePath) == 0, r.sourcePath,
             ": imported into this project already");
  if (folder) {
    items = readImageFolderItems(o, ctx, &r.groups);
    r.rowsRead = static_cast<std::int64_t>(items.size());
  } else if (coral) {
    items = readCoralNetItems(o, ctx, r);
  } else {
    media = openMedia(o.media);
    items = readTrackItems(o, media, ctx, r);
  }
  REEF_CHECK(!items.empty(), input, ": no labelled patch to import");
  for (const auto& it : items) r.perClass[it.label] += static_cast<std::int64_t>(it.patches.size());
  ctx.checkCancelled();
  std::size_t patchCount = 0;
  for (const auto& it : items) patchCount += it.patches.size();
  ctx.report(0, 0, "storing " + std::to_string(patchCount) + " labelled patches" +
                       (patchCount != items.size() ? " of " + std::to_string(items.size()) + " tracks" : std::string()));

  int width = media.width, height = media.height;
  for (const auto& it : items)
    for (const auto& p : it.patches) {
      width = std::max(width, p.box.x + p.box.width);
      height = std::max(height, p.box.y + p.box.height);
    }
  Transaction tx(db);
  {
    auto& s = db.prepare(
        "INSERT INTO sources(path, kind, width, height, fps, frame_count, frames_read, frames_sampled, params) VALUES "
        "(?, ?, ?, ?, ?, ?, ?, ?, ?)");
    // CoralNet: the frames are the folder's images (frame index = place in its listing); an
    // ImageFolder import: its groups; VIAME / BIIGLE: the media's frames.
    const std::int64_t frames = r.frames > 0 ? r.frames : r.groups;
    s.bind(1, r.sourcePath).bind(2, media.video ? "video" : "image_folder").bind(3, width).bind(4, height);
    s.bind(5, media.fps > 0 ? media.fps : 0.0).bind(6, frames).bind(7, frames).bind(8, frames);
    s.bind(9, o.toJson().set("import", r.kind).dump()).run();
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
    auto& seq = db.prepare("INSERT INTO sequences(source_id, kind, first_frame, last_frame, length) VALUES (?, 'tracked', ?, ?, ?)");
    auto& patch = db.prepare(
        "INSERT INTO patches(sequence_id, ord, frame_index, x, y, w, h, encoding, image) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)");
    auto& member = db.prepare("INSERT INTO cluster_members(clustering_id, sequence_id, cluster_id) VALUES (?, ?, ?)");
    for (const auto& it : items) {
      const auto n = static_cast<std::int64_t>(it.patches.size());
      seq.bind(1, r.sourceId).bind(2, it.patches.front().frame).bind(3, it.patches.back().frame).bind(4, n).run();
      const std::int64_t sid = db.lastInsertId();
      for (std::int64_t k = 0; k < n; ++k) {
        const Patch& p = it.patches[static_cast<std::size_t>(k)];
        patch.bind(1, sid).bind(2, k).bind(3, p.frame).bind(4, p.box.x).bind(5, p.box.y).bind(6, p.box.width);
        patch.bind(7, p.box.height).bind(8, o.encoding).bindBlob(9, p.bytes.data(), p.bytes.size()).run();
      }
      member.bind(1, r.clusteringId).bind(2, sid).bind(3, clusterOf.at(it.label)).run();
    }
  }
  tx.commit();
  r.patches = static_cast<std::int64_t>(patchCount);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace reef
