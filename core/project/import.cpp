#include "core/project/import.h"

#include <opencv2/imgcodecs.hpp>

#include <climits>
#include <cstdlib>

#include "core/project/project.h"
#include "core/store/database.h"
#include "core/util/error.h"
#include "core/util/job.h"

namespace reef {

const OptionTable<ImportOptions>& ImportOptions::table() {
  using O = ImportOptions;
  static const OptionTable<O> t =
      OptionTable<O>()
          .nest(&O::frames, FrameSourceOptions::table())
          .nest(&O::track, TrackOptions::table())
          .text("encoding", &O::encoding, "patch image encoding: jpg (quality 95) or png", {"jpg", "png"})
          .metavar("E")
          .flag("replace", &O::replace, "track a source again that the project already has")
          .notStored();
  return t;
}

void ImportOptions::check() const { table().check(*this); }

Json ImportOptions::toJson() const { return table().toJson(*this); }

Json ImportReport::toJson() const {
  Json hist = Json::object();
  for (auto& [len, count] : stats.lengthHistogram) hist.set(std::to_string(len), count);
  Json j = Json::object()
               .set("path", path)
               .set("skipped", skipped)
               .set("replaced", replaced)
               .set("source_id", sourceId)
               .set("kind", sourceKindName(info.kind))
               .set("width", info.width)
               .set("height", info.height)
               .set("fps", info.fps)
               .set("frame_count", info.frameCount)
               .set("frames_read", stats.framesRead)
               .set("frames_sampled", stats.framesSampled)
               .set("sequences", stats.sequences)
               .set("random_sequences", stats.randomSequences)
               .set("patches", stats.patches)
               .set("length_histogram", hist)
               .set("seconds", stats.seconds)
               .set("truncated", truncated);
  double videoSeconds = info.fps > 0 ? static_cast<double>(stats.framesRead) / info.fps : 0;
  j.set("x_real_time", stats.seconds > 0 ? videoSeconds / stats.seconds : 0.0);
  j.set("sampled_fps", stats.seconds > 0 ? static_cast<double>(stats.framesSampled) / stats.seconds : 0.0);
  return j;
}

std::string canonicalSourcePath(const std::string& path) {
  char buf[PATH_MAX];
  if (::realpath(path.c_str(), buf)) return buf;
  return path;
}

ImportReport importSource(Project& project, const std::string& path, const ImportOptions& options,
                          JobContext& ctx) {
  options.check();
  Database& db = project.db();
  ImportReport report;
  report.path = canonicalSourcePath(path);

  std::int64_t existing = 0;
  {
    auto& q = db.prepare("SELECT id FROM sources WHERE path = ?");
    q.bind(1, report.path);
    if (q.step()) existing = q.int64(0);
    q.reset();
  }
  if (existing && !options.replace) {
    report.skipped = true;
    report.sourceId = existing;
    ctx.note(report.path + ": already in the project (replacing it tracks it again); nothing changed");
    return report;
  }

  // Opening checks the file (missing, corrupt, too small) before anything is written.
  FrameSource source(path, options.frames);
  report.info = source.info();
  report.info.path = report.path;

  const std::vector<int> jpgParams = {cv::IMWRITE_JPEG_QUALITY, 95};
  const std::string ext = options.encoding == "png" ? ".png" : ".jpg";

  Transaction tx(db);
  if (existing) {
    auto& del = db.prepare("DELETE FROM sources WHERE id = ?");
    del.bind(1, existing).run();
    report.replaced = true;
  }
  auto& insSource = db.prepare(
      "INSERT INTO sources(path, kind, width, height, fps, frame_count, params) VALUES (?, ?, ?, ?, ?, ?, ?)");
  insSource.bind(1, report.path)
      .bind(2, sourceKindName(report.info.kind))
      .bind(3, report.info.width)
      .bind(4, report.info.height)
      .bind(5, report.info.fps)
      .bind(6, report.info.frameCount)
      .bind(7, options.toJson().dump())
      .run();
  const std::int64_t sourceId = db.lastInsertId();
  report.sourceId = sourceId;

  auto& insSeq = db.prepare(
      "INSERT INTO sequences(source_id, kind, first_frame, last_frame, length) VALUES (?, ?, ?, ?, ?)");
  auto& insPatch = db.prepare(
      "INSERT INTO patches(sequence_id, ord, frame_index, x, y, w, h, encoding, image) "
      "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)");
  std::vector<unsigned char> encoded;
  auto sink = [&](PatchSequence&& seq) {
    if (seq.patches.empty()) return;
    insSeq.bind(1, sourceId)
        .bind(2, seq.kind == PatchSequence::Kind::Random ? "random" : "tracked")
        .bind(3, seq.patches.front().frameIndex)
        .bind(4, seq.patches.back().frameIndex)
        .bind(5, static_cast<std::int64_t>(seq.patches.size()))
        .run();
    const std::int64_t seqId = db.lastInsertId();
    for (size_t i = 0; i < seq.patches.size(); ++i) {
      const auto& p = seq.patches[i];
      encoded.clear();
      REEF_CHECK(cv::imencode(ext, p.image, encoded, options.encoding == "png" ? std::vector<int>{} : jpgParams),
                 "cannot encode a patch as ", options.encoding);
      insPatch.bind(1, seqId)
          .bind(2, static_cast<std::int64_t>(i))
          .bind(3, p.frameIndex)
          .bind(4, p.box.x)
          .bind(5, p.box.y)
          .bind(6, p.box.width)
          .bind(7, p.box.height)
          .bind(8, options.encoding)
          .bindBlob(9, encoded.data(), encoded.size())
          .run();
    }
  };
  report.stats = trackSource(source, options.track, sink, ctx);
  report.truncated = source.truncated();
  report.info.frameCount = source.info().frameCount;
  REEF_CHECK(report.stats.framesSampled > 0, path, ": no frame could be read");
  // A cut file would give a source that silently lacks most of its footage: refuse it whole.
  REEF_CHECK(!report.truncated, path, ": the video is truncated (it ends after ", source.framesRead(), " of the ",
             source.claimedFrameCount(), " frames its header claims); nothing was imported");
  auto& upd = db.prepare("UPDATE sources SET frames_read = ?, frames_sampled = ?, frame_count = ? WHERE id = ?");
  upd.bind(1, report.stats.framesRead)
      .bind(2, report.stats.framesSampled)
      .bind(3, report.info.frameCount)
      .bind(4, sourceId)
      .run();
  tx.commit();
  return report;
}

}  // namespace reef
