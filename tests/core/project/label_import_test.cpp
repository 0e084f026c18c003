// Labelled-patch imports (core/project/label_import.h): an ImageFolder and a CoralNet CSV made
// here round-trip with the right counts, classes, groups and pixels; the previous clustering's work
// is carried over; every bad input is refused with nothing stored.

#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <opencv2/imgcodecs.hpp>

#include <cstdio>
#include <set>
#include <string>

#include "core/project/frames.h"
#include "core/project/label_import.h"
#include "core/project/project.h"
#include "core/project/queries.h"
#include "core/store/database.h"
#include "core/util/error.h"
#include "core/util/fileio.h"
#include "core/util/job.h"
#include "tests/common/curation_fixture.h"
#include "tests/common/error_of.h"
#include "tests/common/temp_dir.h"

namespace reef {
namespace {

std::string tempDir() { return reef::scratchDir("reef-labelimport"); }

// A patch whose pixels encode (class, index): exact after PNG.
cv::Mat patchOf(int cls, int index, int size = 48) {
  cv::Mat m(size, size, CV_8UC3);
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) m.at<cv::Vec3b>(y, x) = cv::Vec3b(cls * 60, index * 7 % 256, (x * 5 + y * 3) % 256);
  return m;
}

const std::vector<const char*> kTables = {
    "SELECT count(*), COALESCE(max(id), 0) FROM sources", "SELECT count(*) FROM sequences", "SELECT count(*) FROM patches",
    "SELECT id, name, color FROM classes ORDER BY id", "SELECT id, is_current FROM clusterings ORDER BY id",
    "SELECT count(*) FROM clusters", "SELECT count(*) FROM cluster_members"};

class LabelImportTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = tempDir();
    project = Project::create(dir + "/p.reef");
  }
  void TearDown() override {
    project.reset();
    std::string cmd = "rm -rf '" + dir + "'";
    if (std::system(cmd.c_str()) != 0) std::fprintf(stderr, "could not remove %s\n", dir.c_str());
  }
  // DIR/<class>/<quadrat>_<n>.png: classes A (5), B (3), C (4) over quadrats q1..q3.
  std::string makeFolder() {
    const std::string root = dir + "/folder";
    ::mkdir(root.c_str(), 0755);
    const int counts[3] = {5, 3, 4};
    for (int c = 0; c < 3; ++c) {
      const std::string cd = root + "/" + std::string(1, static_cast<char>('A' + c));
      ::mkdir(cd.c_str(), 0755);
      for (int i = 0; i < counts[c]; ++i)
        cv::imwrite(cd + "/q" + std::to_string(1 + i % 3) + "_" + std::to_string(i) + ".png", patchOf(c, i));
    }
    return root;
  }
  // Two 200x160 images and a CSV over them (point (row, col)).
  std::string makeImages() {
    const std::string images = dir + "/images";
    ::mkdir(images.c_str(), 0755);
    for (int k = 0; k < 2; ++k) {
      cv::Mat img(160, 200, CV_8UC3);
      for (int y = 0; y < img.rows; ++y)
        for (int x = 0; x < img.cols; ++x) img.at<cv::Vec3b>(y, x) = cv::Vec3b(x, y, k * 100);
      cv::imwrite(images + "/img" + std::to_string(k + 1) + ".png", img);
    }
    return images;
  }
  std::string writeCsv(const std::string& text) {
    const std::string path = dir + "/annotations.csv";
    writeFileAtomic(path, text);
    return path;
  }
  std::string snapshot() { return testing::tableSnapshot(*project, kTables); }
  cv::Mat storedPatch(std::int64_t patchId) {
    auto& q = project->db().prepare("SELECT image FROM patches WHERE id = ?");
    q.bind(1, patchId);
    EXPECT_TRUE(q.step());
    std::vector<unsigned char> b = q.blob(0);
    q.reset();
    return cv::imdecode(b, cv::IMREAD_COLOR);
  }
  std::string dir;
  std::unique_ptr<Project> project;
  SilentJobContext ctx;
};

bool samePixels(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}

