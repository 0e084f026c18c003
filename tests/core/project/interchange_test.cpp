// Interchange with CoralNet, VIAME (DIVE) and BIIGLE (core/project/interchange.h, export.h,
// label_import.h): files written here from the formats' documentation parse as documented; a
// tracked project exported to each format and imported into a new project gives the same labels
// (same boxes on the same frames, tracks kept whole); malformed rows are refused with their line
// number and nothing stored.

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <cstdlib>
#include <map>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include "core/project/curation.h"
#include "core/project/demo.h"
#include "core/project/export.h"
#include "core/project/frames.h"
#include "core/video/frame_source.h"
#include "core/project/import.h"
#include "core/project/interchange.h"
#include "core/project/label_import.h"
#include "core/project/project.h"
#include "core/store/database.h"
#include "core/util/csv.h"
#include "core/util/error.h"
#include "core/util/fileio.h"
#include "core/util/job.h"
#include "tests/common/curation_fixture.h"
#include "tests/common/error_of.h"
#include "tests/common/temp_dir.h"

namespace reef {
namespace {

// --- the formats as documented ---------------------------------------------------------------

// A DIVE-style VIAME CSV: the header and metadata lines, a track over three frames whose
// detections carry two species each (fish wins on summed confidence), attributes after the pairs,
// a one-detection track, and a track without any species.
const char* kDiveCsv =
    "# 1: Detection or Track-id,2: Video or Image Identifier,3: Unique Frame Identifier,4-7: Img-bbox(TL_x,TL_y,BR_x,"
    "BR_y),8: Detection or Length Confidence,9: Target Length (0 or -1 if invalid),10-11+: Repeated Species,Confidence "
    "Pairs or Attributes\n"
    "# metadata,fps: 5,\"exported_by: \"\"dive:python\"\"\"\n"
    "0,frame_000.png,0,10,20,50,60,0.9,-1,fish,0.8,rock,0.3,(atr) occluded false\n"
    "0,frame_001.png,1,12.4,21.6,52,61,0.8,-1,rock,0.5,fish,0.7\n"
    "0,frame_002.png,2,14,22,54,62,0.9,-1,fish,0.9\n"
    "7,frame_001.png,1,100,100,140.5,150,1,-1,\"coral, brain\",1.0,(trk-atr) reviewed true\n"
    "9,frame_002.png,2,0,0,10,10,0.5,-1\n";

TEST(Interchange, ViameCsvAsDiveWritesIt) {
  const InterchangeFile f = parseViameCsv(kDiveCsv, "dive.csv");
  EXPECT_EQ(f.rows, 5);
  EXPECT_DOUBLE_EQ(f.fps, 5.0);
  EXPECT_EQ(f.unlabelledTracks, 1);
  ASSERT_EQ(f.tracks.size(), 2u);
  EXPECT_EQ(f.tracks[0].id, "0");
  EXPECT_EQ(f.tracks[0].label, "fish");  // 0.8 + 0.7 + 0.9 against rock 0.3 + 0.5
  ASSERT_EQ(f.tracks[0].boxes.size(), 3u);
  EXPECT_EQ(f.tracks[0].boxes[1].frame, 1);
  EXPECT_EQ(f.tracks[0].boxes[1].image, "frame_001.png");
  EXPECT_EQ(f.tracks[0].boxes[1].box, cv::Rect(12, 22, 40, 39));  // rounded corners (12.4, 21.6) - (52, 61)
  EXPECT_EQ(f.tracks[0].boxes[1].line, 4);
  EXPECT_EQ(f.tracks[1].label, "coral, brain");
  EXPECT_EQ(f.tracks[1].boxes[0].box, cv::Rect(100, 100, 41, 50));
}

TEST(Interchange, ViameMalformedRowsNameTheirLine) {
  const std::string head = std::string(kViameHeader) + "\n";
  EXPECT_NE(errorOf([&] { parseViameCsv(head + "0,a.png,0,1,2,3,4,1,-1,x,1\n1,a.png,0,x,2,3,4,1,-1,y,1\n", "v.csv"); })
                .find("v.csv:3: TL_x 'x' is not a number"),
            std::string::npos);
  EXPECT_NE(errorOf([&] { parseViameCsv(head + "0,a.png,0,1,2,3,4\n", "v.csv"); }).find("v.csv:2: 7 fields"),
            std::string::npos);
  EXPECT_NE(errorOf([&] { parseViameCsv(head + "0,a.png,0,5,5,3,4,1,-1,x,1\n", "v.csv"); }).find("v.csv:2: the box"),
            std::string::npos);
  EXPECT_NE(errorOf([&] { parseViameCsv(head + "0,a.png,0,1,2,3,4,1,-1,fish\n", "v.csv"); })
                .find("v.csv:2: species 'fish' has no confidence"),
            std::string::npos);
  EXPECT_NE(errorOf([&] { parseViameCsv(head + "0,a.png,-3,1,2,3,4,1,-1,x,1\n", "v.csv"); }).find("v.csv:2: frame id"),
            std::string::npos);
  EXPECT_NE(errorOf([&] { parseViameCsv(head + "t1,a.png,0,1,2,3,4,1,-1,x,1\n", "v.csv"); }).find("v.csv:2: track id"),
            std::string::npos);
}

// A BIIGLE video annotation report: a rectangle with three key frames and a gap (null), a
// second label of the same annotation, a circle, and a point (skipped).
std::string biigleVideoReport() {
  return std::string(kBiigleVideoHeader) + "\n" +
         "1,11,Fish,Animalia > Fish,3,Joe,User,8,dive.mp4,5,Rectangle,\"[[10,20,50,20,50,60,10,60],[],[12,22,52,22,52,62,12,62]]\","
         "\"[0.0,null,2.5]\",41,2026-01-01 10:00:00,\"{\"\"size\"\":1000}\"\n"
         "2,12,Coral,Coral,3,Joe,User,8,dive.mp4,5,Rectangle,\"[[10,20,50,20,50,60,10,60],[],[12,22,52,22,52,62,12,62]]\","
         "\"[0.0,null,2.5]\",41,2026-01-01 10:00:00,{}\n"
         "3,12,Coral,Coral,3,Joe,User,8,dive.mp4,4,Circle,\"[[100,80,15]]\",\"[1.0]\",42,2026-01-01 10:00:00,{}\n"
         "4,13,Sand,Sand,3,Joe,User,8,dive.mp4,1,Point,\"[[5,5]]\",\"[1.0]\",43,2026-01-01 10:00:00,{}\n";
}

TEST(Interchange, BiigleVideoReportAsDocumented) {
  const InterchangeFile f = parseBiigleCsv(biigleVideoReport(), "biigle.csv");
  EXPECT_TRUE(f.video);
  EXPECT_EQ(f.rows, 4);
  EXPECT_EQ(f.extraLabels, 1);
  EXPECT_EQ(f.skippedShapes, 1);
  ASSERT_EQ(f.tracks.size(), 2u);
  EXPECT_EQ(f.tracks[0].label, "Fish");
  ASSERT_EQ(f.tracks[0].boxes.size(), 2u);  // the gap is no key frame
  EXPECT_EQ(f.tracks[0].boxes[0].box, cv::Rect(10, 20, 40, 40));
  EXPECT_DOUBLE_EQ(f.tracks[0].boxes[1].seconds, 2.5);
  EXPECT_EQ(f.tracks[0].boxes[1].image, "dive.mp4");
  EXPECT_EQ(f.tracks[1].label, "Coral");
  EXPECT_EQ(f.tracks[1].boxes[0].box, cv::Rect(85, 65, 30, 30));
}

TEST(Interchange, BiigleImageReportAndMalformedRows) {
  const std::string image = std::string(kBiigleImageHeader) + "\n" +
                            "1,11,Fish,Fish,3,Joe,User,5,img_1.jpg,5,Rectangle,\"[30,10,70,10,70,40,30,40]\",{},90,2026-01-01\n";
  const InterchangeFile f = parseBiigleCsv(image, "img.csv");
  EXPECT_FALSE(f.video);
  ASSERT_EQ(f.tracks.size(), 1u);
  EXPECT_EQ(f.tracks[0].boxes[0].image, "img_1.jpg");
  EXPECT_EQ(f.tracks[0].boxes[0].box, cv::Rect(30, 10, 40, 30));
  const std::string head = std::string(kBiigleVideoHeader) + "\n";
  EXPECT_NE(errorOf([&] {
              parseBiigleCsv(head + "1,11,Fish,Fish,3,J,U,8,v.mp4,5,Rectangle,\"[[1,2,3]]\",\"[0.0]\",41,x,{}\n", "b.csv");
            }).find("b.csv:2: a rectangle has 4 corners"),
            std::string::npos);
  EXPECT_NE(errorOf([&] {
              parseBiigleCsv(head + "1,11,Fish,Fish,3,J,U,8,v.mp4,5,Rectangle,\"[[1,2,3,4,5,6,7,8]\",\"[0.0]\",41,x,{}\n", "b.csv");
            }).find("b.csv:2"),
            std::string::npos);
  EXPECT_NE(errorOf([&] {
              parseBiigleCsv(head + "1,11,Fish,Fish,3,J,U,8,v.mp4,5,Rectangle,\"[[0,0,9,0,9,9,0,9]]\",\"[0.0,1.0]\",41,x,{}\n",
                             "b.csv");
            }).find("b.csv:2: frames (2 times) and points (1 key frames) differ"),
            std::string::npos);
  EXPECT_NE(errorOf([&] { parseBiigleCsv("label_name,points\nFish,[]\n", "b.csv"); }).find("b.csv:1: the header lacks"),
            std::string::npos);
}

// --- round trips through a tracked project ----------------------------------------------------

// (frame image or index, box) -> class, the label of every exported patch.
using LabelMap = std::map<std::tuple<std::string, int, int, int, int>, std::string>;

// The labels of a project's current clustering, keyed by (frame key, box); frameKey maps a
// patch's (source, frame index) to a name comparable across projects.
template <class FrameKey>
LabelMap labelsOf(Project& p, FrameKey frameKey, std::int64_t onlySource = 0) {
  LabelMap m;
  auto& q = p.db().prepare(
      "SELECT q.source_id, p.frame_index, p.x, p.y, p.w, p.h, k.name FROM cluster_members cm "
      "JOIN clusterings g ON g.id = cm.clustering_id AND g.is_current = 1 JOIN clusters c ON c.id = cm.cluster_id "
      "JOIN classes k ON k.id = c.class_id JOIN sequences q ON q.id = cm.sequence_id JOIN patches p ON p.sequence_id = q.id "
      "WHERE c.junk = 0");
  while (q.step()) {
    if (onlySource && q.int64(0) != onlySource) continue;
    m[{frameKey(q.int64(0), q.int64(1)), int(q.int64(2)), int(q.int64(3)), int(q.int64(4)), int(q.int64(5))}] = q.text(6);
  }
  q.reset();
  return m;
}

// Every sequence as its sorted list of (frame, box): tracks kept whole.
std::set<std::vector<std::tuple<std::int64_t, int, int, int, int>>> tracksOf(Project& p, std::int64_t source) {
  std::map<std::int64_t, std::vector<std::tuple<std::int64_t, int, int, int, int>>> bySeq;
  auto& q = p.db().prepare(
      "SELECT p.sequence_id, p.frame_index, p.x, p.y, p.w, p.h FROM patches p JOIN sequences q ON q.id = p.sequence_id "
      "JOIN cluster_members cm ON cm.sequence_id = q.id JOIN clusterings g ON g.id = cm.clustering_id AND g.is_current = 1 "
      "JOIN clusters c ON c.id = cm.cluster_id WHERE q.source_id = ? AND c.class_id IS NOT NULL AND c.junk = 0 "
      "ORDER BY p.sequence_id, p.ord");
  q.bind(1, source);
  while (q.step())
    bySeq[q.int64(0)].emplace_back(q.int64(1), int(q.int64(2)), int(q.int64(3)), int(q.int64(4)), int(q.int64(5)));
  q.reset();
  std::set<std::vector<std::tuple<std::int64_t, int, int, int, int>>> out;
  for (auto& kv : bySeq) out.insert(kv.second);
  return out;
}

class RoundTrip : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir = new TempDir();
    // A small synthetic reef, tracked, embedded (classic) and over-clustered.
    DemoOptions o;
    o.synth.frames = 24;
    o.synth.width = 320;
    o.synth.height = 240;
    SilentJobContext ctx;
    const DemoResult d = buildDemo(dir->path + "/demo", o, ctx);
    projectPath = d.projectPath;
    video = d.dataDir + "/reef.avi";
    // Three classes over the clusters (cluster i -> class i % 3), one cluster junk.
    auto p = Project::open(projectPath, OpenMode::ReadWrite);
    Curation cur(*p);
    std::vector<std::int64_t> classes;
    for (const char* name : {"Coral, branching", "Sand", "Rock \"bare\""}) {
      cur.createClass(name, "#808080");
      classes.push_back(cur.lastCreatedClass());
    }
    std::vector<std::int64_t> clusters;
    auto& q = p->db().prepare("SELECT id FROM clusters WHERE clustering_id = ? ORDER BY id");
    q.bind(1, cur.clusteringId());
    while (q.step()) clusters.push_back(q.int64(0));
    q.reset();
    ASSERT_GE(clusters.size(), 4u);
    for (std::size_t i = 0; i + 1 < clusters.size(); ++i) cur.assignClass({clusters[i]}, classes[i % 3]);
    cur.setJunk({clusters.back()}, true);
  }
  static void TearDownTestSuite() {
    delete dir;
    dir = nullptr;
  }
  static LabelMap sourceLabels() {
    auto p = Project::open(projectPath, OpenMode::ReadOnly);
    return labelsOf(*p, [](std::int64_t, std::int64_t f) { return std::to_string(f); });
  }
  std::unique_ptr<Project> fresh(const std::string& name) { return Project::create(dir->path + "/" + name + ".reef"); }
  static TempDir* dir;
  static std::string projectPath, video;
  SilentJobContext ctx;
};
TempDir* RoundTrip::dir = nullptr;
std::string RoundTrip::projectPath, RoundTrip::video;

