#include "core/project/synth_project.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <tuple>

#include "core/project/curation.h"
#include "core/project/export.h"
#include "core/project/project.h"
#include "core/store/database.h"
#include "core/util/error.h"
#include "core/util/fileio.h"
#include "core/util/job.h"

namespace reef {

namespace {

// SplitMix64 with our own uniform/normal, so a seed gives the same project on every platform.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : m_state(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (m_state += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }  // [0,1)
  int below(int n) { return static_cast<int>(next() % static_cast<std::uint64_t>(n)); }
  double normal() {
    if (m_haveSpare) {
      m_haveSpare = false;
      return m_spare;
    }
    double u = 0;
    while (u <= 1e-300) u = uniform();
    double v = uniform();
    double r = std::sqrt(-2.0 * std::log(u));
    m_spare = r * std::sin(2 * M_PI * v);
    m_haveSpare = true;
    return r * std::cos(2 * M_PI * v);
  }

 private:
  std::uint64_t m_state;
  bool m_haveSpare = false;
  double m_spare = 0;
};

constexpr int kPatch = 128;
constexpr int kWidth = 1280, kHeight = 720;
constexpr int kVariants = 3;  // base images per (cluster, class)

// Colour of a class (BGR): well-separated hues for the first six, then hashed.
cv::Vec3b classColour(int c) {
  static const cv::Vec3b kColours[] = {{80, 110, 235}, {150, 205, 225}, {70, 170, 60},
                                       {60, 200, 230}, {120, 120, 120}, {200, 120, 40}};
  if (c < 6) return kColours[c];
  Rng r(static_cast<std::uint64_t>(c) * 7919u);
  return {static_cast<unsigned char>(40 + r.below(200)), static_cast<unsigned char>(40 + r.below(200)),
          static_cast<unsigned char>(40 + r.below(200))};
}

struct Texture {
  double angle = 0, freq = 4, secondFreq = 0, contrast = 0.35;
  int spots = 0;
  std::uint64_t spotSeed = 0;
};

Texture clusterTexture(std::uint64_t seed, int cluster) {
  Rng r(seed * 1000003ULL + static_cast<std::uint64_t>(cluster) * 2654435761ULL + 17);
  Texture t;
  t.angle = r.uniform() * M_PI;
  t.freq = 2 + r.uniform() * 6;
  t.secondFreq = r.uniform() < 0.5 ? 0 : 1 + r.uniform() * 3;
  t.contrast = 0.2 + r.uniform() * 0.3;
  t.spots = r.below(5);
  t.spotSeed = r.next();
  return t;
}

// A smooth procedural patch: class colour, cluster texture, variant phase. Smooth images keep the
// JPEGs small.
std::vector<unsigned char> encodePatch(const Texture& t, int cls, int variant) {
  cv::Mat img(kPatch, kPatch, CV_8UC3);
  const cv::Vec3b base = classColour(cls);
  const double phase = variant * 1.3;
  const double ca = std::cos(t.angle), sa = std::sin(t.angle);
  const double k = 2 * M_PI * t.freq / kPatch, k2 = 2 * M_PI * t.secondFreq / kPatch;
  for (int y = 0; y < kPatch; ++y) {
    auto* row = img.ptr<cv::Vec3b>(y);
    for (int x = 0; x < kPatch; ++x) {
      double u = x * ca + y * sa, v = -x * sa + y * ca;
      double s = std::sin(k * u + phase);
      if (t.secondFreq > 0) s = 0.7 * s + 0.3 * std::sin(k2 * v - phase);
      double g = 1.0 + t.contrast * s + 0.04 * variant - 0.04;
      for (int ch = 0; ch < 3; ++ch) row[x][ch] = cv::saturate_cast<unsigned char>(base[ch] * g);
    }
  }
  Rng r(t.spotSeed + static_cast<std::uint64_t>(variant));
  for (int i = 0; i < t.spots; ++i) {
    cv::Point c(r.below(kPatch), r.below(kPatch));
    int radius = 6 + r.below(14);
    cv::Scalar col(base[0] * 0.45, base[1] * 0.45, base[2] * 0.45);
    cv::circle(img, c, radius, col, cv::FILLED, cv::LINE_AA);
  }
  std::vector<unsigned char> bytes;
  REEF_CHECK(cv::imencode(".jpg", img, bytes, {cv::IMWRITE_JPEG_QUALITY, 60}), "synthetic project: cannot encode a JPEG");
  return bytes;
}

void removeProjectFiles(const std::string& path) {
  for (const char* suffix : {"", "-wal", "-shm", "-journal"}) ::unlink((path + suffix).c_str());
}

}  // namespace

