// Export, synthetic projects, merge/class assistance and the simulated annotator.

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "core/project/assist.h"
#include "core/project/cluster_service.h"
#include "core/project/curation.h"
#include "core/project/export.h"
#include "core/project/project.h"
#include "core/project/simulate.h"
#include "core/project/synth_project.h"
#include "core/store/database.h"
#include "core/util/error.h"
#include "core/util/fileio.h"
#include "core/util/job.h"
#include "tests/common/temp_dir.h"

using namespace reef;
namespace fs = std::filesystem;

namespace {

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  std::string l;
  while (std::getline(in, l)) out.push_back(l);
  return out;
}

std::string fakeImage(std::int64_t seq, int ord) {
  // Not a real image: the export must copy the stored bytes as they are, NULs included.
  std::string s = "IMG";
  s += static_cast<char>(0);
  s += std::to_string(seq) + ":" + std::to_string(ord);
  return s;
}

// A small labelled project:
//   source 1 "/data/reef, dive 1.mp4" 1920x1080 (a comma in the path), source 2 "/data/b.mp4" 640x480;
//   sequences 1..8, two patches each (frames seq, seq+1; box x = 10*seq, y = 20, w = h = 32 + ord);
//   clusters: A = {1,2,3} class 'Coral, "brain"', B = {4,5} class 'sand/mud', C = {6,7} no class,
//   D = {8} class 'sand/mud' but junk.
struct Small {
  std::unique_ptr<Project> project;
  std::int64_t a = 0, b = 0, c = 0, d = 0, coral = 0, sand = 0;
};

Small makeSmall(const std::string& path, bool withClasses = true, bool withClustering = true) {
  Small s;
  s.project = Project::create(path);
  Database& db = s.project->db();
  {
    Transaction tx(db);
    db.exec("INSERT INTO sources(id, path, kind, width, height, fps, frame_count) VALUES "
            "(1, '/data/reef, dive 1.mp4', 'video', 1920, 1080, 10, 100), (2, '/data/b.mp4', 'video', 640, 480, 10, 100)");
    auto& seq = db.prepare("INSERT INTO sequences(id, source_id, kind, first_frame, last_frame, length) VALUES (?, ?, 'tracked', ?, ?, 2)");
    auto& pat = db.prepare("INSERT INTO patches(sequence_id, ord, frame_index, x, y, w, h, encoding, image) VALUES (?, ?, ?, ?, 20, ?, ?, ?, ?)");
    for (int i = 1; i <= 8; ++i) {
      seq.bind(1, i).bind(2, i <= 5 ? 1 : 2).bind(3, i).bind(4, i + 1).run();
      for (int o = 0; o < 2; ++o) {
        std::string img = fakeImage(i, o);
        pat.bind(1, i).bind(2, o).bind(3, i + o).bind(4, 10 * i).bind(5, 32 + o).bind(6, 32 + o)
            .bind(7, o == 0 ? "jpg" : "png").bindBlob(8, img.data(), img.size()).run();
      }
    }
    tx.commit();
  }
  if (!withClustering) return s;
  saveClustering(*s.project, 0, Json::object(), {1, 2, 3, 4, 5, 6, 7, 8}, {0, 0, 0, 1, 1, 2, 2, 3}, {});
  Curation cur(*s.project);
  auto rows = cur.clusters();
  s.a = rows[0].id;
  s.b = rows[1].id;
  s.c = rows[2].id;
  s.d = rows[3].id;
  cur.createClass("Coral, \"brain\"", "#ff0000");
  s.coral = cur.lastCreatedClass();
  cur.createClass("sand/mud", "#00ff00");
  s.sand = cur.lastCreatedClass();
  if (withClasses) {
    cur.assignClass({s.a}, s.coral);
    cur.assignClass({s.b, s.d}, s.sand);
    cur.setJunk({s.d}, true);
  }
  return s;
}

std::int64_t countFiles(const std::string& dir) {
  std::int64_t n = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) ++n;
  return n;
}

}  // namespace

// --- export ------------------------------------------------------------------------------------

TEST(Export, CsvRowsAndQuoting) {
  TempDir tmp;
  const std::string& dir = tmp.path;
  Small s = makeSmall(dir + "/p.reef");
  SilentJobContext ctx;
  ExportReport r = exportLabels(*s.project, ExportFormat::Csv, dir + "/labels.csv", ctx);
  EXPECT_EQ(r.patches, 10);  // sequences 1..5, two patches each; C unlabelled, D junk
  EXPECT_EQ(r.sequences, 5);
  EXPECT_EQ(r.clusters, 2);
  EXPECT_EQ(r.classes, 2);
  auto l = lines(readFile(dir + "/labels.csv"));
  ASSERT_EQ(l.size(), 11u);
  EXPECT_EQ(l[0], "sequence_id,patch_id,class,cluster_id,source,frame_index,x,y,w,h");
  // Sequence 1, patch 1 (the first inserted): class quoted with doubled quotes, path quoted.
  EXPECT_EQ(l[1], "1,1,\"Coral, \"\"brain\"\"\"," + std::to_string(s.a) + ",\"/data/reef, dive 1.mp4\",1,10,20,32,32");
  EXPECT_EQ(l[2], "1,2,\"Coral, \"\"brain\"\"\"," + std::to_string(s.a) + ",\"/data/reef, dive 1.mp4\",2,10,20,33,33");
  EXPECT_EQ(l[10], "5,10,sand/mud," + std::to_string(s.b) + ",\"/data/reef, dive 1.mp4\",6,50,20,33,33");
  for (const auto& line : l) EXPECT_EQ(line.find("/data/b.mp4"), std::string::npos) << line;  // 6..8 are out
  EXPECT_EQ(csvField("plain"), "plain");
  EXPECT_EQ(csvField(" lead"), "\" lead\"");
  EXPECT_EQ(csvField("a\nb"), "\"a\nb\"");
}