TEST_F(RoundTrip, ViameExportThenImportGivesTheSameLabelsAndTracks) {
  const std::string out = dir->path + "/tracks.viame.csv";
  {
    auto p = Project::open(projectPath, OpenMode::ReadOnly);
    const ExportReport r = exportLabels(*p, ExportFormat::Viame, out, ctx);
    EXPECT_GT(r.patches, 20);
    EXPECT_EQ(r.files, std::vector<std::string>{out});
  }
  const std::string text = readFile(out);
  EXPECT_EQ(text.substr(0, std::string(kViameHeader).size()), kViameHeader);
  EXPECT_NE(text.find("\n# metadata,fps: 10,"), std::string::npos);
  EXPECT_NE(text.find(",\"Coral, branching\",1,(atr) cluster_id "), std::string::npos);
  auto q = fresh("viame");
  LabelImportOptions o;
  o.viame = out;
  o.media = video;
  const LabelImportReport r = importLabelledPatches(*q, o, ctx);
  EXPECT_EQ(r.kind, "viame");
  EXPECT_EQ(r.clipped, 0);
  const auto key = [](std::int64_t, std::int64_t f) { return std::to_string(f); };
  const LabelMap before = sourceLabels(), after = labelsOf(*q, key);
  EXPECT_EQ(before.size(), static_cast<std::size_t>(r.patches));
  EXPECT_EQ(after, before);
  auto p = Project::open(projectPath, OpenMode::ReadOnly);
  const std::int64_t src = p->db().queryInt("SELECT id FROM sources ORDER BY id LIMIT 1");
  EXPECT_EQ(tracksOf(*q, r.sourceId), tracksOf(*p, src));
  EXPECT_EQ(r.tracks, static_cast<std::int64_t>(tracksOf(*p, src).size()));
  // The patches are the video's pixels at those boxes.
  auto& s = q->db().prepare("SELECT id FROM patches ORDER BY id LIMIT 1");
  ASSERT_TRUE(s.step());
  const PatchLocation l = locatePatch(*q, s.int64(0));
  s.reset();
  EXPECT_EQ(sourceMediaPath(l.sourcePath), canonicalSourcePath(video));
  EXPECT_EQ(readSourceFrame(l.sourcePath, l.sourceKind, l.frameIndex)(l.box).size(), l.box.size());
}

