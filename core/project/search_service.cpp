#include "core/embed/image_input.h"
#include "core/project/search_service.h"

#include <opencv2/imgcodecs.hpp>
#include <sqlite3.h>

#include <algorithm>
#include <cmath>
#include <ctime>
#include <functional>

#include "core/embed/classic.h"
#include "core/embed/model_blob.h"
#include "core/project/frames.h"
#include "core/project/model_service.h"
#include "core/project/project.h"
#include "core/store/database.h"
#include "core/util/error.h"
#include "core/util/job.h"
#include "core/video/frame_source.h"

namespace reef {

namespace {

constexpr const char* kExemplarColumns =
    "id, search, origin, patch_id, source_id, file_path, frame_index, x, y, w, h, class_id, rank, weight, negative, "
    "label";

Exemplar readExemplarRow(Statement& q) {
  Exemplar e;
  e.id = q.int64(0);
  e.search = q.text(1);
  e.origin = parseExemplarOrigin(q.text(2));
  e.patchId = q.isNull(3) ? 0 : q.int64(3);
  e.sourceId = q.isNull(4) ? 0 : q.int64(4);
  e.filePath = q.isNull(5) ? "" : q.text(5);
  e.frameIndex = q.isNull(6) ? 0 : q.int64(6);
  if (!q.isNull(7))
    e.box = cv::Rect(static_cast<int>(q.int64(7)), static_cast<int>(q.int64(8)), static_cast<int>(q.int64(9)),
                     static_cast<int>(q.int64(10)));
  e.classId = q.isNull(11) ? 0 : q.int64(11);
  e.rank = static_cast<int>(q.int64(12));
  e.weight = q.real(13);
  e.negative = q.int64(14) != 0;
  e.label = q.text(15);
  return e;
}

void checkSearchName(const std::string& search) {
  REEF_CHECK(!search.empty(), "a search needs a name");
  REEF_CHECK(search.size() <= 200, "search name too long (", search.size(), " characters, at most 200)");
}

void checkAdd(const ExemplarAdd& add) {
  REEF_CHECK(std::isfinite(add.weight) && add.weight > 0, "exemplar weight must be > 0 (got ", add.weight, ")");
  REEF_CHECK(add.rank >= 0, "exemplar rank must be >= 1 (or 0 to append), got ", add.rank);
}

// Ranks of a search made dense (1..n, in rank order, ties by id); returns n. Inside a transaction.
int compactRanks(Database& db, const std::string& search) {
  std::vector<std::int64_t> ids;
  auto& q = db.prepare("SELECT id FROM exemplars WHERE search = ? ORDER BY rank, id");
  q.bind(1, search);
  while (q.step()) ids.push_back(q.int64(0));
  q.reset();
  auto& u = db.prepare("UPDATE exemplars SET rank = ? WHERE id = ? AND rank != ?");
  for (std::size_t i = 0; i < ids.size(); ++i) {
    u.bind(1, static_cast<std::int64_t>(i + 1)).bind(2, ids[i]).bind(3, static_cast<std::int64_t>(i + 1));
    u.run();
  }
  return static_cast<int>(ids.size());
}

// Makes room at `rank` (0 = end) and returns the rank to use. Inside a transaction.
int openRank(Database& db, const std::string& search, int rank, int count) {
  const int n = compactRanks(db, search);
  if (rank == 0) return n + 1;
  REEF_CHECK(rank >= 1 && rank <= n + 1, "exemplar rank ", rank, " is outside 1..", n + 1, " of search '", search, "'");
  auto& u = db.prepare("UPDATE exemplars SET rank = rank + ? WHERE search = ? AND rank >= ?");
  u.bind(1, static_cast<std::int64_t>(count)).bind(2, search).bind(3, static_cast<std::int64_t>(rank));
  u.run();
  return rank;
}

struct NewRow {
  ExemplarOrigin origin = ExemplarOrigin::Patch;
  std::int64_t patchId = 0, sourceId = 0, frameIndex = 0;
  std::string filePath;
  cv::Rect box;
  std::vector<unsigned char> png;  // box exemplars: the crop
};

std::int64_t insertRow(Database& db, const std::string& search, const NewRow& r, int rank, const ExemplarAdd& add) {
  auto& ins = db.prepare(
      "INSERT INTO exemplars(search, origin, patch_id, source_id, file_path, frame_index, x, y, w, h, class_id, rank, "
      "weight, negative, label, encoding, image) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  ins.bind(1, search).bind(2, exemplarOriginName(r.origin));
  if (r.patchId) ins.bind(3, r.patchId); else ins.bindNull(3);
  if (r.sourceId) ins.bind(4, r.sourceId); else ins.bindNull(4);
  if (!r.filePath.empty()) ins.bind(5, r.filePath); else ins.bindNull(5);
  ins.bind(6, r.frameIndex).bind(7, r.box.x).bind(8, r.box.y).bind(9, r.box.width).bind(10, r.box.height);
  if (add.classId) ins.bind(11, add.classId); else ins.bindNull(11);
  ins.bind(12, rank).bind(13, add.weight).bind(14, add.negative ? 1 : 0).bind(15, add.label);
  if (r.png.empty()) {
    ins.bindNull(16).bindNull(17);
  } else {
    ins.bind(16, "png").bindBlob(17, r.png.data(), r.png.size());
  }
  ins.run();
  return db.lastInsertId();
}

std::vector<std::int64_t> insertRows(Project& project, const std::string& search, const std::vector<NewRow>& rows,
                                     const ExemplarAdd& add) {
  checkSearchName(search);
  checkAdd(add);
  Database& db = project.db();
  Transaction tx(db);
  if (add.classId)
    REEF_CHECK(db.queryInt("SELECT count(*) FROM classes WHERE id = ?", add.classId) == 1, "no class ", add.classId,
               " in the project");
  int rank = openRank(db, search, add.rank, static_cast<int>(rows.size()));
  std::vector<std::int64_t> ids;
  for (const auto& r : rows) ids.push_back(insertRow(db, search, r, rank++, add));
  tx.commit();
  return ids;
}

cv::Mat decodeImageBlob(const std::vector<unsigned char>& blob, const std::string& what) {
  cv::Mat img = decodeImage(blob.data(), blob.size());
  REEF_CHECK(!img.empty(), what, ": the stored image cannot be decoded");
  return img;
}

cv::Mat patchImage(Database& db, std::int64_t patchId) {
  auto& q = db.prepare("SELECT image FROM patches WHERE id = ?");
  q.bind(1, patchId);
  REEF_CHECK(q.step(), "no patch ", patchId, " in the project");
  auto blob = q.blob(0);
  q.reset();
  return decodeImageBlob(blob, "patch " + std::to_string(patchId));
}

NewRow patchRow(Project& project, std::int64_t patchId) {
  const PatchLocation loc = locatePatch(project, patchId);
  const cv::Mat img = patchImage(project.db(), patchId);
  REEF_CHECK(img.cols >= kMinExemplarSide && img.rows >= kMinExemplarSide, "patch ", patchId, " is ", img.cols, "x",
             img.rows, ", smaller than one descriptor cell (32x32 pixels)");
  NewRow r;
  r.origin = ExemplarOrigin::Patch;
  r.patchId = patchId;
  r.sourceId = loc.sourceId;
  r.frameIndex = loc.frameIndex;
  r.box = loc.box;
  return r;
}

std::vector<unsigned char> encodePng(const cv::Mat& img) {
  std::vector<unsigned char> png;
  REEF_CHECK(cv::imencode(".png", img, png), "cannot encode the exemplar crop as PNG");
  return png;
}

bool isVideoPath(const std::string& path) {
  const auto slash = path.find_last_of('/');
  return !isImageFileName(slash == std::string::npos ? path : path.substr(slash + 1));
}

Exemplar exemplarById(Database& db, std::int64_t id) {
  auto& q = db.prepare(std::string("SELECT ") + kExemplarColumns + " FROM exemplars WHERE id = ?");
  q.bind(1, id);
  REEF_CHECK(q.step(), "no exemplar ", id, " in the project");
  Exemplar e = readExemplarRow(q);
  q.reset();
  return e;
}

void setColumn(Project& project, std::int64_t id, const std::string& sql, const std::function<void(Statement&)>& bind) {
  Database& db = project.db();
  Transaction tx(db);
  exemplarById(db, id);  // reef::Error when absent
  auto& u = db.prepare(sql);
  bind(u);
  u.run();
  tx.commit();
}

}  // namespace

std::vector<std::string> listSearches(Project& project) {
  std::vector<std::string> names;
  auto& q = project.db().prepare("SELECT name FROM searches UNION SELECT DISTINCT search FROM exemplars");
  while (q.step()) names.push_back(q.text(0));
  q.reset();
  if (std::find(names.begin(), names.end(), "default") == names.end()) names.push_back("default");
  std::sort(names.begin(), names.end(), [](const std::string& a, const std::string& b) {
    if ((a == "default") != (b == "default")) return a == "default";
    return a < b;
  });
  return names;
}

SearchSettings searchSettings(Project& project, const std::string& search) {
  SearchSettings s;
  s.name = search;
  auto& q = project.db().prepare(
      "SELECT rank_rule, negative_gain, fit, size, exemplar_size, model, hold_seconds, params FROM searches WHERE name = ?");
  q.bind(1, search);
  if (q.step()) {
    s.rankRule = q.text(0);
    s.negativeGain = q.real(1);
    s.fit = parseFitMode(q.text(2));
    s.size = static_cast<int>(q.int64(3));
    s.exemplarSize = static_cast<int>(q.int64(4));
    s.model = q.text(5);
    s.holdSeconds = q.real(6);
    // Centring lives in params; a search saved before it existed keeps the raw cosine.
    s.centre = Centre::None;
    const Json params = Json::parse(q.isNull(7) ? std::string("{}") : q.text(7), "searches.params");
    if (const Json* c = params.isObject() ? params.find("centre") : nullptr) s.centre = parseCentre(c->asString("searches.params centre"));
  }
  q.reset();
  return s;
}

void setSearchSettings(Project& project, const SearchSettings& s) {
  checkSearchName(s.name);
  s.check();
  Database& db = project.db();
  Transaction tx(db);
  if (!s.model.empty() && s.model != searchSettings(project, s.name).model) {
    // A new model must be one the search can describe with, so a typo is refused here and not at the
    // next heatmap or pack.
    const SearchModel m = searchModelNamed(project, s.model);
    REEF_CHECK(describableBackend(m.backend), "model '", m.name, "' (", m.backend,
               ") holds stored embeddings only; a search needs a classic or resnet18 model");
  }
  auto& u = db.prepare(
      "INSERT INTO searches(name, rank_rule, negative_gain, fit, size, exemplar_size, model, hold_seconds, params) "
      "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?) ON CONFLICT(name) DO UPDATE SET rank_rule = excluded.rank_rule, "
      "negative_gain = excluded.negative_gain, fit = excluded.fit, size = excluded.size, "
      "exemplar_size = excluded.exemplar_size, model = excluded.model, hold_seconds = excluded.hold_seconds, "
      "params = excluded.params");
  u.bind(1, s.name).bind(2, s.rankRule).bind(3, s.negativeGain).bind(4, fitModeName(s.fit)).bind(5, s.size);
  u.bind(6, s.exemplarSize).bind(7, s.model).bind(8, s.holdSeconds).bind(9, s.toJson().dump());
  u.run();
  tx.commit();
}

void deleteSearch(Project& project, const std::string& search) {
  Database& db = project.db();
  Transaction tx(db);
  const auto rows = db.queryInt("SELECT count(*) FROM searches WHERE name = ?", search) +
                    db.queryInt("SELECT count(*) FROM exemplars WHERE search = ?", search);
  REEF_CHECK(rows > 0, "no search '", search, "' in the project");
  auto& d1 = db.prepare("DELETE FROM exemplars WHERE search = ?");
  d1.bind(1, search);
  d1.run();
  auto& d2 = db.prepare("DELETE FROM searches WHERE name = ?");
  d2.bind(1, search);
  d2.run();
  tx.commit();
}

std::int64_t addPatchExemplar(Project& project, const std::string& search, std::int64_t patchId,
                              const ExemplarAdd& add) {
  return insertRows(project, search, {patchRow(project, patchId)}, add).front();
}

std::vector<std::int64_t> addSequenceExemplars(Project& project, const std::string& search, std::int64_t sequenceId,
                                               bool all, const ExemplarAdd& add) {
  std::vector<std::int64_t> patches;
  auto& q = project.db().prepare("SELECT id FROM patches WHERE sequence_id = ? ORDER BY ord");
  q.bind(1, sequenceId);
  while (q.step()) patches.push_back(q.int64(0));
  q.reset();
  REEF_CHECK(!patches.empty(), "no sequence ", sequenceId, " (or it has no patches) in the project");
  std::vector<NewRow> rows;
  if (all) {
    for (auto p : patches) rows.push_back(patchRow(project, p));
  } else {
    rows.push_back(patchRow(project, patches[patches.size() / 2]));
  }
  return insertRows(project, search, rows, add);
}

std::int64_t addSourceBoxExemplar(Project& project, const std::string& search, std::int64_t sourceId,
                                  std::int64_t frameIndex, const cv::Rect& box, const ExemplarAdd& add) {
  auto& q = project.db().prepare("SELECT path, kind FROM sources WHERE id = ?");
  q.bind(1, sourceId);
  REEF_CHECK(q.step(), "no source ", sourceId, " in the project");
  const std::string path = q.text(0), kind = q.text(1);
  q.reset();
  const SearchSettings s = searchSettings(project, search);
  // Decoding happens before the write transaction (no lock held while reading video).
  const cv::Mat frame = readSourceFrame(path, kind, frameIndex);
  NewRow r;
  r.origin = ExemplarOrigin::SourceFrame;
  r.sourceId = sourceId;
  r.frameIndex = frameIndex;
  r.box = normaliseExemplarBox(box, frame.size());
  r.png = encodePng(exemplarImage(frame, r.box, s.exemplarSize));
  return insertRows(project, search, {r}, add).front();
}

std::int64_t addFileBoxExemplar(Project& project, const std::string& search, const std::string& path,
                                std::int64_t frameIndex, const cv::Rect& box, const ExemplarAdd& add) {
  const SearchSettings s = searchSettings(project, search);
  cv::Mat frame;
  if (isVideoPath(path)) {
    frame = readSourceFrame(path, "video", frameIndex);
  } else {
    REEF_CHECK(frameIndex == 0, path, ": a still image has only frame 0 (got frame ", frameIndex, ")");
    frame = readImageFile(path);
  }
  NewRow r;
  r.origin = ExemplarOrigin::File;
  r.filePath = path;
  r.frameIndex = frameIndex;
  try {
    r.box = normaliseExemplarBox(box, frame.size());
  } catch (const Error& e) {
    REEF_FAIL(path, ": ", e.what());
  }
  r.png = encodePng(exemplarImage(frame, r.box, s.exemplarSize));
  return insertRows(project, search, {r}, add).front();
}

std::vector<Exemplar> listExemplars(Project& project, const std::string& search) {
  std::vector<Exemplar> out;
  auto& q = project.db().prepare(std::string("SELECT ") + kExemplarColumns +
                                 " FROM exemplars WHERE search = ? ORDER BY rank, id");
  q.bind(1, search);
  while (q.step()) out.push_back(readExemplarRow(q));
  q.reset();
  // Ranks as the user sees them: dense, even if a patch exemplar vanished with its patch.
  for (std::size_t i = 0; i < out.size(); ++i) out[i].rank = static_cast<int>(i + 1);
  return out;
}

Exemplar getExemplar(Project& project, std::int64_t id) { return exemplarById(project.db(), id); }

void moveExemplar(Project& project, std::int64_t id, int rank) {
  Database& db = project.db();
  Transaction tx(db);
  const Exemplar e = exemplarById(db, id);
  const int n = compactRanks(db, e.search);
  REEF_CHECK(rank >= 1 && rank <= n, "exemplar rank ", rank, " is outside 1..", n, " of search '", e.search, "'");
  std::vector<std::int64_t> ids;
  auto& q = db.prepare("SELECT id FROM exemplars WHERE search = ? AND id != ? ORDER BY rank, id");
  q.bind(1, e.search).bind(2, id);
  while (q.step()) ids.push_back(q.int64(0));
  q.reset();
  ids.insert(ids.begin() + (rank - 1), id);
  auto& u = db.prepare("UPDATE exemplars SET rank = ? WHERE id = ?");
  for (std::size_t i = 0; i < ids.size(); ++i) {
    u.bind(1, static_cast<std::int64_t>(i + 1)).bind(2, ids[i]);
    u.run();
  }
  tx.commit();
}

void reorderExemplars(Project& project, const std::string& search, const std::vector<std::int64_t>& ids) {
  Database& db = project.db();
  Transaction tx(db);
  std::vector<std::int64_t> have;
  auto& q = db.prepare("SELECT id FROM exemplars WHERE search = ? ORDER BY id");
  q.bind(1, search);
  while (q.step()) have.push_back(q.int64(0));
  q.reset();
  std::vector<std::int64_t> given = ids;
  std::sort(given.begin(), given.end());
  REEF_CHECK(given == have, "reorder of search '", search, "': the ids must be exactly its ", have.size(),
             " exemplars, each once (got ", ids.size(), ")");
  auto& u = db.prepare("UPDATE exemplars SET rank = ? WHERE id = ?");
  for (std::size_t i = 0; i < ids.size(); ++i) {
    u.bind(1, static_cast<std::int64_t>(i + 1)).bind(2, ids[i]);
    u.run();
  }
  tx.commit();
}

void setExemplarWeight(Project& project, std::int64_t id, double weight) {
  REEF_CHECK(std::isfinite(weight) && weight > 0, "exemplar weight must be > 0 (got ", weight, ")");
  setColumn(project, id, "UPDATE exemplars SET weight = ? WHERE id = ?",
            [&](Statement& u) { u.bind(1, weight).bind(2, id); });
}

void setExemplarNegative(Project& project, std::int64_t id, bool negative) {
  setColumn(project, id, "UPDATE exemplars SET negative = ? WHERE id = ?",
            [&](Statement& u) { u.bind(1, negative ? 1 : 0).bind(2, id); });
}

void setExemplarLabel(Project& project, std::int64_t id, const std::string& label) {
  setColumn(project, id, "UPDATE exemplars SET label = ? WHERE id = ?",
            [&](Statement& u) { u.bind(1, label).bind(2, id); });
}

void removeExemplar(Project& project, std::int64_t id) {
  Database& db = project.db();
  Transaction tx(db);
  const Exemplar e = exemplarById(db, id);
  auto& d = db.prepare("DELETE FROM exemplars WHERE id = ?");
  d.bind(1, id);
  d.run();
  compactRanks(db, e.search);
  tx.commit();
}

namespace {

// Every row of `table` where `column` = `key`, every column, by raw SQLite value (the C API: the
// Statement wrapper reads typed columns, this keeps each value's own type).
void snapshotRows(Database& db, const std::string& table, const std::string& column, const std::string& key,
                  const std::string& order, std::vector<std::string>* columns, std::vector<SearchSnapshot::Row>* rows) {
  columns->clear();
  rows->clear();
  const std::string sql = "SELECT * FROM " + table + " WHERE " + column + " = ? ORDER BY " + order;
  sqlite3_stmt* st = nullptr;
  int rc = sqlite3_prepare_v2(db.handle(), sql.c_str(), -1, &st, nullptr);
  struct Finalize {
    sqlite3_stmt* s;
    ~Finalize() { sqlite3_finalize(s); }
  } finalize{st};
  REEF_CHECK(rc == SQLITE_OK, db.path(), ": cannot read ", table, " (", sqlite3_errmsg(db.handle()), ")");
  sqlite3_bind_text(st, 1, key.data(), static_cast<int>(key.size()), SQLITE_TRANSIENT);
  const int n = sqlite3_column_count(st);
  for (int c = 0; c < n; ++c) columns->push_back(sqlite3_column_name(st, c));
  while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
    SearchSnapshot::Row row(static_cast<size_t>(n));
    for (int c = 0; c < n; ++c) {
      auto& v = row[static_cast<size_t>(c)];
      v.type = sqlite3_column_type(st, c);
      if (v.type == SQLITE_INTEGER) v.integer = sqlite3_column_int64(st, c);
      else if (v.type == SQLITE_FLOAT) v.real = sqlite3_column_double(st, c);
      else if (v.type == SQLITE_TEXT || v.type == SQLITE_BLOB) {
        const void* p = v.type == SQLITE_TEXT ? static_cast<const void*>(sqlite3_column_text(st, c)) : sqlite3_column_blob(st, c);
        const int size = sqlite3_column_bytes(st, c);
        if (p && size > 0) v.bytes.assign(static_cast<const char*>(p), static_cast<size_t>(size));
      }
    }
    rows->push_back(std::move(row));
  }
  REEF_CHECK(rc == SQLITE_DONE, db.path(), ": cannot read ", table, " (", sqlite3_errmsg(db.handle()), ")");
}

void insertRows(Database& db, const std::string& table, const std::vector<std::string>& columns,
                const std::vector<SearchSnapshot::Row>& rows) {
  if (rows.empty()) return;
  std::string names, marks;
  for (size_t c = 0; c < columns.size(); ++c) {
    std::string quoted = "\"";  // an identifier, quoted (the names come from the project file's own schema)
    for (char ch : columns[c]) quoted += ch == '"' ? std::string("\"\"") : std::string(1, ch);
    names += (c ? ", " : "") + quoted + "\"";
    marks += c ? ", ?" : "?";
  }
  auto& ins = db.prepare("INSERT INTO " + table + " (" + names + ") VALUES (" + marks + ")");
  for (const auto& row : rows) {
    REEF_CHECK(row.size() == columns.size(), "restore: a row of ", table, " with ", row.size(), " values");
    for (size_t c = 0; c < row.size(); ++c) {
      const int i = static_cast<int>(c) + 1;
      const auto& v = row[c];
      if (v.type == SQLITE_INTEGER) ins.bind(i, v.integer);
      else if (v.type == SQLITE_FLOAT) ins.bind(i, v.real);
      else if (v.type == SQLITE_TEXT) ins.bind(i, v.bytes);
      else if (v.type == SQLITE_BLOB) ins.bindBlob(i, v.bytes.data(), v.bytes.size());
      else ins.bindNull(i);
    }
    ins.run();
  }
}

}  // namespace

SearchSnapshot snapshotSearch(Project& project, const std::string& search) {
  Database& db = project.db();
  ReadTransaction tx(db);
  SearchSnapshot s;
  s.search = search;
  snapshotRows(db, "exemplars", "search", search, "id", &s.exemplarColumns, &s.exemplars);
  snapshotRows(db, "searches", "name", search, "name", &s.settingsColumns, &s.settings);
  return s;
}

void restoreSearch(Project& project, const SearchSnapshot& snapshot) {
  Database& db = project.db();
  Transaction tx(db);
  // The columns must be the ones this project has (a snapshot is taken and used in one session).
  SearchSnapshot now;
  snapshotRows(db, "exemplars", "search", snapshot.search, "id", &now.exemplarColumns, &now.exemplars);
  snapshotRows(db, "searches", "name", snapshot.search, "name", &now.settingsColumns, &now.settings);
  REEF_CHECK(now.exemplarColumns == snapshot.exemplarColumns && now.settingsColumns == snapshot.settingsColumns,
             db.path(), ": the exemplar tables changed shape; the edit cannot be undone");
  auto& de = db.prepare("DELETE FROM exemplars WHERE search = ?");
  de.bind(1, snapshot.search);
  de.run();
  auto& ds = db.prepare("DELETE FROM searches WHERE name = ?");
  ds.bind(1, snapshot.search);
  ds.run();
  insertRows(db, "searches", snapshot.settingsColumns, snapshot.settings);
  insertRows(db, "exemplars", snapshot.exemplarColumns, snapshot.exemplars);
  tx.commit();
}

cv::Mat loadExemplarImage(Project& project, const Exemplar& e) {
  const int size = searchSettings(project, e.search).exemplarSize;
  if (e.origin == ExemplarOrigin::Patch) return exemplarImage(patchImage(project.db(), e.patchId), size);
  auto& q = project.db().prepare("SELECT image FROM exemplars WHERE id = ?");
  q.bind(1, e.id);
  REEF_CHECK(q.step() && !q.isNull(0), "exemplar ", e.id, ": no stored image");
  auto blob = q.blob(0);
  q.reset();
  return exemplarImage(decodeImageBlob(blob, "exemplar " + std::to_string(e.id)), size);
}

SearchModel resolveSearchModel(Project& project, const std::string& search, const std::string& modelOverride) {
  return searchModelNamed(project, modelOverride.empty() ? searchSettings(project, search).model : modelOverride);
}

SearchModel searchModelNamed(Project& project, const std::string& name) {
  Database& db = project.db();
  SearchModel m;
  if (name.empty() &&
      db.queryInt("SELECT count(*) FROM clusterings WHERE is_current = 1 AND model_id IS NOT NULL") == 0) {
    // Nothing clustered yet (or only imported labels): the plain classic descriptors (no download,
    // no weights).
    m.name = kClassicVersion;
    m.backend = "classic";
    return m;
  }
  m.modelId = resolveModel(db, name);
  auto& q = db.prepare("SELECT name, backend FROM models WHERE id = ?");
  q.bind(1, m.modelId);
  REEF_CHECK(q.step(), "no model ", m.modelId, " in the project");
  m.name = q.text(0);
  m.backend = q.text(1);
  q.reset();
  return m;
}

std::unique_ptr<DescriptorBackend> openSearchBackend(Project& project, const SearchModel& model,
                                                     const BackendOptions& runtime, JobContext* ctx) {
  if (model.modelId != 0) return openModelBackend(project.db(), model.modelId, runtime);
  BackendOptions o = runtime;
  o.backend = "classic";
  o.weights.clear();
  return createBackend(o, ctx);
}

ModelBlob searchModelBlob(Project& project, const SearchModel& model) {
  if (model.modelId != 0) return loadModelBlob(project.db(), model.modelId);
  BackendOptions o;
  o.backend = "classic";
  return blobFromBackendOptions(o);
}

std::vector<ExemplarInput> SearchSpec::inputs() const {
  std::vector<ExemplarInput> in;
  for (std::size_t i = 0; i < exemplars.size(); ++i) {
    const Exemplar& e = exemplars[i];
    std::string label = e.label;
    if (label.empty()) {
      label = e.origin == ExemplarOrigin::Patch ? "patch " + std::to_string(e.patchId)
              : e.origin == ExemplarOrigin::File ? e.filePath
                                                  : "source " + std::to_string(e.sourceId);
      if (e.origin != ExemplarOrigin::Patch) label += " frame " + std::to_string(e.frameIndex);
    }
    in.push_back({images[i], fusionWeights[i], e.negative, "exemplar " + std::to_string(e.id) + " (" + label + ")"});
  }
  return in;
}

EngineSettings SearchSpec::engineSettings() const {
  EngineSettings s;
  s.fit = settings.fit;
  s.size = settings.size;
  s.negativeGain = settings.negativeGain;
  s.centre = settings.centre;
  return s;
}

SearchSpec loadSearchSpec(Project& project, const std::string& search, const std::string& modelOverride) {
  SearchSpec spec;
  ReadTransaction rt(project.db());
  spec.settings = searchSettings(project, search);
  spec.exemplars = listExemplars(project, search);
  REEF_CHECK(!spec.exemplars.empty(), "search '", search, "' has no exemplars (add some with 'reefsearch exemplar add')");
  REEF_CHECK(std::any_of(spec.exemplars.begin(), spec.exemplars.end(), [](const Exemplar& e) { return !e.negative; }),
             "search '", search, "' has only negative exemplars; at least one positive is needed");
  for (const auto& e : spec.exemplars) spec.images.push_back(loadExemplarImage(project, e));
  spec.fusionWeights = fusionWeights(spec.exemplars, spec.settings.rankRule);
  spec.model = resolveSearchModel(project, search, modelOverride);
  return spec;
}

std::unique_ptr<SearchEngine> openSearchEngine(Project& project, const std::string& search,
                                               const BackendOptions& runtime, const std::string& modelOverride,
                                               JobContext* ctx) {
  const SearchSpec spec = loadSearchSpec(project, search, modelOverride);
  std::shared_ptr<DescriptorBackend> backend = openSearchBackend(project, spec.model, runtime, ctx);
  auto grids = describeExemplars(*backend, spec.inputs());
  return std::make_unique<SearchEngine>(backend, std::move(grids), spec.engineSettings());
}

DivePack makeDivePack(Project& project, const std::string& search, const std::string& modelOverride,
                      const BackendOptions& runtime, JobContext* ctx) {
  const SearchSpec spec = loadSearchSpec(project, search, modelOverride);
  DivePack pack;
  pack.search = search;
  pack.model = searchModelBlob(project, spec.model);
  // Describe with the backend built from the blob itself: exactly what the robot will run.
  BackendOptions rt = runtime;
  std::unique_ptr<DescriptorBackend> backend = createBackendFromBlob(pack.model, rt);
  if (ctx && !backend->warning().empty()) ctx->note(backend->warning());
  pack.exemplars = describeExemplars(*backend, spec.inputs());
  // What the robot should run, as asked (auto stays auto: the robot's CPU decides), and what the
  // exemplars were described with here (the classic backend always computes in fp32).
  pack.precision = runtime.precision;
  pack.exemplarPrecision = pack.model.backend == "resnet18" ? precisionName(resolvePrecision(runtime.precision)) : "fp32";
  pack.engine = spec.engineSettings();
  pack.steer.holdSeconds = spec.settings.holdSeconds;
  Json prov = Json::object();
  prov.set("project", project.path()).set("search", search).set("rank_rule", spec.settings.rankRule);
  prov.set("model", spec.model.name).set("model_id", spec.model.modelId);
  Json ex = Json::array();
  for (const auto& e : spec.exemplars) ex.push(e.toJson());
  prov.set("exemplars", ex);
  const std::time_t now = std::time(nullptr);
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  prov.set("created_at", stamp);
  prov.set("writer", "reefsearch 0.1.0");
  pack.provenance = prov;
  return pack;
}

}  // namespace reef
