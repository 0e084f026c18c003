#include "core/embed/image_input.h"
#include "core/train/train_data.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include "core/embed/classic.h"
#include "core/store/database.h"
#include "core/util/error.h"
#include "core/util/options.h"

namespace reef {

namespace {

std::uint64_t splitmix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

template <typename T>
void shuffle(std::vector<T>& v, std::mt19937_64& rng) {
  for (std::size_t i = v.size(); i > 1; --i) std::swap(v[i - 1], v[uniformIndex(rng, i)]);
}

std::int64_t pickPatch(const TrainSequence& s, std::mt19937_64& rng) { return s.patches[uniformIndex(rng, s.patches.size())]; }

// Two different patches of one sequence (it has at least two).
std::pair<std::int64_t, std::int64_t> pickTwo(const TrainSequence& s, std::mt19937_64& rng) {
  const std::size_t a = uniformIndex(rng, s.patches.size());
  std::size_t b = uniformIndex(rng, s.patches.size() - 1);
  if (b >= a) ++b;
  return {s.patches[a], s.patches[b]};
}

// An anchor and a positive of one group (`members`, indices into data.sequences): two patches of one of
// its sequences when `need` is 1 (mode "sequences"), else patches of two different sequences of it.
std::pair<std::int64_t, std::int64_t> pickGroupPair(const TrainData& data, const std::vector<int>& members, std::size_t need,
                                                    std::mt19937_64& rng) {
  if (need == 1) {
    const auto& s = data.sequences[static_cast<std::size_t>(members[uniformIndex(rng, members.size())])];
    return pickTwo(s, rng);
  }
  const std::size_t a = uniformIndex(rng, members.size());
  std::size_t b = uniformIndex(rng, members.size() - 1);
  if (b >= a) ++b;
  const std::int64_t anchor = pickPatch(data.sequences[static_cast<std::size_t>(members[a])], rng);
  return {anchor, pickPatch(data.sequences[static_cast<std::size_t>(members[b])], rng)};
}

// Appends make(g) for the groups in turn, each round in a fresh random order, until `out` holds
// `count` items: every group gives one item before any gives a second.
template <typename T, typename Make>
void takeRoundRobin(const std::vector<std::int64_t>& groups, int count, std::mt19937_64& rng, std::vector<T>& out,
                    Make make) {
  std::vector<std::int64_t> order;
  while (static_cast<int>(out.size()) < count) {
    order = groups;
    shuffle(order, rng);
    for (std::int64_t g : order) {
      if (static_cast<int>(out.size()) >= count) break;
      out.push_back(make(g));
    }
  }
}

}  // namespace

std::mt19937_64 derivedRng(std::uint64_t seed, std::uint64_t stream, std::uint64_t epoch, std::uint64_t index) {
  std::uint64_t h = splitmix(seed);
  h = splitmix(h ^ (stream * 0x100000001b3ull));
  h = splitmix(h ^ (epoch + 0x51ed27ull));
  h = splitmix(h ^ index);
  return std::mt19937_64(h);
}

double uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * (1.0 / 9007199254740992.0); }

std::size_t uniformIndex(std::mt19937_64& rng, std::size_t n) {
  REEF_CHECK(n > 0, "internal: uniformIndex of 0");
  return static_cast<std::size_t>(uniform01(rng) * static_cast<double>(n)) % n;
}

Json TrainData::summary() const {
  std::int64_t patches = 0;
  for (const auto& s : sequences) patches += static_cast<std::int64_t>(s.patches.size());
  Json j = Json::object();
  j.set("mode", mode)
      .set("clustering_id", clusteringId)
      .set("sequences", static_cast<std::int64_t>(sequences.size()))
      .set("patches", patches)
      .set("train_sequences", static_cast<std::int64_t>(train.size()))
      .set("val_sequences", static_cast<std::int64_t>(val.size()))
      .set("dropped_at_split", static_cast<std::int64_t>(dropped.size()))
      .set("train_groups", static_cast<std::int64_t>(trainGroups.size()))
      .set("val_groups", static_cast<std::int64_t>(valGroups.size()))
      .set("train_negative_only", static_cast<std::int64_t>(trainNegatives.size()))
      .set("split", "per source: the last sequences by first frame go to validation, straddling ones dropped; "
                    "imported labelled patches by whole group");
  if (!notes.empty()) {
    Json n = Json::array();
    for (const auto& t : notes) n.push(t);
    j.set("notes", n);
  }
  return j;
}