std::vector<std::string> synthClassNames(int classes) {
  static const char* kNames[] = {"coral", "sand", "algae", "sponge", "rock", "water"};
  std::vector<std::string> names;
  for (int c = 0; c < classes; ++c) names.push_back(c < 6 ? kNames[c] : "class_" + std::to_string(c + 1));
  return names;
}

const OptionTable<SynthProjectOptions>& SynthProjectOptions::table() {
  using O = SynthProjectOptions;
  static const OptionTable<O> t =
      OptionTable<O>()
          .integer("sequences", &O::sequences, "number of sequences", 1, kOptionUnbounded)
          .integer("clusters", &O::clusters, "number of clusters", 1, kOptionUnbounded)
          .metavar("K")
          .also([](const O& o) -> std::string {
            return o.clusters > o.sequences ? "must be at most the number of sequences (" +
                                                  std::to_string(o.sequences) + "), got " + std::to_string(o.clusters)
                                            : "";
          })
          .uint64("seed", &O::seed, "random seed (same seed, same project)")
          .metavar("S")
          .integer("classes", &O::classes, "hidden true classes", 1, 100)
          .metavar("C")
          .integer("dims", &O::dims, "embedding length", 2, 4096)
          .real("impurity", &O::impurity, "fraction of sequences whose true class differs from their cluster's", 0,
                0.5, false, true)
          .real("ambiguous", &O::ambiguous, "fraction of clusters whose centre leans toward another class", 0, 1,
                false, false)
          .integer("batch", &O::batch, "sequences per transaction", 1, kOptionUnbounded)
          .notStored()
          .cliFlag("");
  return t;
}

void SynthProjectOptions::check() const { table().check(*this); }

Json SynthProjectOptions::toJson() const { return table().toJson(*this); }

Json SynthProjectReport::toJson() const {
  return Json::object()
      .set("path", path)
      .set("labels", labelsPath)
      .set("sequences", sequences)
      .set("patches", patches)
      .set("clusters", clusters)
      .set("classes", classes)
      .set("embeddings", embeddings)
      .set("model_id", modelId)
      .set("clustering_id", clusteringId)
      .set("image_bytes", imageBytes)
      .set("distinct_images", distinctImages)
      .set("mean_image_bytes", patches ? static_cast<double>(imageBytes) / static_cast<double>(patches) : 0.0)
      .set("seconds", seconds);
}

SynthProjectReport generateProject(const std::string& path, std::int64_t sequences, int clusters, std::uint64_t seed,
                                   JobContext& ctx) {
  SynthProjectOptions o;
  o.sequences = sequences;
  o.clusters = clusters;
  o.seed = seed;
  return generateProject(path, o, ctx);
}