TEST_F(RoundTrip, BiigleVideoExportThenImportGivesTheSameLabelsAndTracks) {
  const std::string out = dir->path + "/biigle.csv";
  {
    auto p = Project::open(projectPath, OpenMode::ReadOnly);
    exportLabels(*p, ExportFormat::Biigle, out, ctx);
  }
  const auto records = csvRecords(readFile(out), out);
  ASSERT_GT(records.size(), 2u);
  EXPECT_EQ(records[0].second.size(), 16u);
  EXPECT_EQ(records[1].second[10], "Rectangle");
  EXPECT_EQ(records[1].second[8], "reef.avi");
  const Json frames = Json::parse(records[1].second[12]);
  EXPECT_EQ(frames.size(), Json::parse(records[1].second[11]).size());
  auto q = fresh("biigle");
  LabelImportOptions o;
  o.biigle = out;
  o.media = video;
  const LabelImportReport r = importLabelledPatches(*q, o, ctx);
  EXPECT_EQ(r.tracks, static_cast<std::int64_t>(records.size() - 1));
  const auto key = [](std::int64_t, std::int64_t f) { return std::to_string(f); };
  EXPECT_EQ(labelsOf(*q, key), sourceLabels());
  auto p = Project::open(projectPath, OpenMode::ReadOnly);
  EXPECT_EQ(tracksOf(*q, r.sourceId), tracksOf(*p, p->db().queryInt("SELECT id FROM sources ORDER BY id LIMIT 1")));
}