TEST_F(LabelImportTest, ImageFolderRoundTripsCountsClassesGroupsAndPixels) {
  const std::string root = makeFolder();
  LabelImportOptions o;
  o.imageFolder = root;
  o.groupBy = "^[^/]+/(q[0-9]+)_";
  o.encoding = "png";
  const LabelImportReport r = importLabelledPatches(*project, o, ctx);
  EXPECT_EQ(r.patches, 12);
  EXPECT_EQ(r.groups, 3);
  EXPECT_EQ(r.perClass.at("A"), 5);
  EXPECT_EQ(r.perClass.at("B"), 3);
  EXPECT_EQ(r.perClass.at("C"), 4);
  EXPECT_EQ(r.newClasses, (std::vector<std::string>{"A", "B", "C"}));
  Database& db = project->db();
  EXPECT_EQ(db.queryInt("SELECT count(*) FROM sequences WHERE length = 1 AND source_id = ?", r.sourceId), 12);
  // Its source has no frames: lists skip it, and asking for a frame says why.
  {
    auto& q = db.prepare("SELECT path, kind FROM sources WHERE id = ?");
    q.bind(1, r.sourceId);
    ASSERT_TRUE(q.step());
    const std::string path = q.text(0), kind = q.text(1);
    q.reset();
    EXPECT_FALSE(sourceHasFrames(path));
    EXPECT_TRUE(sourceHasFrames(dir));  // a plain folder
    try {
      readSourceFrame(path, kind, 0);
      ADD_FAILURE() << "a frame of an ImageFolder import";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("has no source frame to show"), std::string::npos) << e.what();
    }
  }
  // The overview (reefsearch info, the studio's) counts them as imported, not as tracked; the
  // sources list names the import.
  const ProjectInfo info = project->info();
  EXPECT_EQ(info.importedSequences, 12);
  EXPECT_EQ(info.trackedSequences, 0);
  EXPECT_EQ(info.randomSequences, 0);
  EXPECT_EQ(info.toJson()["imported_sequences"].asInt(), 12);
  SourceRow src;
  ASSERT_TRUE(findSource(*project, r.sourceId, &src));
  EXPECT_EQ(src.import, "imagefolder");
  EXPECT_EQ(src.sequences, 12);
  // Three groups = three distinct frame indices; every patch of a group shares its frame.
  EXPECT_EQ(db.queryInt("SELECT count(DISTINCT first_frame) FROM sequences"), 3);
  // The current clustering: one reviewed cluster per class, with its class, holding its patches.
  EXPECT_EQ(db.queryInt("SELECT id FROM clusterings WHERE is_current = 1"), r.clusteringId);
  auto& q = db.prepare(
      "SELECT k.name, c.reviewed, (SELECT count(*) FROM cluster_members m WHERE m.cluster_id = c.id) FROM clusters c "
      "JOIN classes k ON k.id = c.class_id WHERE c.clustering_id = ? ORDER BY k.name");
  q.bind(1, r.clusteringId);
  std::vector<std::string> rows;
  while (q.step()) rows.push_back(q.text(0) + ":" + std::to_string(q.int64(1)) + ":" + std::to_string(q.int64(2)));
  q.reset();
  EXPECT_EQ(rows, (std::vector<std::string>{"A:1:5", "B:1:3", "C:1:4"}));
  // Pixels: every stored patch equals its file (PNG is lossless), in the class its folder names.
  auto& p = db.prepare(
      "SELECT p.id, k.name FROM patches p JOIN cluster_members m ON m.sequence_id = p.sequence_id JOIN clusters c ON "
      "c.id = m.cluster_id JOIN classes k ON k.id = c.class_id ORDER BY p.id");
  std::vector<std::pair<std::int64_t, std::string>> patches;
  while (p.step()) patches.emplace_back(p.int64(0), p.text(1));
  p.reset();
  ASSERT_EQ(patches.size(), 12u);
  // Every stored patch is one of its class's files (PNG is lossless), each file exactly once.
  const int counts[3] = {5, 3, 4};
  std::set<std::pair<int, int>> matched;
  for (const auto& [id, cls] : patches) {
    const int c = cls[0] - 'A';
    const cv::Mat stored = storedPatch(id);
    int found = -1;
    for (int i = 0; i < counts[c]; ++i)
      if (samePixels(stored, patchOf(c, i))) found = i;
    EXPECT_GE(found, 0) << "patch " << id << " of class " << cls << " matches none of its files";
    matched.emplace(c, found);
  }
  EXPECT_EQ(matched.size(), 12u);
  // Importing the same folder twice is refused, with nothing stored.
  const std::string before = snapshot();
  EXPECT_NE(errorOf([&] { importLabelledPatches(*project, o, ctx); }).find("imported into this project already"),
            std::string::npos);
  EXPECT_EQ(snapshot(), before);
  // Beside a video's tracked and random sequences, each kind is counted once.
  db.exec("INSERT INTO sources(path, kind, width, height, fps, frame_count) VALUES ('/data/v.mp4', 'video', 64, 48, 25, 10)");
  const std::string video = std::to_string(db.queryInt("SELECT id FROM sources WHERE path = '/data/v.mp4'"));
  db.exec("INSERT INTO sequences(source_id, kind, first_frame, last_frame, length) VALUES (" + video +
          ", 'tracked', 0, 3, 4), (" + video + ", 'tracked', 1, 2, 2), (" + video + ", 'random', 5, 5, 1)");
  const ProjectInfo mixed = project->info();
  EXPECT_EQ(mixed.sequences, 15);
  EXPECT_EQ(mixed.importedSequences, 12);
  EXPECT_EQ(mixed.trackedSequences, 2);
  EXPECT_EQ(mixed.randomSequences, 1);
}