TrainData loadTrainData(Database& db, const std::string& mode, double valFraction) {
  REEF_CHECK(mode == "weak" || mode == "clusters" || mode == "sequences", "unknown training mode '", mode,
             "' (weak, clusters or sequences)");
  REEF_CHECK(valFraction > 0 && valFraction < 1, "validation fraction must be in (0, 1), got ", valFraction);
  TrainData d;
  d.mode = mode;
  d.clusteringId = db.queryInt("SELECT id FROM clusterings WHERE is_current = 1 ORDER BY id DESC LIMIT 1");
  if (mode != "sequences" && d.clusteringId == 0)
    throw OptionError::relation({db.path() + ": no clustering to train from in " + mode +
                                     " mode; embed and cluster the project first (or use ",
                                 "mode", " sequences)"});
  {
    auto& s = db.prepare("SELECT id, name FROM classes");
    while (s.step()) d.classNames[s.int64(0)] = s.text(1);
    s.reset();
  }
  // Sequence -> (cluster, class, junk) of the current clustering.
  struct Membership {
    std::int64_t cluster = 0, cls = -1;
    bool junk = false;
  };
  std::unordered_map<std::int64_t, Membership> member;
  if (d.clusteringId) {
    auto& s = db.prepare(
        "SELECT m.sequence_id, m.cluster_id, c.class_id, c.junk FROM cluster_members m JOIN clusters c ON c.id = "
        "m.cluster_id WHERE m.clustering_id = ?");
    s.bind(1, d.clusteringId);
    while (s.step())
      member[s.int64(0)] = Membership{s.int64(1), s.isNull(2) ? -1 : s.int64(2), s.int64(3) != 0};
    s.reset();
  }
  std::set<std::int64_t> importSources;
  {
    auto& s = db.prepare("SELECT id FROM sources WHERE json_extract(params, '$.import') IS NOT NULL");
    while (s.step()) importSources.insert(s.int64(0));
    s.reset();
  }
  // Sequences with their patches.
  {
    auto& s = db.prepare(
        "SELECT q.id, q.source_id, q.kind, q.first_frame, q.last_frame, p.id FROM sequences q JOIN patches p ON "
        "p.sequence_id = q.id ORDER BY q.id, p.ord");
    std::int64_t current = 0;
    while (s.step()) {
      const std::int64_t id = s.int64(0);
      if (id != current) {
        TrainSequence t;
        t.id = id;
        t.source = s.int64(1);
        t.random = s.text(2) == "random";
        t.firstFrame = s.int64(3);
        t.lastFrame = s.int64(4);
        t.imported = importSources.count(t.source) > 0;
        d.sequences.push_back(std::move(t));
        current = id;
      }
      d.sequences.back().patches.push_back(s.int64(5));
    }
    s.reset();
  }
  REEF_CHECK(!d.sequences.empty(), db.path(), ": the project has no patch sequences; run 'reefsearch track' first");
  // Groups by mode.
  std::vector<TrainSequence> kept;
  for (auto& t : d.sequences) {
    auto it = member.find(t.id);
    if (it != member.end() && !it->second.junk) t.cls = it->second.cls;
    if (mode == "weak") {
      if (it == member.end() || it->second.junk || it->second.cls < 0) continue;
      t.group = it->second.cls;
    } else if (mode == "clusters") {
      if (it == member.end() || it->second.junk) continue;
      t.group = it->second.cluster;
    } else {
      if (t.random) {
        t.group = -1;
      } else {
        if (t.patches.size() < 2) continue;
        t.group = t.id;
      }
    }
    kept.push_back(std::move(t));
  }
  d.sequences = std::move(kept);
  if (mode == "weak") {
    if (d.sequences.empty())
      throw OptionError::relation({db.path() +
                                       ": no classes to train from in weak mode: name classes for the merged clusters "
                                       "in the workbench first (or use ",
                                   "mode", " clusters or sequences)"});
    std::map<std::int64_t, int> count;
    for (const auto& t : d.sequences) ++count[t.group];
    REEF_CHECK(count.size() >= 2, db.path(), ": weak mode needs at least two classes with sequences; the project has one ('",
               d.classNames[count.begin()->first], "')");
    // A class with a single sequence cannot give an anchor and a positive: training skips it (on
    // the validation side it can still be a negative), and the report says so.
    for (const auto& [c, n] : count)
      if (n < 2)
        d.notes.push_back("class '" + d.classNames[c] +
                          "' has a single sequence: training skips it (a class needs two, an anchor and a positive); "
                          "label more of it to train it");
  } else if (mode == "clusters") {
    std::map<std::int64_t, int> count;
    for (const auto& t : d.sequences) ++count[t.group];
    int usable = 0;
    for (const auto& [c, n] : count) usable += n >= 2;
    REEF_CHECK(usable >= 2, db.path(), ": clusters mode needs at least two clusters with two or more sequences; the current "
               "clustering has ", usable);
  } else {
    int tracked = 0;
    for (const auto& t : d.sequences) tracked += !t.random;
    REEF_CHECK(tracked >= 6, db.path(), ": sequences mode needs at least 6 tracked sequences with two or more patches; the "
               "project has ", tracked);
  }
  // The split, per source.
  std::map<std::int64_t, std::vector<int>> bySource;
  for (int i = 0; i < static_cast<int>(d.sequences.size()); ++i) bySource[d.sequences[static_cast<std::size_t>(i)].source].push_back(i);
  for (auto& [source, idx] : bySource) {
    if (importSources.count(source)) {
      // Labelled imports: whole groups (frame indices) in a fixed pseudo-random order.
      std::map<std::int64_t, std::vector<int>> groups;
      for (int i : idx) groups[d.sequences[static_cast<std::size_t>(i)].firstFrame].push_back(i);
      std::vector<std::pair<std::uint64_t, std::int64_t>> order;
      for (const auto& g : groups) order.emplace_back(splitmix(static_cast<std::uint64_t>(g.first) ^ 0x5eed5011ull), g.first);
      std::sort(order.begin(), order.end());
      const std::size_t nValGroups =
          groups.size() < 2 ? 0
                            : std::min(groups.size() - 1,
                                       std::max<std::size_t>(1, static_cast<std::size_t>(valFraction * static_cast<double>(groups.size()) + 0.5)));
      for (std::size_t k = 0; k < order.size(); ++k)
        for (int i : groups[order[k].second]) (k + nValGroups >= order.size() ? d.val : d.train).push_back(i);
      continue;
    }
    std::sort(idx.begin(), idx.end(), [&](int a, int b) {
      const auto& x = d.sequences[static_cast<std::size_t>(a)];
      const auto& y = d.sequences[static_cast<std::size_t>(b)];
      return x.firstFrame != y.firstFrame ? x.firstFrame < y.firstFrame : x.id < y.id;
    });
    const std::size_t nVal = static_cast<std::size_t>(std::max(1.0, valFraction * static_cast<double>(idx.size()) + 0.5));
    if (idx.size() < 4 || nVal >= idx.size()) {
      // Too small to cut: the whole source trains (its frames stay on one side).
      for (int i : idx) d.train.push_back(i);
      continue;
    }
    const std::int64_t cut = d.sequences[static_cast<std::size_t>(idx[idx.size() - nVal])].firstFrame;
    for (int i : idx) {
      const auto& s = d.sequences[static_cast<std::size_t>(i)];
      if (s.firstFrame >= cut)
        d.val.push_back(i);
      else if (s.lastFrame < cut)
        d.train.push_back(i);
      else
        d.dropped.push_back(i);
    }
  }
  std::sort(d.train.begin(), d.train.end());
  std::sort(d.val.begin(), d.val.end());
  std::sort(d.dropped.begin(), d.dropped.end());
  for (int i : d.train) {
    const auto& s = d.sequences[static_cast<std::size_t>(i)];
    if (s.group < 0)
      d.trainNegatives.push_back(i);
    else
      d.trainGroups[s.group].push_back(i);
  }
  for (int i : d.val) {
    const auto& s = d.sequences[static_cast<std::size_t>(i)];
    if (s.group >= 0) d.valGroups[s.group].push_back(i);
  }
  // Groups that cannot give a pair on their side only serve as negatives there.
  const std::size_t need = mode == "sequences" ? 1 : 2;
  auto prune = [&](std::map<std::int64_t, std::vector<int>>& g) {
    int pairs = 0;
    for (const auto& [k, v] : g) pairs += v.size() >= need;
    return pairs;
  };
  const int trainPairs = prune(d.trainGroups), valPairs = prune(d.valGroups);
  const char* unit = mode == "weak" ? "classes" : mode == "clusters" ? "clusters" : "sequences";
  REEF_CHECK(trainPairs >= 2 && d.trainGroups.size() >= 2, db.path(), ": too few sequences for a train/validation split: ",
             trainPairs, " ", unit, " can give an anchor and a positive on the training side (", d.train.size(),
             " training sequences); at least 2 are needed. Track more footage, label more clusters or import more "
             "labelled images");
  REEF_CHECK(valPairs >= 2 && d.valGroups.size() >= 2, db.path(), ": too few sequences for a train/validation split: ",
             valPairs, " ", unit, " can give an anchor and a positive on the validation side (", d.val.size(),
             " validation sequences: the last ones of each tracked source, whole groups of imported labels); at least "
             "2 are needed. Track more footage, label more clusters or import more labelled images");
  // The encoded patch images of every sequence that takes part.
  auto& s = db.prepare("SELECT image FROM patches WHERE id = ?");
  for (const auto& t : d.sequences)
    for (auto pid : t.patches) {
      s.bind(1, pid);
      REEF_CHECK(s.step(), "patch ", pid, " vanished while loading the training data");
      std::vector<unsigned char> b = s.blob(0);
      s.reset();
      d.patchBytes.emplace(pid, std::string(b.begin(), b.end()));
    }
  return d;
}