TEST_F(RoundTrip, CoralNetWithFramesAndSuggestionsThenImportGivesTheSameLabels) {
  const std::string out = dir->path + "/coralnet.csv", frames = dir->path + "/frames";
  ExportOptions eo;
  eo.withSuggestions = true;
  eo.framesDir = frames;
  ExportReport r;
  std::set<int> sizes;
  {
    auto p = Project::open(projectPath, OpenMode::ReadOnly);
    r = exportLabels(*p, ExportFormat::CoralNet, out, eo, ctx);
    auto& q = p->db().prepare("SELECT DISTINCT w FROM patches");
    while (q.step()) sizes.insert(static_cast<int>(q.int64(0)));
    q.reset();
  }
  ASSERT_EQ(sizes.size(), 1u) << "the tracker's patches share one size";
  EXPECT_EQ(r.files, (std::vector<std::string>{out, dir->path + "/coralnet_labelset.csv"}));
  EXPECT_EQ(r.framesWritten, r.images);
  EXPECT_EQ(static_cast<std::int64_t>(listImageNames(frames).size()), r.images);
  const auto records = csvRecords(readFile(out), out);
  ASSERT_EQ(records[0].second.size(), 14u);
  EXPECT_EQ(records[0].second[4], "Machine suggestion 1");
  EXPECT_EQ(records[0].second[13], "Machine confidence 5");
  int agree = 0;
  for (std::size_t i = 1; i < records.size(); ++i) {
    const auto& f = records[i].second;
    int sum = 0;
    for (int k = 9; k < 12; ++k) {  // three classes: three suggestions, two empty
      EXPECT_FALSE(f[static_cast<std::size_t>(k - 5)].empty());
      const int c = std::stoi(f[static_cast<std::size_t>(k)]);
      EXPECT_GE(c, 0);
      sum += c;
    }
    EXPECT_TRUE(f[7].empty() && f[12].empty());
    EXPECT_LE(sum, 100);
    agree += f[4] == f[3];
  }
  EXPECT_GT(agree, static_cast<int>(records.size() - 1) / 2) << "the first suggestion is mostly the label";
  EXPECT_EQ(readFile(dir->path + "/coralnet_labelset.csv").substr(0, 45), "\"Label ID\",\"Short Code\"\n1,\"Coral, branching\"\n");
  // Back in: the same points with the same labels, patches of the tracker's size on the frames.
  auto q = fresh("coralnet");
  LabelImportOptions o;
  o.coralnet = out;
  o.images = frames;
  o.patchSize = *sizes.begin();
  const LabelImportReport li = importLabelledPatches(*q, o, ctx);
  EXPECT_EQ(li.skippedBorder, 0);
  const std::vector<std::string> names = listImageNames(frames);
  const auto byName = [&](std::int64_t, std::int64_t f) { return names.at(static_cast<std::size_t>(f)); };
  char buf[32];
  const auto videoName = [&](std::int64_t, std::int64_t f) {
    std::snprintf(buf, sizeof buf, "reef_%06lld.png", static_cast<long long>(f));
    return std::string(buf);
  };
  auto p = Project::open(projectPath, OpenMode::ReadOnly);
  EXPECT_EQ(labelsOf(*q, byName), labelsOf(*p, videoName));
  // The frames written are the video's frames, losslessly.
  const cv::Mat written = cv::imread(frames + "/" + names[3], cv::IMREAD_COLOR);
  const std::int64_t frame = std::stoll(names[3].substr(5, 6));
  EXPECT_EQ(cv::norm(written, readSourceFrame(video, "video", frame), cv::NORM_INF), 0);
}