TEST_F(LabelImportTest, ImageFolderCarriesThePreviousClusteringOver) {
  project.reset();
  ::unlink((dir + "/p.reef").c_str());
  project = testing::makeRoundRobinProject(dir + "/p.reef", 20, 4);
  Database& db = project->db();
  const std::int64_t old = db.queryInt("SELECT id FROM clusterings WHERE is_current = 1");
  db.exec("INSERT INTO classes(name) VALUES ('A')");  // reused by the import
  db.exec("UPDATE clusters SET class_id = (SELECT id FROM classes WHERE name = 'A'), reviewed = 1 WHERE id = "
          "(SELECT min(id) FROM clusters)");
  LabelImportOptions o;
  o.imageFolder = makeFolder();
  const LabelImportReport r = importLabelledPatches(*project, o, ctx);
  EXPECT_EQ(r.keptClusters, 4);
  EXPECT_EQ(r.reusedClasses, (std::vector<std::string>{"A"}));
  EXPECT_EQ(r.groups, 12);  // without --group-by every image is its own group
  EXPECT_EQ(db.queryInt("SELECT count(*) FROM cluster_members WHERE clustering_id = ?", r.clusteringId), 32);
  EXPECT_EQ(db.queryInt("SELECT count(*) FROM clusters WHERE clustering_id = ?", r.clusteringId), 7);
  // The person's work on the old clustering survives: the labelled cluster keeps class and tick.
  EXPECT_EQ(db.queryInt("SELECT count(*) FROM clusters WHERE clustering_id = ? AND reviewed = 1 AND class_id = (SELECT "
                        "id FROM classes WHERE name = 'A')",
                        r.clusteringId),
            2);  // the old labelled one and the imported A
  // The old clustering is untouched, no longer current.
  EXPECT_EQ(db.queryInt("SELECT count(*) FROM cluster_members WHERE clustering_id = ?", old), 20);
  EXPECT_EQ(db.queryInt("SELECT is_current FROM clusterings WHERE id = ?", old), 0);
}