cv::Mat decodeTrainPatch(const TrainData& data, std::int64_t patchId, int size) {
  auto it = data.patchBytes.find(patchId);
  REEF_CHECK(it != data.patchBytes.end(), "internal: patch ", patchId, " not loaded");
  const cv::Mat img = decodeImage(it->second.data(), it->second.size());
  REEF_CHECK(!img.empty(), "patch ", patchId, ": the stored image does not decode (", it->second.size(), " bytes)");
  return resizeForDescriptor(img, cv::Size(size, size));
}

cv::Mat augmentPatch(const cv::Mat& bgr, std::mt19937_64& rng, bool colourJitter) {
  cv::Mat img = bgr.clone();
  if (uniform01(rng) < 0.5) cv::flip(img, img, 1);
  if (uniform01(rng) < 0.5) cv::flip(img, img, 0);
  const double angle = -15.0 + 30.0 * uniform01(rng);
  const double scale = 0.9 + 0.2 * uniform01(rng);
  const cv::Mat m = cv::getRotationMatrix2D(cv::Point2f(img.cols / 2.0f, img.rows / 2.0f), angle, scale);
  cv::Mat warped;
  cv::warpAffine(img, warped, m, img.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT_101);
  const double brightness = -20.0 + 40.0 * uniform01(rng);
  const double contrast = 0.8 + 0.4 * uniform01(rng);
  const double saturation = 0.8 + 0.4 * uniform01(rng);
  cv::Mat out;
  if (!colourJitter) {
    // The draws above are made all the same, so the geometry and blur match the jittered stream.
    out = warped;
    if (uniform01(rng) < 0.3) {
      const double sigma = 0.3 + 0.9 * uniform01(rng);
      cv::GaussianBlur(out, out, cv::Size(0, 0), sigma, sigma, cv::BORDER_REFLECT_101);
    }
    return out;
  }
  cv::Mat f;
  warped.convertTo(f, CV_32FC3);
  const cv::Scalar mean = cv::mean(f);
  const double meanAll = (mean[0] + mean[1] + mean[2]) / 3.0;
  for (int y = 0; y < f.rows; ++y) {
    cv::Vec3f* row = f.ptr<cv::Vec3f>(y);
    for (int x = 0; x < f.cols; ++x) {
      cv::Vec3f& p = row[x];
      const float grey = 0.114f * p[0] + 0.587f * p[1] + 0.299f * p[2];
      for (int c = 0; c < 3; ++c) {
        float v = grey + static_cast<float>(saturation) * (p[c] - grey);
        v = static_cast<float>(contrast * (v - meanAll) + meanAll + brightness);
        p[c] = v;
      }
    }
  }
  f.convertTo(out, CV_8UC3);  // saturating
  if (uniform01(rng) < 0.3) {
    const double sigma = 0.3 + 0.9 * uniform01(rng);
    cv::GaussianBlur(out, out, cv::Size(0, 0), sigma, sigma, cv::BORDER_REFLECT_101);
  }
  return out;
}