TEST_F(RoundTrip, BiigleImageReportOfAnImageFolderSourceRoundTrips) {
  // The CoralNet frames as an image-folder source (the CoralNet import of the test above makes one).
  const std::string out = dir->path + "/coralnet2.csv", frames = dir->path + "/frames2";
  ExportOptions eo;
  eo.framesDir = frames;
  {
    auto p = Project::open(projectPath, OpenMode::ReadOnly);
    exportLabels(*p, ExportFormat::CoralNet, out, eo, ctx);
  }
  auto a = fresh("images");
  LabelImportOptions o;
  o.coralnet = out;
  o.images = frames;
  o.patchSize = 32;
  importLabelledPatches(*a, o, ctx);
  const std::string report = dir->path + "/images.biigle.csv";
  exportLabels(*a, ExportFormat::Biigle, report, ctx);
  const auto records = csvRecords(readFile(report), report);
  ASSERT_GT(records.size(), 1u);
  EXPECT_EQ(records[0].second.size(), 15u);  // the image report
  EXPECT_EQ(records[0].second[8], "filename");
  auto b = fresh("images-back");
  LabelImportOptions back;
  back.biigle = report;
  back.media = frames;
  const LabelImportReport r = importLabelledPatches(*b, back, ctx);
  EXPECT_EQ(r.patches, static_cast<std::int64_t>(records.size() - 1));
  const auto key = [](std::int64_t, std::int64_t f) { return std::to_string(f); };
  EXPECT_EQ(labelsOf(*b, key), labelsOf(*a, key));
}