TEST_F(LabelImportTest, CoralNetCutsPatchesAtThePointsAndCountsTheBorder) {
  const std::string images = makeImages();
  // Label code instead of Label, extra columns, CRLF, columns in another order.
  const std::string csv = writeCsv(
      "Name,Date,Column,Row,Label code,Comments\r\n"
      "img1.png,2020-01-01,100,80,Coral,\r\n"
      "img1.png,2020-01-01,60,40,Sand,x\r\n"
      "img2.png,2020-01-01,120,90,Coral,\r\n"
      "img2.png,2020-01-01,5,5,Sand,near the corner\r\n"
      "img2.png,2020-01-01,200,160,Sand,on the far corner\r\n");
  LabelImportOptions o;
  o.coralnet = csv;
  o.images = images;
  o.patchSize = 64;
  o.encoding = "png";
  const LabelImportReport r = importLabelledPatches(*project, o, ctx);
  EXPECT_EQ(r.rowsRead, 5);
  EXPECT_EQ(r.patches, 3);
  EXPECT_EQ(r.skippedBorder, 2);
  EXPECT_EQ(r.onEdge, 1);
  EXPECT_EQ(r.groups, 2);
  EXPECT_EQ(r.perClass.at("Coral"), 2);
  EXPECT_EQ(r.perClass.at("Sand"), 1);

  Database& db = project->db();
  // The first point: a 64x64 patch centred on (row 80, column 100) of img1, pixels exact.
  const std::int64_t first = db.queryInt("SELECT id FROM patches WHERE x = 68 AND y = 48 AND frame_index = 0");
  ASSERT_GT(first, 0);
  cv::Mat img1 = cv::imread(images + "/img1.png", cv::IMREAD_COLOR);
  EXPECT_TRUE(samePixels(storedPatch(first), img1(cv::Rect(68, 48, 64, 64))));
  // With --border pad the corner point is kept, reflected.
  project.reset();
  ::unlink((dir + "/p.reef").c_str());
  project = Project::create(dir + "/p.reef");
  o.border = "pad";
  const LabelImportReport rp = importLabelledPatches(*project, o, ctx);
  EXPECT_EQ(rp.patches, 5);
  EXPECT_EQ(rp.padded, 2);
  // A spreadsheet's export: a byte-order mark before a quoted header.
  project.reset();
  ::unlink((dir + "/p.reef").c_str());
  project = Project::create(dir + "/p.reef");
  LabelImportOptions bom = o;
  bom.coralnet = dir + "/bom.csv";
  writeFileAtomic(bom.coralnet, "\xef\xbb\xbf\"Name\",\"Row\",\"Column\",\"Label\"\nimg2.png,90,120,Coral\n");
  const LabelImportReport rb = importLabelledPatches(*project, bom, ctx);
  EXPECT_EQ(rb.patches, 1);
  EXPECT_EQ(rb.frames, 2) << "the source's frames are the folder's images";
  EXPECT_EQ(project->db().queryInt("SELECT frame_count FROM sources"), 2);
  EXPECT_EQ(project->db().queryInt("SELECT frame_index FROM patches"), 1);
  project.reset();
  ::unlink((dir + "/p.reef").c_str());
  project = Project::create(dir + "/p.reef");
  const LabelImportReport rp2 = importLabelledPatches(*project, o, ctx);
  EXPECT_EQ(rp2.padded, 2);
  // The far-corner point is centred on the last pixel (199, 159); its box is clipped to the image.
  EXPECT_EQ(project->db().queryInt("SELECT count(*) FROM patches WHERE x = 167 AND y = 127 AND w = 33 AND h = 33"), 1);
  EXPECT_EQ(rp.skippedBorder, 0);
}

