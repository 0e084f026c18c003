#include "core/embed/model_blob.h"

#include <cmath>
#include <cstring>

#include "core/embed/classic.h"
#include "core/embed/resnet18.h"
#include "core/util/error.h"
#include "core/util/fileio.h"

namespace reef {

namespace {

constexpr char kMagic[8] = {'R', 'E', 'E', 'F', 'M', 'D', 'L', '1'};
constexpr std::uint64_t kMaxHeader = 16u << 20;  // 16 MiB of JSON is already absurd

void putU64(std::string& out, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
std::uint64_t getU64(const std::string& s, std::size_t at) {
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= static_cast<std::uint64_t>(static_cast<unsigned char>(s[at + i])) << (8 * i);
  return v;
}

// A backend under another name (a model's name in its project), otherwise unchanged.
class NamedBackend : public DescriptorBackend {
 public:
  NamedBackend(std::unique_ptr<DescriptorBackend> inner, std::string name)
      : m_inner(std::move(inner)), m_name(std::move(name)) {}
  std::string backendName() const override { return m_inner->backendName(); }
  std::string modelName() const override { return m_name; }
  Json params() const override { return m_inner->params(); }
  int channels() const override { return m_inner->channels(); }
  std::string warning() const override { return m_inner->warning(); }
  double centreSigma() const override { return m_inner->centreSigma(); }
  DescriptorBatch describe(const std::vector<cv::Mat>& images) override { return m_inner->describe(images); }

 private:
  std::unique_ptr<DescriptorBackend> m_inner;
  std::string m_name;
};

std::uint64_t randomSeedOf(const ModelBlob& blob) {
  const Json* s = blob.params.isObject() ? blob.params.find("random_seed") : nullptr;
  if (!s) return 0;
  const std::int64_t v = s->asInt("model '" + blob.name + "' params.random_seed");
  REEF_CHECK(v >= 0, "model '", blob.name, "': params.random_seed must be >= 0, got ", v);
  return static_cast<std::uint64_t>(v);
}

}  // namespace

ProjectedClassicBackend::ProjectedClassicBackend(ClassicHead head, int threads, std::string name)
    : m_head(std::move(head)), m_out(m_head.outChannels()), m_threads(threads), m_name(std::move(name)) {
  REEF_CHECK(m_out >= 1 && m_head.layers.front().in == kClassicChannels, "classic head: needs at least one layer from ",
             kClassicChannels, " channels");
  const StateDict d = m_head.toStateDict();
  // Round 1's linear heads keep their identity (projection, then bias), so their embeddings are found.
  m_sha = tensorsSha256(d, d.names());
  if (m_name.empty()) m_name = std::string(kClassicVersion) + "-head-" + m_sha.substr(0, 12);
}

Json ProjectedClassicBackend::params() const {
  Json j = Json::object()
               .set("backend", "classic")
               .set("version", kClassicVersion)
               .set("channels", m_out)
               .set("cell", kCellSize)
               .set("head", m_head.legacyLinear ? std::string("linear per cell") : m_head.describeShape())
               .set("head_in", kClassicChannels)
               .set("weights_sha256", m_sha);
  if (m_head.legacyLinear) j.set("head_bias", !m_head.layers[0].bias.empty());
  else j.set("head_layers", m_head.toJson());
  return j;
}

DescriptorBatch ProjectedClassicBackend::describe(const std::vector<cv::Mat>& images) {
  ClassicOptions o;
  o.threads = m_threads;
  ClassicBackend base(o);
  DescriptorBatch in = base.describe(images);
  DescriptorBatch out;
  out.n = in.n;
  out.channels = m_out;
  out.rows = in.rows;
  out.cols = in.cols;
  out.data.assign(static_cast<std::size_t>(out.n) * out.imageSize(), 0.0f);
  const std::size_t cells = static_cast<std::size_t>(in.rows) * in.cols;
  for (int i = 0; i < in.n; ++i) m_head.apply(in.image(i), cells, out.image(i));
  return out;
}

std::unique_ptr<DescriptorBackend> createBackendFromBlob(const ModelBlob& blob, const BackendOptions& runtime) {
  BackendOptions rt = runtime;
  rt.backend = blob.backend == "classic" || blob.backend == "resnet18" ? blob.backend : "classic";
  rt.weights.clear();
  REEF_CHECK(blob.backend == "classic" || blob.backend == "resnet18", "model '", blob.name, "': unknown backend '",
             blob.backend, "' (this build knows classic and resnet18)");
  rt.check();
  const std::string what = "model '" + blob.name + "' weights";
  if (blob.backend == "classic") {
    if (blob.weights.empty()) {
      ClassicOptions o;
      o.threads = rt.threads;
      return std::make_unique<NamedBackend>(std::make_unique<ClassicBackend>(o), blob.name.empty() ? kClassicVersion : blob.name);
    }
    StateDict d = parseSafetensors(blob.weights, what);
    return std::make_unique<ProjectedClassicBackend>(parseClassicHead(d, what), rt.threads, blob.name);
  }
  ResNet18Options o;
  o.threads = rt.threads;
  o.batchSize = rt.batchSize;
  o.mode = parseResNetMode(rt.mode);
  o.precision = resolvePrecision(rt.precision);
  StateDict trunk;
  if (blob.weights.empty()) {
    o.randomSeed = randomSeedOf(blob);
  } else {
    trunk = parseSafetensors(blob.weights, what);
    o.weights = &trunk;
    o.weightsLabel = what;
  }
  auto backend = std::make_unique<ResNet18Backend>(o);
  if (blob.name.empty()) return backend;
  return std::make_unique<NamedBackend>(std::move(backend), blob.name);
}

ModelBlob blobFromResNet18Weights(const std::string& name, const StateDict& trunk, const Json& params) {
  checkResNet18Weights(trunk, "model '" + name + "'");
  StateDict only;
  for (const auto& spec : resnet18Spec()) only.set(spec.name, *trunk.find(spec.name));
  ModelBlob b;
  b.name = name;
  b.backend = "resnet18";
  b.params = params;
  b.weights = serializeSafetensors(only);
  return b;
}

ModelBlob blobFromBackendOptions(const BackendOptions& options) {
  options.check();
  ModelBlob b;
  b.backend = options.backend;
  if (options.backend == "classic") {
    b.name = kClassicVersion;
    b.params = Json::object().set("backend", "classic").set("version", kClassicVersion);
    return b;
  }
  std::string path = options.weights;
  if (path.empty() && pathExists(defaultWeightsPath())) path = defaultWeightsPath();
  if (path.empty() || path == "random") {
    b.name = "resnet18-random-seed" + std::to_string(options.randomSeed);
    b.params = Json::object()
                   .set("backend", "resnet18")
                   .set("weights", "random")
                   .set("random_seed", static_cast<std::int64_t>(options.randomSeed))
                   .set("weights_sha256", resnet18WeightsSha256(resnet18RandomInit(options.randomSeed)));
    return b;
  }
  WeightFile f = readWeightFile(path);
  checkResNet18Weights(f.tensors, path);
  const std::string sha = resnet18WeightsSha256(f.tensors);
  const std::string name =
      f.sha256.rfind(kResNet18ImageNetSha256Prefix, 0) == 0 ? "resnet18-imagenet" : "resnet18-" + sha.substr(0, 12);
  Json params = Json::object()
                    .set("backend", "resnet18")
                    .set("weights", path)
                    .set("weights_file_sha256", f.sha256)
                    .set("weights_format", f.format)
                    .set("weights_sha256", sha);
  return blobFromResNet18Weights(name, f.tensors, params);
}

std::string serializeModelBlob(const ModelBlob& blob) {
  const std::string header =
      Json::object().set("name", blob.name).set("backend", blob.backend).set("params", blob.params).dump();
  std::string out(kMagic, sizeof kMagic);
  putU64(out, header.size());
  out += header;
  putU64(out, blob.weights.size());
  out += blob.weights;
  return out;
}

ModelBlob parseModelBlob(const std::string& bytes, const std::string& what) {
  REEF_CHECK(bytes.size() >= 24, what, ": too short to be a model blob (", bytes.size(), " bytes)");
  REEF_CHECK(std::memcmp(bytes.data(), kMagic, sizeof kMagic) == 0, what,
             ": not a ReefSearch model blob (bad magic; expected REEFMDL1)");
  const std::uint64_t headerLen = getU64(bytes, 8);
  REEF_CHECK(headerLen <= kMaxHeader && headerLen <= bytes.size() - 16 - 8, what, ": header length ", headerLen,
             " runs past the end of the data (", bytes.size(), " bytes)");
  const std::size_t wAt = 16 + static_cast<std::size_t>(headerLen);
  const std::uint64_t weightsLen = getU64(bytes, wAt);
  REEF_CHECK(weightsLen == bytes.size() - wAt - 8, what, ": weights length ", weightsLen, " does not match the ",
             bytes.size() - wAt - 8, " bytes that follow the header");
  const Json h = Json::parse(bytes.substr(16, static_cast<std::size_t>(headerLen)), what + " header");
  REEF_CHECK(h.isObject(), what, ": header is not a JSON object");
  ModelBlob b;
  const Json* name = h.find("name");
  const Json* backend = h.find("backend");
  const Json* params = h.find("params");
  REEF_CHECK(name && backend && params, what, ": header needs name, backend and params");
  b.name = name->asString(what + " name");
  b.backend = backend->asString(what + " backend");
  REEF_CHECK(params->isObject(), what, ": params must be a JSON object");
  b.params = *params;
  REEF_CHECK(b.backend == "classic" || b.backend == "resnet18", what, ": unknown backend '", b.backend,
             "' (classic or resnet18)");
  b.weights = bytes.substr(wAt + 8);
  if (!b.weights.empty()) {
    StateDict d = parseSafetensors(b.weights, what + " weights");
    if (b.backend == "resnet18") {
      checkResNet18Weights(d, what + " weights");
    } else {
      parseClassicHead(d, what + " weights");
    }
  } else if (b.backend == "resnet18") {
    randomSeedOf(b);
  }
  return b;
}

}  // namespace reef