TEST_F(RoundTrip, HandWrittenDiveCsvOnTheVideoImports) {
  // DIVE's video export names frames by timestamp; the frame column places them.
  const std::string csv = dir->path + "/dive.csv";
  writeFileAtomic(csv, std::string(kViameHeader) + "\n# metadata,fps: 10\n" +
                           "1,00:00:00.000000,0,40,30,104,94,1,-1,Fish,0.9,Coral,0.2\n"
                           "1,00:00:00.100000,1,44,30,108,94,1,-1,Fish,0.8\n"
                           "2,00:00:00.500000,5,300,200,360,260,1,-1,Sponge,1\n"
                           "3,00:00:00.500000,5,10,10,30,30,1,-1\n");
  auto q = fresh("dive");
  LabelImportOptions o;
  o.viame = csv;
  o.media = video;
  const LabelImportReport r = importLabelledPatches(*q, o, ctx);
  EXPECT_EQ(r.tracks, 2);
  EXPECT_EQ(r.patches, 3);
  EXPECT_EQ(r.unlabelledTracks, 1);
  EXPECT_EQ(r.clipped, 1);  // 300..360 x 200..260 on a 320x240 frame
  EXPECT_EQ(r.perClass.at("Fish"), 2);
  EXPECT_EQ(q->db().queryInt("SELECT length FROM sequences WHERE id = (SELECT MIN(id) FROM sequences)"), 2);
  EXPECT_EQ(q->db().queryInt("SELECT w FROM patches WHERE frame_index = 5"), 20);
}