SynthProjectReport generateProject(const std::string& path, const SynthProjectOptions& o, JobContext& ctx) {
  o.check();
  const auto t0 = std::chrono::steady_clock::now();
  const std::string labelsPath = path + ".labels.csv";
  REEF_CHECK(!pathExists(path), path, ": already exists; the synthetic project needs a new file");
  auto project = Project::create(path);
  SynthProjectReport report;
  report.path = path;
  report.labelsPath = labelsPath;
  try {
    Database& db = project->db();
    Rng rng(o.seed ^ 0x5eedf00dULL);
    const int K = o.clusters, C = o.classes, D = o.dims;
    const std::int64_t N = o.sequences;
    const auto names = synthClassNames(C);

    // Class centres: a shared component plus a class-specific one (classes are alike, as reef
    // textures are), unit length.
    std::vector<double> common(static_cast<size_t>(D));
    for (auto& v : common) v = rng.normal();
    std::vector<std::vector<double>> classCentre(static_cast<size_t>(C), std::vector<double>(static_cast<size_t>(D)));
    for (auto& c : classCentre) {
      double n2 = 0;
      for (int d = 0; d < D; ++d) {
        c[static_cast<size_t>(d)] = 0.8 * common[static_cast<size_t>(d)] + rng.normal();
        n2 += c[static_cast<size_t>(d)] * c[static_cast<size_t>(d)];
      }
      for (auto& v : c) v /= std::sqrt(n2);
    }
    // Clusters: a true class (every class has at least one cluster), a centre near it (some lean
    // toward another class), a size weight.
    std::vector<int> clusterClass(static_cast<size_t>(K));
    std::vector<std::vector<float>> centre(static_cast<size_t>(K), std::vector<float>(static_cast<size_t>(D)));
    std::vector<double> weight(static_cast<size_t>(K));
    const double spread = 0.55 / std::sqrt(static_cast<double>(D));
    for (int k = 0; k < K; ++k) {
      int cls = k < C ? k : rng.below(C);
      clusterClass[static_cast<size_t>(k)] = cls;
      double lean = 0;
      int other = (cls + 1 + rng.below(std::max(1, C - 1))) % C;
      if (C > 1 && rng.uniform() < o.ambiguous) lean = 0.2 + 0.55 * rng.uniform();
      for (int d = 0; d < D; ++d) {
        double v = (1 - lean) * classCentre[static_cast<size_t>(cls)][static_cast<size_t>(d)] +
                   lean * classCentre[static_cast<size_t>(other)][static_cast<size_t>(d)] + spread * rng.normal();
        centre[static_cast<size_t>(k)][static_cast<size_t>(d)] = static_cast<float>(v);
      }
      weight[static_cast<size_t>(k)] = std::exp(0.9 * rng.normal());
    }
    // Sequence -> cluster: one per cluster first (no empty cluster), the rest by weight.
    std::vector<double> cumulative(static_cast<size_t>(K));
    double acc = 0;
    for (int k = 0; k < K; ++k) cumulative[static_cast<size_t>(k)] = (acc += weight[static_cast<size_t>(k)]);
    std::vector<int> seqCluster(static_cast<size_t>(N));
    for (std::int64_t i = 0; i < N; ++i) {
      if (i < K) {
        seqCluster[static_cast<size_t>(i)] = static_cast<int>(i);
      } else {
        double u = rng.uniform() * acc;
        auto it = std::upper_bound(cumulative.begin(), cumulative.end(), u);
        seqCluster[static_cast<size_t>(i)] = std::min(K - 1, static_cast<int>(it - cumulative.begin()));
      }
    }
    // Shuffle so that cluster sizes do not follow sequence ids (Fisher-Yates).
    for (std::int64_t i = N - 1; i > 0; --i) {
      std::int64_t j = static_cast<std::int64_t>(rng.next() % static_cast<std::uint64_t>(i + 1));
      std::swap(seqCluster[static_cast<size_t>(i)], seqCluster[static_cast<size_t>(j)]);
    }

    const std::int64_t frameCount = std::max<std::int64_t>(100, N / 8 + 10);
    std::int64_t sourceId = 0, modelId = 0;
    {
      Transaction tx(db);
      auto& s = db.prepare(
          "INSERT INTO sources(path, kind, width, height, fps, frame_count, frames_read, frames_sampled, params) "
          "VALUES (?, 'video', ?, ?, 10, ?, ?, ?, ?)");
      s.bind(1, "synthetic://reef?seed=" + std::to_string(o.seed))
          .bind(2, kWidth)
          .bind(3, kHeight)
          .bind(4, frameCount)
          .bind(5, frameCount)
          .bind(6, frameCount)
          .bind(7, o.toJson().set("generator", "synth-project").dump())
          .run();
      sourceId = db.lastInsertId();
      auto& m = db.prepare("INSERT INTO models(name, backend, params) VALUES ('synthetic', 'synthetic', ?)");
      m.bind(1, Json::object().set("dims", D).set("seed", static_cast<std::int64_t>(o.seed)).dump()).run();
      modelId = db.lastInsertId();
      tx.commit();
    }

    // Encoded images, made on first use: (cluster, class, variant) -> bytes.
    std::map<std::tuple<int, int, int>, std::vector<unsigned char>> images;
    auto imageFor = [&](int cluster, int cls, int variant) -> const std::vector<unsigned char>& {
      auto key = std::make_tuple(cluster, cls, variant);
      auto it = images.find(key);
      if (it == images.end()) it = images.emplace(key, encodePatch(clusterTexture(o.seed, cluster), cls, variant)).first;
      return it->second;
    };

    std::vector<std::int64_t> seqIds;
    seqIds.reserve(static_cast<size_t>(N));
    std::vector<int> trueClass(static_cast<size_t>(N));
    std::vector<float> emb(static_cast<size_t>(D));
    const double noise = 0.35 / std::sqrt(static_cast<double>(D));
    auto& insSeq = db.prepare("INSERT INTO sequences(source_id, kind, first_frame, last_frame, length) VALUES (?, 'tracked', ?, ?, ?)");
    auto& insPatch = db.prepare(
        "INSERT INTO patches(sequence_id, ord, frame_index, x, y, w, h, encoding, image) VALUES (?, ?, ?, ?, ?, ?, ?, 'jpg', ?)");
    auto& insEmb = db.prepare("INSERT INTO embeddings(sequence_id, model_id, rows, cols, data) VALUES (?, ?, 1, ?, ?)");
    for (std::int64_t start = 0; start < N; start += o.batch) {
      ctx.checkCancelled();
      ctx.report(start, N, "generating sequences");
      const std::int64_t end = std::min<std::int64_t>(N, start + o.batch);
      Transaction tx(db);
      for (std::int64_t i = start; i < end; ++i) {
        const int k = seqCluster[static_cast<size_t>(i)];
        int cls = clusterClass[static_cast<size_t>(k)];
        if (C > 1 && rng.uniform() < o.impurity) cls = (cls + 1 + rng.below(C - 1)) % C;
        trueClass[static_cast<size_t>(i)] = cls;
        const int len = 2 + rng.below(3);
        const std::int64_t first = static_cast<std::int64_t>(rng.next() % static_cast<std::uint64_t>(frameCount - len));
        insSeq.bind(1, sourceId).bind(2, first).bind(3, first + len - 1).bind(4, len).run();
        const std::int64_t seqId = db.lastInsertId();
        seqIds.push_back(seqId);
        int x = rng.below(kWidth - kPatch - 40), y = rng.below(kHeight - kPatch - 40);
        const int variant0 = rng.below(kVariants);
        for (int p = 0; p < len; ++p) {
          const auto& bytes = imageFor(k, cls, (variant0 + p) % kVariants);
          insPatch.bind(1, seqId).bind(2, p).bind(3, first + p).bind(4, x).bind(5, y).bind(6, kPatch).bind(7, kPatch)
              .bindBlob(8, bytes.data(), bytes.size())
              .run();
          report.imageBytes += static_cast<std::int64_t>(bytes.size());
          ++report.patches;
          x += rng.below(9);
          y += rng.below(9);
        }
        for (int d = 0; d < D; ++d)
          emb[static_cast<size_t>(d)] = centre[static_cast<size_t>(k)][static_cast<size_t>(d)] + static_cast<float>(noise * rng.normal());
        insEmb.bind(1, seqId).bind(2, modelId).bind(3, D).bindBlob(4, emb.data(), emb.size() * sizeof(float)).run();
      }
      tx.commit();
    }
    ctx.report(N, N, "saving the clustering");
    ctx.checkCancelled();
    std::vector<int> labels(seqCluster.begin(), seqCluster.end());
    report.clusteringId = saveClustering(*project, modelId,
                                         Json::object().set("method", "synthetic").set("k", K).set("seed", static_cast<std::int64_t>(o.seed)),
                                         seqIds, labels, {});
    // Ground truth next to the project.
    std::string csv = "sequence_id,class\n";
    csv.reserve(static_cast<size_t>(N) * 14 + 32);
    for (std::int64_t i = 0; i < N; ++i) {
      csv += std::to_string(seqIds[static_cast<size_t>(i)]);
      csv += ',';
      csv += csvField(names[static_cast<size_t>(trueClass[static_cast<size_t>(i)])]);
      csv += '\n';
    }
    writeFileAtomic(labelsPath, csv);
    report.sequences = N;
    report.clusters = K;
    report.classes = C;
    report.embeddings = N;
    report.modelId = modelId;
    report.distinctImages = static_cast<std::int64_t>(images.size());
  } catch (...) {
    project.reset();
    removeProjectFiles(path);
    ::unlink(labelsPath.c_str());
    throw;
  }
  project.reset();  // closes the connection (checkpoints the WAL)
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return report;
}

}  // namespace reef