TEST_F(LabelImportTest, BadInputIsRefusedWithNothingStored) {
  const std::string images = makeImages();
  const std::string before = snapshot();
  auto refused = [&](const std::string& csvText, const std::string& expect, int patchSize = 64) {
    LabelImportOptions o;
    o.coralnet = writeCsv(csvText);
    o.images = images;
    o.patchSize = patchSize;
    const std::string e = errorOf([&] { importLabelledPatches(*project, o, ctx); });
    EXPECT_NE(e.find(expect), std::string::npos) << "expected '" << expect << "' in: " << e;
    EXPECT_EQ(snapshot(), before) << csvText;
  };
  refused("Name,Row,Label\nimg1.png,10,Coral\n", "lacks the column Column");
  refused("Name,Row,Column\nimg1.png,10,10\n", "Label (or Label code)");
  refused("Name,Row,Column,Label\n", "no labels at all");
  refused("", "empty");
  refused("Name,Row,Column,Label\nmissing.png,80,100,Coral\n", "'missing.png' is not in");
  refused("Name,Row,Column,Label\nimg1.png,80,100,Coral\nimg2.png,400,100,Coral\n", "is outside img2.png");
  refused("Name,Row,Column,Label\nimg1.png,80,100,Coral\nimg2.png,161,100,Coral\n", "is outside img2.png");
  refused("Name,Row,Column,Label\nimg1.png,-1,100,Coral\n", "is outside img1.png");
  refused("Name,Row,Column,Label\nimg1.png,8x,100,Coral\n", "Row '8x' is not a whole number");
  refused("Name,Row,Column,Label\nimg1.png,80,100,\n", "empty label");
  refused("Name,Row,Column,Label\nimg1.png,80,100\n", "fields, the header names");
  refused("Name,Row,Column,Label\nimg1.png,2,2,Coral\n", "closer than 32 pixels");
  refused("Name,Row,Column,Label\n\"img1.png,80,100,Coral\n", "unterminated");
  // An unreadable image (a corrupt file with an image name).
  writeFileAtomic(images + "/broken.jpg", "not a jpeg at all");
  refused("Name,Row,Column,Label\nimg1.png,80,100,Coral\nbroken.jpg,10,10,Coral\n", "cannot read or decode");
  ::unlink((images + "/broken.jpg").c_str());
  // ImageFolder: missing folder, no class folder, a corrupt image, a bad group pattern.
  auto refusedFolder = [&](const std::string& folder, const std::string& group, const std::string& expect) {
    LabelImportOptions o;
    o.imageFolder = folder;
    o.groupBy = group;
    const std::string e = errorOf([&] { importLabelledPatches(*project, o, ctx); });
    EXPECT_NE(e.find(expect), std::string::npos) << "expected '" << expect << "' in: " << e;
    EXPECT_EQ(snapshot(), before);
  };
  refusedFolder(dir + "/nowhere", "", "no such folder");
  const std::string empty = dir + "/empty";
  ::mkdir(empty.c_str(), 0755);
  refusedFolder(empty, "", empty);
  const std::string root = makeFolder();
  refusedFolder(root, "([", "group");
  writeFileAtomic(root + "/A/zz_corrupt.png", "garbage");
  refusedFolder(root, "", "cannot read or decode");
  // Options that do not go together: the rules of the table, named by key, each front end's words.
  LabelImportOptions both;
  both.imageFolder = root;
  both.coralnet = dir + "/annotations.csv";
  EXPECT_EQ(errorOf([&] { both.check(); }), "give only one of imagefolder, coralnet, viame or biigle");
  EXPECT_EQ(errorOf([&] { LabelImportOptions().check(); }), "give one of imagefolder, coralnet, viame or biigle");
  LabelImportOptions noImages;
  noImages.coralnet = dir + "/annotations.csv";
  EXPECT_EQ(errorOf([&] { noImages.check(); }), "coralnet needs images (the folder of the annotated images)");
  try {
    noImages.check();
    ADD_FAILURE() << "no error";
  } catch (const OptionError& e) {
    EXPECT_EQ(e.field(), "coralnet");
    EXPECT_EQ(e.worded([](const std::string& k) { return "--" + k; }), "--coralnet needs --images (the folder of the annotated images)");
  }
  LabelImportOptions stray;
  stray.imageFolder = root;
  stray.media = dir;
  EXPECT_EQ(errorOf([&] { stray.check(); }), "media goes with viame or biigle");
  stray.media.clear();
  stray.images = dir;
  EXPECT_EQ(errorOf([&] { stray.check(); }), "images goes with coralnet");
  LabelImportOptions grouped = noImages;
  grouped.images = dir;
  grouped.groupBy = "x";
  EXPECT_EQ(errorOf([&] { grouped.check(); }), "group_by goes with imagefolder (CoralNet points are grouped by image)");
  grouped.groupBy.clear();
  EXPECT_NO_THROW(grouped.check());
  grouped.patchSize = 16;
  EXPECT_EQ(errorOf([&] { grouped.check(); }), "patch_size must be in [32, 1024], got 16");
  grouped.patchSize = 128;
  grouped.border = "wrap";
  EXPECT_EQ(errorOf([&] { grouped.check(); }), "border must be one of skip, pad, got 'wrap'");
}

// The import's record holds the fields of its kind only, in the order it always had, and reads back.
TEST(LabelImportOptionsTable, TheRecordHoldsTheFieldsOfItsKind) {
  LabelImportOptions folder;
  folder.imageFolder = "/data/if";
  EXPECT_EQ(folder.toJson().dump(), R"({"encoding":"jpg","imagefolder":"/data/if","group_by":""})");
  LabelImportOptions coral;
  coral.coralnet = "/a.csv";
  coral.images = "/img";
  coral.patchSize = 64;
  coral.border = "pad";
  coral.encoding = "png";
  EXPECT_EQ(coral.toJson().dump(), R"({"encoding":"png","coralnet":"/a.csv","images":"/img","patch_size":64,"border":"pad"})");
  LabelImportOptions viame;
  viame.viame = "/t.csv";
  viame.media = "/v.mp4";
  EXPECT_EQ(viame.toJson().dump(), R"({"encoding":"jpg","viame":"/t.csv","media":"/v.mp4"})");
  LabelImportOptions biigle;
  biigle.biigle = "/r.csv";
  biigle.media = "/imgs";
  EXPECT_EQ(biigle.toJson().dump(), R"({"encoding":"jpg","biigle":"/r.csv","media":"/imgs"})");
  const LabelImportOptions back = LabelImportOptions::table().fromJson(coral.toJson());
  EXPECT_EQ(back.toJson().dump(), coral.toJson().dump());
  EXPECT_EQ(back.kind(), "coralnet");
  EXPECT_EQ(biigle.kind(), "biigle");
}

}  // namespace
}  // namespace reef