const std::vector<const char*> kTables = {
    "SELECT count(*) FROM sources", "SELECT count(*) FROM sequences", "SELECT count(*) FROM patches",
    "SELECT count(*) FROM classes", "SELECT id, is_current FROM clusterings ORDER BY id", "SELECT count(*) FROM clusters",
    "SELECT count(*) FROM cluster_members"};

TEST_F(RoundTrip, BadTrackFilesAreRefusedWithNothingStored) {
  auto q = fresh("bad");
  const std::string before = testing::tableSnapshot(*q, kTables);
  const std::string head = std::string(kViameHeader) + "\n";
  struct Case {
    std::string text, expect;
  };
  const std::vector<Case> cases = {
      {head + "1,,0,10,10,40,40,1,-1,Fish,1\n1,,1,10,10,bad,40,1,-1,Fish,1\n", "bad.csv:3: BR_x 'bad' is not a number"},
      {head + "1,,0,500,500,540,540,1,-1,Fish,1\n", "bad.csv:2: the box (500, 500, 40x40) is outside frame 0"},
      {head + "1,,9999,10,10,40,40,1,-1,Fish,1\n", "bad.csv:2: frame 9999 is past the end"},
      {head, "bad.csv: no labels at all"},
  };
  for (const auto& c : cases) {
    writeFileAtomic(dir->path + "/bad.csv", c.text);
    LabelImportOptions o;
    o.viame = dir->path + "/bad.csv";
    o.media = video;
    const std::string e = errorOf([&] { importLabelledPatches(*q, o, ctx); });
    EXPECT_NE(e.find(c.expect), std::string::npos) << e;
    EXPECT_EQ(testing::tableSnapshot(*q, kTables), before);
  }
  // A BIIGLE video report on a folder, and media that is not there.
  writeFileAtomic(dir->path + "/bad.csv", biigleVideoReport());
  LabelImportOptions o;
  o.biigle = dir->path + "/bad.csv";
  o.media = dir->path;
  EXPECT_NE(errorOf([&] { importLabelledPatches(*q, o, ctx); }).find("needs as its media the annotated video file"), std::string::npos);
  o.media = dir->path + "/nowhere.mp4";
  EXPECT_NE(errorOf([&] { importLabelledPatches(*q, o, ctx); }).find("no such video or image folder"), std::string::npos);
  o.media = video;  // on another video than the report's dive.mp4
  EXPECT_NE(errorOf([&] { importLabelledPatches(*q, o, ctx); }).find("every annotation is on another video"),
            std::string::npos);
  EXPECT_EQ(testing::tableSnapshot(*q, kTables), before);
  LabelImportOptions none;
  none.viame = dir->path + "/bad.csv";
  EXPECT_EQ(errorOf([&] { none.check(); }), "viame needs media (the video file or image folder the annotations are on)");
}