TEST(Export, ImageFolderBytesAsStored) {
  TempDir tmp;
  const std::string& dir = tmp.path;
  Small s = makeSmall(dir + "/p.reef");
  // Sequence 6 (cluster C) gets the class too, so the second source shows up.
  Curation cur(*s.project);
  cur.assignClass({s.c}, s.sand);
  SilentJobContext ctx;
  std::string out = dir + "/tree";
  ASSERT_EQ(::mkdir(out.c_str(), 0755), 0);  // an empty folder is accepted
  ExportReport r = exportLabels(*s.project, ExportFormat::ImageFolder, out, ctx);
  EXPECT_EQ(r.patches, 14);
  EXPECT_EQ(countFiles(out), 14);
  EXPECT_TRUE(fs::is_directory(out + "/Coral, _brain_"));
  EXPECT_TRUE(fs::is_directory(out + "/sand_mud"));
  EXPECT_EQ(countFiles(out + "/Coral, _brain_"), 6);
  EXPECT_EQ(countFiles(out + "/sand_mud"), 8);
  auto& q = s.project->db().prepare("SELECT p.sequence_id, p.id, p.encoding, p.image, c.class_id FROM patches p "
                                   "JOIN cluster_members m ON m.sequence_id = p.sequence_id JOIN clusters c ON c.id = m.cluster_id "
                                   "WHERE c.class_id IS NOT NULL AND c.junk = 0");
  int checked = 0;
  while (q.step()) {
    std::string folder = q.int64(4) == s.coral ? "Coral, _brain_" : "sand_mud";
    std::string file = out + "/" + folder + "/" + std::to_string(q.int64(0)) + "_" + std::to_string(q.int64(1)) + "." + q.text(2);
    auto blob = q.blob(3);
    EXPECT_EQ(readFile(file), std::string(blob.begin(), blob.end())) << file;
    ++checked;
  }
  q.reset();
  EXPECT_EQ(checked, 14);
  // No temporary folder left behind.
  std::int64_t siblings = 0;
  for (const auto& e : fs::directory_iterator(dir)) siblings += e.path().filename().string().find("tmp-export") != std::string::npos;
  EXPECT_EQ(siblings, 0);
}

TEST(Export, CocoParsesWithBoxes) {
  TempDir tmp;
  const std::string& dir = tmp.path;
  Small s = makeSmall(dir + "/p.reef");
  Curation cur(*s.project);
  cur.assignClass({s.c}, s.coral);
  SilentJobContext ctx;
  ExportReport r = exportLabels(*s.project, ExportFormat::Coco, dir + "/coco.json", ctx);
  Json j = Json::parse(readFile(dir + "/coco.json"), "coco");
  // Labelled sequences 1..7; frames: source 1 -> 1..6 (seq 1..5 span i, i+1), source 2 -> 6..8.
  ASSERT_EQ(j["annotations"].size(), 14u);
  EXPECT_EQ(j["images"].size(), 9u);
  EXPECT_EQ(r.images, 9);
  ASSERT_EQ(j["categories"].size(), 2u);
  EXPECT_EQ(j["categories"][0]["name"].asString(), "Coral, \"brain\"");
  std::map<std::int64_t, const Json*> images;
  for (const auto& im : j["images"].items()) images[im["id"].asInt()] = &im;
  bool found = false;
  std::set<std::int64_t> ids;
  for (const auto& a : j["annotations"].items()) {
    EXPECT_TRUE(ids.insert(a["id"].asInt()).second);
    EXPECT_EQ(a["iscrowd"].asInt(), 0);
    EXPECT_EQ(a["area"].asInt(), a["bbox"][2].asInt() * a["bbox"][3].asInt());
    ASSERT_TRUE(images.count(a["image_id"].asInt()));
    if (a["sequence_id"].asInt() == 7 && a["bbox"][2].asInt() == 33) {
      found = true;
      EXPECT_EQ(a["bbox"][0].asInt(), 70);
      EXPECT_EQ(a["bbox"][1].asInt(), 20);
      EXPECT_EQ(a["bbox"][3].asInt(), 33);
      EXPECT_EQ(a["category_id"].asInt(), s.coral);
      const Json& im = *images[a["image_id"].asInt()];
      EXPECT_EQ(im["file_name"].asString(), "/data/b.mp4#frame=8");
      EXPECT_EQ(im["width"].asInt(), 640);
      EXPECT_EQ(im["height"].asInt(), 480);
    }
  }
  EXPECT_TRUE(found);
}