std::vector<TrainPair> sampleEpochPairs(const TrainData& data, int count, std::uint64_t seed, int epoch) {
  REEF_CHECK(count >= 1, "triplets per epoch must be >= 1");
  std::mt19937_64 rng = derivedRng(seed, 1, static_cast<std::uint64_t>(epoch), 0);
  const std::size_t need = data.mode == "sequences" ? 1 : 2;
  std::vector<std::int64_t> groups;
  for (const auto& [g, v] : data.trainGroups)
    if (v.size() >= need) groups.push_back(g);
  std::vector<TrainPair> out;
  out.reserve(static_cast<std::size_t>(count));
  takeRoundRobin(groups, count, rng, out, [&](std::int64_t g) {
    TrainPair p;
    p.group = g;
    std::tie(p.anchor, p.positive) = pickGroupPair(data, data.trainGroups.at(g), need, rng);
    return p;
  });
  return out;
}

std::vector<ValTriplet> sampleValTriplets(const TrainData& data, int count, std::uint64_t seed) {
  std::mt19937_64 rng = derivedRng(seed, 2, 0, 0);
  const std::size_t need = data.mode == "sequences" ? 1 : 2;
  std::vector<std::int64_t> groups;
  for (const auto& [g, v] : data.valGroups)
    if (v.size() >= need) groups.push_back(g);
  std::vector<int> all;
  for (int i : data.val)
    if (data.sequences[static_cast<std::size_t>(i)].group >= 0 || data.mode == "sequences") all.push_back(i);
  std::vector<ValTriplet> out;
  takeRoundRobin(groups, count, rng, out, [&](std::int64_t g) {
    ValTriplet t;
    std::tie(t.anchor, t.positive) = pickGroupPair(data, data.valGroups.at(g), need, rng);
    // A negative from another group (or a random patch, which belongs to no group).
    for (int tries = 0; tries < 1000; ++tries) {
      const auto& s = data.sequences[static_cast<std::size_t>(all[uniformIndex(rng, all.size())])];
      if (s.group == g) continue;
      t.negative = pickPatch(s, rng);
      break;
    }
    REEF_CHECK(t.negative != 0, "internal: no validation negative");
    return t;
  });
  return out;
}