// --- real data: CoralNet's own export of the Sea-thru stills, out again and through VIAME ------

std::string sharedData(const std::string& rel) {
  const char* d = std::getenv("REEF_SHARED_DATA");
  if (!d) return "";
  const std::string p = std::string(d) + "/" + rel;
  return pathExists(p) ? p : "";
}

TEST(RealData, SeathruCoralNetPointsOutAgainAndThroughViame) {
  const std::string csv = sharedData("seathru_d3/sequence_annotations_coralnet.csv"),
                    images = sharedData("seathru_d3/sequence");
  if (csv.empty() || images.empty()) GTEST_SKIP() << "REEF_SHARED_DATA/seathru_d3 is absent";
  TempDir tmp("reef_interchange_real");
  SilentJobContext ctx;
  auto a = Project::create(tmp.path + "/a.reef");
  LabelImportOptions o;
  o.coralnet = csv;
  o.images = images;
  o.patchSize = 32;
  const LabelImportReport in = importLabelledPatches(*a, o, ctx);
  EXPECT_EQ(in.rowsRead, 8987);
  EXPECT_EQ(in.patches + in.skippedBorder, 8987);
  // CoralNet out: every imported point comes back with its image name, row, column and label.
  const std::string out = tmp.path + "/points.csv";
  const ExportReport r = exportLabels(*a, ExportFormat::CoralNet, out, ctx);
  EXPECT_EQ(r.patches, in.patches);
  std::multiset<std::tuple<std::string, long, long, std::string>> original, again;
  const auto src = csvRecords(readFile(csv), csv);
  const auto col = findColumns(src[0].second, {"name", "row", "column", "label"});
  for (std::size_t i = 1; i < src.size(); ++i) {
    const auto& f = src[i].second;
    const long row = std::stol(f[static_cast<std::size_t>(col[1])]), column = std::stol(f[static_cast<std::size_t>(col[2])]);
    original.emplace(f[static_cast<std::size_t>(col[0])], row, column, f[static_cast<std::size_t>(col[3])]);
  }
  const auto back = csvRecords(readFile(out), out);
  for (std::size_t i = 1; i < back.size(); ++i) {
    const auto& f = back[i].second;
    const auto t = std::make_tuple(f[0], std::stol(f[1]), std::stol(f[2]), f[3]);
    EXPECT_GT(original.count(t), 0u) << "not in CoralNet's file: " << f[0] << " row " << f[1] << " column " << f[2];
    again.insert(t);
  }
  EXPECT_EQ(again.size(), static_cast<std::size_t>(in.patches));
  // VIAME out and in on the same stills: the same labelled boxes.
  const std::string viame = tmp.path + "/points.viame.csv";
  exportLabels(*a, ExportFormat::Viame, viame, ctx);
  auto b = Project::create(tmp.path + "/b.reef");
  LabelImportOptions v;
  v.viame = viame;
  v.media = images;
  const LabelImportReport vin = importLabelledPatches(*b, v, ctx);
  EXPECT_EQ(vin.patches, in.patches);
  EXPECT_EQ(vin.perClass, in.perClass);
  const auto key = [](std::int64_t, std::int64_t f) { return std::to_string(f); };
  EXPECT_EQ(labelsOf(*b, key), labelsOf(*a, key));
}

}  // namespace
}  // namespace reef