TEST(Export, Refusals) {
  TempDir tmp;
  const std::string& dir = tmp.path;
  SilentJobContext ctx;
  auto expectError = [](auto&& fn, const std::string& part) {
    try {
      fn();
      ADD_FAILURE() << "no error, expected one mentioning '" << part << "'";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
  };
  {
    Small s = makeSmall(dir + "/none.reef", false, false);
    expectError([&] { exportLabels(*s.project, ExportFormat::Csv, dir + "/x.csv", ctx); }, "no current clustering");
  }
  {
    Small s = makeSmall(dir + "/unassigned.reef", false, true);
    expectError([&] { exportLabels(*s.project, ExportFormat::Coco, dir + "/x.json", ctx); }, "assigned a class");
    EXPECT_FALSE(pathExists(dir + "/x.json"));
  }
  Small s = makeSmall(dir + "/p.reef");
  std::string full = dir + "/full";
  fs::create_directories(full);
  { std::ofstream(full + "/keep.txt") << "mine"; }
  expectError([&] { exportLabels(*s.project, ExportFormat::ImageFolder, full, ctx); }, "not empty");
  EXPECT_EQ(countFiles(full), 1);
  EXPECT_EQ(readFile(full + "/keep.txt"), "mine");
  { std::ofstream(dir + "/afile") << "x"; }
  expectError([&] { exportLabels(*s.project, ExportFormat::ImageFolder, dir + "/afile", ctx); }, "not a folder");
  expectError([&] { exportLabels(*s.project, ExportFormat::Csv, dir + "/afile/sub.csv", ctx); }, "afile/sub.csv");
  expectError([&] { exportLabels(*s.project, ExportFormat::ImageFolder, dir + "/afile/tree", ctx); }, "afile/tree");
  expectError([&] { exportLabels(*s.project, ExportFormat::Csv, full, ctx); }, "is a folder");
  expectError([] { parseExportFormat("xml"); }, "csv, imagefolder, coco, coralnet, viame or biigle");
  EXPECT_EQ(readFile(dir + "/afile"), "x");
}

// --- synthetic projects --------------------------------------------------------------------------

namespace {

std::string tableDigest(Project& p) {
  std::ostringstream out;
  for (const char* sql : {"SELECT id, source_id, first_frame, last_frame, length FROM sequences ORDER BY id",
                          "SELECT sequence_id, ord, frame_index, x, y, hex(image) FROM patches ORDER BY id",
                          "SELECT sequence_id, hex(data) FROM embeddings ORDER BY sequence_id",
                          "SELECT m.sequence_id, c.label FROM cluster_members m JOIN clusters c ON c.id = m.cluster_id ORDER BY 1"}) {
    auto& q = p.db().prepare(sql);
    std::uint64_t h = 1469598103934665603ULL;
    while (q.step())
      for (int c = 0; c < 6; ++c)
        for (char ch : q.text(c)) h = (h ^ static_cast<unsigned char>(ch)) * 1099511628211ULL;
    q.reset();
    out << h << ";";
  }
  return out.str();
}

}  // namespace

TEST(SynthProject, CountsShapesAndDeterminism) {
  TempDir tmp;
  const std::string& dir = tmp.path;
  SilentJobContext ctx;
  auto t0 = std::chrono::steady_clock::now();
  SynthProjectReport r = generateProject(dir + "/a.reef", 600, 25, 7, ctx);
  double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("generateProject 600/25: %.3f s, mean JPEG %.0f bytes, %lld distinct JPEGs\n", secs,
              static_cast<double>(r.imageBytes) / static_cast<double>(r.patches), static_cast<long long>(r.distinctImages));
  EXPECT_EQ(r.sequences, 600);
  EXPECT_EQ(r.clusters, 25);
  auto p = Project::open(dir + "/a.reef", OpenMode::ReadOnly);
  ProjectInfo info = p->info();
  EXPECT_EQ(info.sources, 1);
  EXPECT_EQ(info.sequences, 600);
  EXPECT_EQ(info.trackedSequences, 600);
  EXPECT_EQ(info.embeddings, 600);
  EXPECT_EQ(info.models, 1);
  EXPECT_EQ(info.clusterings, 1);
  EXPECT_EQ(info.clusters, 25);
  EXPECT_EQ(info.patches, r.patches);
  EXPECT_GE(info.patches, 2 * 600);
  EXPECT_LE(info.patches, 4 * 600);
  Database& db = p->db();
  EXPECT_EQ(db.queryInt("SELECT count(*) FROM sequences WHERE length < 2 OR length > 4"), 0);
  EXPECT_EQ(db.queryInt("SELECT count(*) FROM sequences s WHERE length != (SELECT count(*) FROM patches p WHERE p.sequence_id = s.id)"), 0);
  EXPECT_EQ(db.queryInt("SELECT count(*) FROM embeddings WHERE rows != 1 OR cols != 64 OR length(data) != 256"), 0);
  EXPECT_EQ(db.queryInt("SELECT count(*) FROM models WHERE name = 'synthetic'"), 1);
  EXPECT_EQ(db.queryInt("SELECT count(*) FROM clusterings WHERE is_current = 1 AND model_id = (SELECT id FROM models)"), 1);
  EXPECT_EQ(db.queryInt("SELECT count(*) FROM clusters c WHERE NOT EXISTS (SELECT 1 FROM cluster_members m WHERE m.cluster_id = c.id)"), 0);
  EXPECT_EQ(db.queryInt("SELECT count(*) FROM patches WHERE w != 128 OR h != 128 OR encoding != 'jpg'"), 0);
  EXPECT_EQ(db.queryInt("SELECT count(*) FROM patches p JOIN sequences s ON s.id = p.sequence_id JOIN sources o ON o.id = s.source_id "
                        "WHERE p.x < 0 OR p.y < 0 OR p.x + p.w > o.width OR p.y + p.h > o.height OR p.frame_index >= o.frame_count"), 0);
  // Small JPEGs that are real JPEGs, and different clusters look different.
  EXPECT_GT(db.queryInt("SELECT min(length(image)) FROM patches"), 800);
  EXPECT_LT(db.queryInt("SELECT max(length(image)) FROM patches"), 6000);
  EXPECT_EQ(db.queryInt("SELECT count(*) FROM patches WHERE hex(substr(image, 1, 3)) != 'FFD8FF'"), 0);
  EXPECT_GE(db.queryInt("SELECT count(DISTINCT image) FROM patches"), 25);
  // Ground truth: one row per sequence, six class names.
  auto truth = readGroundTruth(r.labelsPath);
  EXPECT_EQ(truth.size(), 600u);
  std::set<std::string> names;
  for (const auto& [id, name] : truth) names.insert(name);
  EXPECT_EQ(names.size(), 6u);
  EXPECT_EQ(lines(readFile(r.labelsPath))[0], "sequence_id,class");

  // Same seed, same project; another seed, another one.
  SynthProjectReport r2 = generateProject(dir + "/b.reef", 600, 25, 7, ctx);
  SynthProjectReport r3 = generateProject(dir + "/c.reef", 600, 25, 8, ctx);
  auto p2 = Project::open(dir + "/b.reef", OpenMode::ReadOnly);
  auto p3 = Project::open(dir + "/c.reef", OpenMode::ReadOnly);
  EXPECT_EQ(tableDigest(*p), tableDigest(*p2));
  EXPECT_NE(tableDigest(*p), tableDigest(*p3));
  EXPECT_EQ(readFile(r.labelsPath), readFile(r2.labelsPath));
  EXPECT_NE(readFile(r.labelsPath), readFile(r3.labelsPath));
  // Refusals: an existing file, more clusters than sequences.
  EXPECT_THROW(generateProject(dir + "/a.reef", 10, 2, 1, ctx), Error);
  EXPECT_THROW(generateProject(dir + "/d.reef", 5, 10, 1, ctx), Error);
  EXPECT_FALSE(pathExists(dir + "/d.reef"));
}

TEST(SynthProject, CancelLeavesNothing) {
  TempDir tmp;
  const std::string& dir = tmp.path;
  CallbackJobContext* self = nullptr;
  int calls = 0;
  CallbackJobContext ctx([&](std::int64_t, std::int64_t, const std::string&) {
    if (++calls == 2) self->cancel();
  });
  self = &ctx;
  SynthProjectOptions o;
  o.sequences = 400;
  o.clusters = 10;
  o.batch = 100;
  EXPECT_THROW(generateProject(dir + "/x.reef", o, ctx), Cancelled);
  EXPECT_FALSE(pathExists(dir + "/x.reef"));
  EXPECT_FALSE(pathExists(dir + "/x.reef.labels.csv"));
}

// --- assistance ----------------------------------------------------------------------------------

namespace {

// Clusters of sequences with given 4-d embeddings (one cluster per group).
struct Embedded {
  std::unique_ptr<Project> project;
  std::vector<std::int64_t> clusters;
};

// `rows` > 1 stores each vector as rows x (size / rows).
Embedded makeEmbedded(const std::string& path, const std::vector<std::vector<std::vector<float>>>& groups, int rows = 1) {
  Embedded e;
  e.project = Project::create(path);
  Database& db = e.project->db();
  std::vector<std::int64_t> seqs;
  std::vector<int> labels;
  {
    Transaction tx(db);
    db.exec("INSERT INTO sources(id, path, kind, width, height, fps, frame_count) VALUES (1, 'v.mp4', 'video', 640, 480, 10, 100)");
    db.exec("INSERT INTO models(id, name, backend) VALUES (1, 'm', 'test')");
    auto& s = db.prepare("INSERT INTO sequences(source_id, kind, first_frame, last_frame, length) VALUES (1, 'tracked', 0, 1, 2)");
    auto& em = db.prepare("INSERT INTO embeddings(sequence_id, model_id, rows, cols, data) VALUES (?, 1, ?, ?, ?)");
    for (size_t g = 0; g < groups.size(); ++g)
      for (const auto& v : groups[g]) {
        s.run();
        seqs.push_back(db.lastInsertId());
        labels.push_back(static_cast<int>(g));
        em.bind(1, seqs.back()).bind(2, rows).bind(3, static_cast<int>(v.size()) / rows)
            .bindBlob(4, v.data(), v.size() * sizeof(float)).run();
      }
    tx.commit();
  }
  saveClustering(*e.project, 1, Json::object(), seqs, labels, {});
  Curation cur(*e.project);
  for (const auto& c : cur.clusters()) e.clusters.push_back(c.id);
  return e;
}

}  // namespace

TEST(Assist, MergeCandidatesAndRejections) {
  TempDir tmp;
  const std::string& dir = tmp.path;
  // Clusters 0 and 2 have the same centroid (1, 1, 0, 0) from different members; 1 and 3 are
  // apart; 4 is close to 0 but not identical.
  Embedded e = makeEmbedded(dir + "/p.reef", {{{1, 0, 0, 0}, {1, 2, 0, 0}},
                                              {{0, 0, 1, 0}},
                                              {{2, 2, 0, 0}, {0, 0, 0, 0}},
                                              {{0, 0, 0, 1}},
                                              {{1, 1, 0.3f, 0}}});
  Curation cur(*e.project);
  const auto& c = e.clusters;
  auto top = mergeCandidates(*e.project, cur, 3);
  ASSERT_EQ(top.size(), 3u);
  EXPECT_EQ(std::min(top[0].a, top[0].b), c[0]);
  EXPECT_EQ(std::max(top[0].a, top[0].b), c[2]);
  EXPECT_NEAR(top[0].similarity, 1.0, 1e-6);
  EXPECT_GE(top[0].similarity, top[1].similarity);
  EXPECT_GE(top[1].similarity, top[2].similarity);
  Assistant assistant(*e.project, cur);
  EXPECT_EQ(assistant.dims(), 4);
  EXPECT_EQ(assistant.embeddedSequences(), 7);
  // Rejected (and not-same) pairs drop out.
  assistant.update(cur.link(c[0], c[2], "rejected"));
  auto next = assistant.mergeCandidates(10);
  for (const auto& m : next) EXPECT_FALSE(std::min(m.a, m.b) == c[0] && std::max(m.a, m.b) == c[2]);
  ASSERT_FALSE(next.empty());
  EXPECT_NE(std::find_if(next.begin(), next.end(), [&](const MergeCandidate& m) { return m.a == c[4] || m.b == c[4]; }), next.end());
  assistant.update(cur.link(next[0].a, next[0].b, "not_same"));
  auto after = assistant.mergeCandidates(10);
  EXPECT_EQ(after.size(), next.size() - 1);
  for (const auto& m : after) EXPECT_FALSE(std::min(m.a, m.b) == std::min(next[0].a, next[0].b) && std::max(m.a, m.b) == std::max(next[0].a, next[0].b));
  // A merge keeps the assistant in step: the merged cluster's centroid is the mean of all members.
  EditResult merged = cur.merge({c[1], c[3]});
  assistant.update(merged);
  EXPECT_NEAR(assistant.similarity(c[1], c[0]), 0.0, 1e-6);
  EXPECT_NEAR(assistant.similarity(c[0], c[4]), 2 / std::sqrt(2 * (2 + 0.09)), 1e-5);
  for (const auto& m : assistant.mergeCandidates(10)) EXPECT_TRUE(m.a != c[3] && m.b != c[3]);
  EXPECT_TRUE(assistant.mergeCandidates(0).empty());
}

TEST(Assist, ClassSuggestionsPickNearestLabelledClass) {
  TempDir tmp;
  const std::string& dir = tmp.path;
  Embedded e = makeEmbedded(dir + "/p.reef", {{{1, 0, 0, 0}},            // 0: class X
                                              {{0, 1, 0, 0}},            // 1: class Y
                                              {{0.9f, 0.2f, 0, 0}},      // 2: near X, confident
                                              {{0.1f, 1, 0.1f, 0}},      // 3: near Y
                                              {{0.6f, 0.55f, 0, 0}},     // 4: ambiguous, leans X
                                              {{0, 0, 0, 1}}});          // 5: junk
  Curation cur(*e.project);
  const auto& c = e.clusters;
  EXPECT_TRUE(classSuggestions(*e.project, cur).empty());  // nothing labelled yet
  cur.createClass("X", "#111111");
  std::int64_t x = cur.lastCreatedClass();
  cur.createClass("Y", "#222222");
  std::int64_t y = cur.lastCreatedClass();
  Assistant assistant(*e.project, cur);
  EXPECT_EQ(assistant.mostNovelCluster(), c[0]);  // nothing labelled: the largest (ties: first)
  assistant.update(cur.assignClass({c[0]}, x));
  // With one class everything is suggested as it, with no confidence.
  auto one = assistant.classSuggestions();
  ASSERT_EQ(one.size(), 5u);
  for (const auto& s : one) {
    EXPECT_EQ(s.classId, x);
    EXPECT_EQ(s.confidence, 0.0);
  }
  EXPECT_EQ(assistant.mostNovelCluster(), c[1]);  // orthogonal to X (c[5] too; ties: smaller id)
  assistant.update(cur.assignClass({c[1]}, y));
  assistant.update(cur.setJunk({c[5]}, true));
  auto s = assistant.classSuggestions();
  ASSERT_EQ(s.size(), 3u);
  std::map<std::int64_t, ClassSuggestion> by;
  for (const auto& v : s) by[v.cluster] = v;
  EXPECT_EQ(by[c[2]].classId, x);
  EXPECT_EQ(by[c[3]].classId, y);
  EXPECT_EQ(by[c[4]].classId, x);
  EXPECT_EQ(by[c[4]].runnerUpClassId, y);
  EXPECT_EQ(s.front().cluster, c[4]);  // least confident first
  EXPECT_LT(by[c[4]].confidence, by[c[2]].confidence);
  EXPECT_NEAR(by[c[2]].similarity, 0.9 / std::sqrt(0.81 + 0.04), 1e-5);
  EXPECT_NEAR(by[c[2]].confidence, (0.9 - 0.2) / std::sqrt(0.81 + 0.04), 1e-5);
  // Class centroids follow the labels: label 3 as X and the X centroid leans toward Y.
  assistant.update(cur.assignClass({c[3]}, x));
  auto s2 = assistant.classSuggestions();
  ASSERT_EQ(s2.size(), 2u);
  for (const auto& v : s2) EXPECT_EQ(v.classId, x);
  EXPECT_EQ(assistant.mostNovelCluster(), c[4]);  // 2 is close to the X clusters, 4 is not
}

TEST(Assist, ASuggestionSaysWhenNoExistingClassFits) {
  TempDir tmp;
  Embedded e = makeEmbedded(tmp.path + "/p.reef", {{{1, 0.3f, 0, 0}},      // 0: class X
                                                   {{0.3f, 1, 0, 0}},      // 1: class Y (cos X,Y = 0.55)
                                                   {{1, 0.25f, 0, 0}},     // 2: plainly X
                                                   {{0.2f, 0.2f, 1, 0}}}); // 3: neither (cos 0.23 to X)
  Curation cur(*e.project);
  const auto& c = e.clusters;
  cur.createClass("X", "#111111");
  const std::int64_t x = cur.lastCreatedClass();
  cur.createClass("Y", "#222222");
  const std::int64_t y = cur.lastCreatedClass();
  Assistant assistant(*e.project, cur);
  assistant.update(cur.assignClass({c[0]}, x));
  // One class: no yardstick, every suggestion fits.
  for (const auto& v : assistant.classSuggestions()) EXPECT_TRUE(v.fits);
  assistant.update(cur.assignClass({c[1]}, y));
  std::map<std::int64_t, ClassSuggestion> by;
  for (const auto& v : assistant.classSuggestions()) by[v.cluster] = v;
  ASSERT_EQ(by.size(), 2u);
  // One labelled cluster per class: the bar is how alike the two classes are.
  EXPECT_NEAR(by[c[2]].fitBar, 0.6 / 1.09, 1e-5);
  EXPECT_FALSE(by[c[2]].fitBarFromSpread);
  EXPECT_TRUE(by[c[2]].fits);
  EXPECT_FALSE(by[c[3]].fits);  // less like X than X and Y are like each other
  EXPECT_LT(by[c[3]].similarity, by[c[3]].fitBar);
  // Two labelled clusters in X: the bar becomes X's own spread, the lower cosine of its two
  // clusters to the X centroid (the sum of their embeddings).
  assistant.update(cur.assignClass({c[2]}, x));
  const auto left = assistant.classSuggestions();
  ASSERT_EQ(left.size(), 1u);
  const double sx = 2.0, sy = 0.55, sn = std::sqrt(sx * sx + sy * sy);
  const double own0 = (sx * 1 + sy * 0.3) / (sn * std::sqrt(1 + 0.09));
  const double own2 = (sx * 1 + sy * 0.25) / (sn * std::sqrt(1 + 0.0625));
  EXPECT_TRUE(left[0].fitBarFromSpread);
  EXPECT_NEAR(left[0].fitBar, std::min(own0, own2), 1e-5);
  EXPECT_EQ(left[0].cluster, c[3]);
  EXPECT_FALSE(left[0].fits);
}

TEST(Assist, MultiRowEmbeddingsAreAveragedOverRows) {
  TempDir tmp;
  const std::string& dir = tmp.path;
  // 2 x 2 embeddings: cluster 0's rows (1,0),(0,1) and cluster 1's rows (2,0),(0,2) average to the
  // same direction; cluster 2's (1,0),(1,0) does not.
  Embedded e = makeEmbedded(dir + "/p.reef", {{{1, 0, 0, 1}}, {{2, 0, 0, 2}}, {{1, 0, 1, 0}}}, 2);
  Curation cur(*e.project);
  Assistant a(*e.project, cur);
  EXPECT_EQ(a.dims(), 2);
  EXPECT_NEAR(a.similarity(e.clusters[0], e.clusters[1]), 1.0, 1e-6);
  EXPECT_NEAR(a.similarity(e.clusters[0], e.clusters[2]), 1 / std::sqrt(2.0), 1e-6);
  auto near = a.similarTo(e.clusters[0]);
  ASSERT_EQ(near.size(), 2u);
  EXPECT_EQ(near[0].first, e.clusters[1]);
  EXPECT_NEAR(near[0].second, 1.0, 1e-6);
  EXPECT_EQ(near[1].first, e.clusters[2]);
  EXPECT_NEAR(near[1].second, 1 / std::sqrt(2.0), 1e-6);
  auto top = a.mergeCandidates(1);
  ASSERT_EQ(top.size(), 1u);
  EXPECT_EQ(std::min(top[0].a, top[0].b), e.clusters[0]);
  EXPECT_EQ(std::max(top[0].a, top[0].b), e.clusters[1]);
}

TEST(Assist, RefusesWithoutEmbeddings) {
  TempDir tmp;
  const std::string& dir = tmp.path;
  Small s = makeSmall(dir + "/p.reef");  // clustering without a model
  Curation cur(*s.project);
  EXPECT_THROW(Assistant(*s.project, cur), Error);
}

// --- simulated annotator ---------------------------------------------------------------------------

TEST(Simulate, BothFlowsReachCoverageOnCopies) {
  TempDir tmp;
  const std::string& dir = tmp.path;
  SilentJobContext ctx;
  SynthProjectReport g = generateProject(dir + "/sim.reef", 3000, 60, 3, ctx);
  SimulationOptions o;
  o.workDir = dir;
  SimulationReport r = simulateAnnotator(dir + "/sim.reef", g.labelsPath, o, ctx);
  std::printf("simulate 3000/60: paper %lld actions, workbench %lld actions (ratio %.3f); coverage %.3f / %.3f\n",
              static_cast<long long>(r.paper.actions), static_cast<long long>(r.ours.actions), r.ratio, r.paper.coverage,
              r.ours.coverage);
  std::printf("%s\n", r.toJson().dump(2).c_str());
  EXPECT_EQ(r.sequences, 3000);
  EXPECT_EQ(r.clusters, 60);
  EXPECT_EQ(r.classes, 6);
  EXPECT_TRUE(r.paper.reached);
  EXPECT_TRUE(r.ours.reached);
  EXPECT_GE(r.paper.coverage, 0.95);
  EXPECT_GE(r.ours.coverage, 0.95);
  // The paper flow: 6 classes + 3 actions per cluster viewed.
  EXPECT_EQ(r.paper.actions, 6 + 3 * r.paper.clustersViewed);
  EXPECT_EQ(r.paper.edits, 6 + r.paper.clustersLabelled);
  EXPECT_EQ(r.ours.actions, r.ours.classActions + r.ours.viewActions + r.ours.keyActions + r.ours.clickActions);
  // A click per corrected tile, and one per right suggestion marked "?" (left without a class).
  EXPECT_EQ(r.ours.clickActions, r.ours.corrections + r.ours.tilesNoFitCorrect);
  EXPECT_LE(r.ours.tilesNoFitCorrect, r.ours.tilesNoFit);
  EXPECT_GT(r.ours.pages, 0);
  EXPECT_EQ(r.ours.seeded, 6);  // novelty seeding finds one cluster of each class in six looks
  // With only 60 clusters the fixed costs (classes, opening the modes, seeding) weigh: the ratio is
  // 0.29-0.41 over seeds 1-5; the 1/3 goal is asserted on a larger project below.
  EXPECT_LT(r.ratio, 0.5);
  // The user's project is untouched and the copies are gone.
  auto p = Project::open(dir + "/sim.reef", OpenMode::ReadOnly);
  EXPECT_EQ(p->info().classes, 0);
  EXPECT_EQ(p->info().journal, 0);
  EXPECT_EQ(p->info().clusters, 60);
  EXPECT_FALSE(pathExists(dir + "/paper.reef"));
  EXPECT_FALSE(pathExists(dir + "/workbench.reef"));
}

TEST(Simulate, GroundTruthCsv) {
  TempDir tmp;
  const std::string& dir = tmp.path;
  writeFileAtomic(dir + "/ok.csv", "sequence_id,class\r\n1,coral\r\n2,\"sand, fine\"\r\n\r\n3,\"say \"\"hi\"\"\"\n");
  auto t = readGroundTruth(dir + "/ok.csv");
  ASSERT_EQ(t.size(), 3u);
  EXPECT_EQ(t[1], "coral");
  EXPECT_EQ(t[2], "sand, fine");
  EXPECT_EQ(t[3], "say \"hi\"");
  writeFileAtomic(dir + "/dup.csv", "sequence_id,class\n1,a\n1,b\n");
  EXPECT_THROW(readGroundTruth(dir + "/dup.csv"), Error);
  writeFileAtomic(dir + "/bad.csv", "sequence_id,class\n1,a\nx,b\n");
  try {
    readGroundTruth(dir + "/bad.csv");
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.csv:3"), std::string::npos) << e.what();
  }
  EXPECT_THROW(readGroundTruth(dir + "/missing.csv"), Error);
}

TEST(Simulate, WorkbenchNeedsAThirdOfThePaperActions) {
  TempDir tmp;
  const std::string& dir = tmp.path;
  SilentJobContext ctx;
  SynthProjectReport g = generateProject(dir + "/sim.reef", 6000, 120, 1, ctx);
  SimulationOptions o;
  o.workDir = dir;
  SimulationReport r = simulateAnnotator(dir + "/sim.reef", g.labelsPath, o, ctx);
  std::printf("simulate 6000/120: paper %lld actions, workbench %lld actions (ratio %.3f), suggestions %lld/%lld right\n",
              static_cast<long long>(r.paper.actions), static_cast<long long>(r.ours.actions), r.ratio,
              static_cast<long long>(r.ours.tilesCorrect), static_cast<long long>(r.ours.tilesShown));
  EXPECT_TRUE(r.paper.reached);
  EXPECT_TRUE(r.ours.reached);
  EXPECT_GT(r.ours.corrections, 0);  // the suggestions are not all right: corrections are counted
  EXPECT_LE(r.ratio, 1.0 / 3.0);
  EXPECT_TRUE(r.toJson()["goal_met"].asBool());
}

TEST(Simulate, CorrectionsReachTheTargetOnImpureClustersAndTheLoopInheritsLabels) {
  // 8% of the sequences sit in a cluster of another class: labelling whole clusters stops near
  // 0.92 coverage; moving the misplaced sequences out reaches 0.95.
  TempDir tmp;
  const std::string& dir = tmp.path;
  SilentJobContext ctx;
  SynthProjectOptions so;
  so.sequences = 2000;
  so.clusters = 60;
  so.impurity = 0.08;
  so.seed = 4;
  SynthProjectReport g = generateProject(dir + "/sim.reef", so, ctx);
  SimulationOptions o;
  o.workDir = dir;
  o.corrections = false;
  const SimulationReport plain = simulateAnnotator(dir + "/sim.reef", g.labelsPath, o, ctx);
  EXPECT_FALSE(plain.paper.reached);
  EXPECT_FALSE(plain.ours.reached);
  EXPECT_EQ(plain.ours.sequencesMoved, 0);
  o.corrections = true;
  const SimulationReport fixed = simulateAnnotator(dir + "/sim.reef", g.labelsPath, o, ctx);
  std::printf("impure 2000/60: paper %lld actions (moved %lld), workbench %lld actions (moved %lld, %lld splits)\n",
              static_cast<long long>(fixed.paper.actions), static_cast<long long>(fixed.paper.sequencesMoved),
              static_cast<long long>(fixed.ours.actions), static_cast<long long>(fixed.ours.sequencesMoved),
              static_cast<long long>(fixed.ours.splitsAccepted));
  EXPECT_TRUE(fixed.paper.reached);
  EXPECT_TRUE(fixed.ours.reached);
  EXPECT_GT(fixed.paper.sequencesMoved, 0);
  EXPECT_GT(fixed.ours.clustersCorrected, 0);
  EXPECT_EQ(fixed.ours.actions, fixed.ours.classActions + fixed.ours.viewActions + fixed.ours.keyActions + fixed.ours.clickActions);
  // The loop with a re-clustering as the step between the passes (core/train's training is the
  // CLI's step; here the re-cut alone): pass 2 starts from the inherited labels.
  o.loopPass1Coverage = 0.6;
  std::int64_t inheritedLabels = -1;
  LoopStep recluster = [&](Project& copy, JobContext& c) {
    ClusterOptions co;
    co.clusters = 90;
    const ClusterReport cr = clusterProject(copy, co, c);
    inheritedLabels = cr.inherited["kept"].asInt();
    EXPECT_EQ(cr.inherited["kept"].asInt(), cr.inherited["labelled_sequences"].asInt());
    return cr.toJson();
  };
  const SimulationReport loop = simulateAnnotator(dir + "/sim.reef", g.labelsPath, o, ctx, recluster);
  ASSERT_FALSE(loop.loop.isNull());
  EXPECT_GT(inheritedLabels, 0);
  const Json& p1 = loop.loop["pass1"];
  const Json& p2 = loop.loop["pass2"];
  EXPECT_GE(p1["coverage"].asDouble(), 0.6);
  EXPECT_LT(p1["coverage"].asDouble(), 0.95);
  // The labels survive the re-clustering: coverage right after it is the first pass's, or more.
  EXPECT_GE(loop.loop["coverage_after_reclustering"].asDouble(), p1["coverage"].asDouble() - 1e-9);
  EXPECT_EQ(loop.loop["clusters_after_reclustering"].asInt() >= 90, true);
  EXPECT_TRUE(loop.ours.reached);
  EXPECT_EQ(loop.ours.actions, p1["actions"].asInt() + p2["actions"].asInt());
  EXPECT_EQ(p2["class_actions"].asInt(), 0) << "pass 2 finds the classes by name";
  // The user's project is untouched.
  auto p = Project::open(dir + "/sim.reef", OpenMode::ReadOnly);
  EXPECT_EQ(p->info().classes, 0);
}