namespace {
constexpr std::size_t kStatsPatches = 4000;  // at most this many patches, in a fixed order
}  // namespace

void inputStatistics(const TrainData& d, int inputSize, int threads, std::vector<float>* mean, std::vector<float>* invStd) {
  std::vector<std::int64_t> ids;
  for (const auto& s : d.sequences)
    for (auto p : s.patches) ids.push_back(p);
  if (ids.size() > kStatsPatches) {
    std::vector<std::int64_t> pick;
    for (std::size_t k = 0; k < kStatsPatches; ++k) pick.push_back(ids[k * ids.size() / kStatsPatches]);
    ids.swap(pick);
  }
  ClassicOptions co;
  co.threads = threads;
  ClassicBackend classic(co);
  std::vector<double> sum(kClassicChannels, 0.0), sq(kClassicChannels, 0.0);
  double count = 0;
  for (std::size_t b = 0; b < ids.size(); b += 256) {
    std::vector<cv::Mat> imgs;
    for (std::size_t k = b; k < std::min(ids.size(), b + 256); ++k) imgs.push_back(decodeTrainPatch(d, ids[k], inputSize));
    const DescriptorBatch batch = classic.describe(imgs);
    const std::size_t cells = static_cast<std::size_t>(batch.rows) * batch.cols;
    for (int i = 0; i < batch.n; ++i)
      for (int c = 0; c < kClassicChannels; ++c)
        for (std::size_t k = 0; k < cells; ++k) {
          const double v = batch.image(i)[static_cast<std::size_t>(c) * cells + k];
          sum[static_cast<std::size_t>(c)] += v;
          sq[static_cast<std::size_t>(c)] += v * v;
        }
    count += static_cast<double>(batch.n) * static_cast<double>(cells);
  }
  REEF_CHECK(count > 0, "training: no training patch to take the input statistics from");
  mean->assign(kClassicChannels, 0.0f);
  invStd->assign(kClassicChannels, 1.0f);
  for (int c = 0; c < kClassicChannels; ++c) {
    const double m = sum[static_cast<std::size_t>(c)] / count;
    const double var = std::max(0.0, sq[static_cast<std::size_t>(c)] / count - m * m);
    (*mean)[static_cast<std::size_t>(c)] = static_cast<float>(m);
    // A constant channel (e.g. no hue in grey footage) is left unscaled rather than blown up.
    (*invStd)[static_cast<std::size_t>(c)] = static_cast<float>(1.0 / std::max(std::sqrt(var), 1e-3));
  }
}

}  // namespace reef
