#include "core/search/pack.h"

#include <cmath>
#include <cstring>

#include "core/embed/sha256.h"
#include "core/util/error.h"
#include "core/util/fileio.h"

namespace reef {

namespace {

constexpr std::size_t kMagicSize = 8;
constexpr std::size_t kShaSize = 32;
constexpr std::size_t kFixedHead = 16;  // magic + version + flags

bool hostIsLittleEndian() {
  const std::uint32_t one = 1;
  unsigned char b;
  std::memcpy(&b, &one, 1);
  return b == 1;
}

void putU32(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}
void putU64(std::string& out, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}
std::uint64_t getLE(const std::string& b, std::size_t at, int bytes) {
  std::uint64_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(b[at + static_cast<std::size_t>(i)]);
  return v;
}

// Reads a u64 length at `at` and checks that that many bytes follow (before the checksum).
std::uint64_t section(const std::string& bytes, std::size_t at, std::size_t end, const char* name,
                      const std::string& what) {
  REEF_CHECK(at + 8 <= end, what, ": truncated (", bytes.size(), " bytes; ends inside the ", name, " length)");
  const std::uint64_t n = getLE(bytes, at, 8);
  REEF_CHECK(n <= end - (at + 8), what, ": truncated (", bytes.size(), " bytes; the ", name, " section claims ", n,
             " bytes, only ", end - (at + 8), " remain before the checksum)");
  return n;
}

}  // namespace

std::string serializePack(const DivePack& pack) {
  REEF_CHECK(hostIsLittleEndian(), "dive pack: this build supports little-endian machines only");
  pack.engine.check();
  pack.steer.check();
  REEF_CHECK(!pack.exemplars.empty(), "dive pack: no exemplars");
  Json header = Json::object();
  header.set("format", "reefsearch-dive-pack").set("search", pack.search);
  header.set("engine", pack.engine.toJson());
  Json steer = Json::object();
  steer.set("hold_seconds", pack.steer.holdSeconds);
  header.set("steer", steer);
  resolvePrecision(pack.precision);  // checks the name
  resolvePrecision(pack.exemplarPrecision);
  header.set("precision", Json::object().set("run", pack.precision).set("exemplars", pack.exemplarPrecision));
  Json model = Json::object();
  model.set("name", pack.model.name).set("backend", pack.model.backend);
  header.set("model", model);
  Json ex = Json::array();
  std::string floats;
  for (const auto& g : pack.exemplars) {
    REEF_CHECK(g.data.size() == static_cast<std::size_t>(g.channels) * g.rows * g.cols && !g.data.empty(),
               "dive pack: exemplar '", g.label, "' has an inconsistent grid");
    Json e = Json::object();
    e.set("label", g.label).set("weight", g.weight).set("negative", g.negative);
    e.set("channels", g.channels).set("rows", g.rows).set("cols", g.cols);
    ex.push(e);
    floats.append(reinterpret_cast<const char*>(g.data.data()), g.data.size() * sizeof(float));
  }
  header.set("exemplars", ex);
  header.set("provenance", pack.provenance.isNull() ? Json::object() : pack.provenance);
  const std::string json = header.dump();
  const std::string blob = serializeModelBlob(pack.model);

  std::string out(kPackMagic, kMagicSize);
  putU32(out, pack.engine.centre == Centre::Frame ? 2u : 1u);
  putU32(out, 0);
  putU64(out, json.size());
  out += json;
  putU64(out, blob.size());
  out += blob;
  putU64(out, floats.size());
  out += floats;
  Sha256 sha;
  sha.update(out);
  const auto digest = sha.digest();
  out.append(reinterpret_cast<const char*>(digest.data()), digest.size());
  return out;
}

namespace {
DivePack parseSections(const std::string& bytes, std::size_t jsonAt, std::uint64_t J, std::size_t modelAt,
                       std::uint64_t M, std::size_t dataAt, std::uint64_t D, const std::string& what);
}  // namespace

DivePack parsePack(const std::string& bytes, const std::string& what) {
  REEF_CHECK(hostIsLittleEndian(), "dive pack: this build supports little-endian machines only");
  REEF_CHECK(bytes.size() >= kMagicSize && std::memcmp(bytes.data(), kPackMagic, kMagicSize) == 0, what,
             ": not a ReefSearch dive pack (no REEFPACK signature)");
  REEF_CHECK(bytes.size() >= kFixedHead, what, ": truncated (", bytes.size(), " bytes, not even a header)");
  const std::uint32_t version = static_cast<std::uint32_t>(getLE(bytes, 8, 4));
  REEF_CHECK(version != 0, what, ": bad pack version 0 (damaged file)");
  REEF_CHECK(version <= kPackVersion, what, ": written by a newer ReefSearch (pack version ", version,
             ", this build reads up to ", kPackVersion, "); update ReefSearch on this machine");
  const std::uint32_t flags = static_cast<std::uint32_t>(getLE(bytes, 12, 4));
  REEF_CHECK(flags == 0, what, ": unknown flags ", flags, " (damaged file or a newer writer)");
  REEF_CHECK(bytes.size() >= kFixedHead + 3 * 8 + kShaSize, what, ": truncated (", bytes.size(), " bytes)");
  const std::size_t end = bytes.size() - kShaSize;
  std::size_t at = kFixedHead;
  const std::uint64_t J = section(bytes, at, end, "header", what);
  const std::size_t jsonAt = at + 8;
  at = jsonAt + J;
  const std::uint64_t M = section(bytes, at, end, "model", what);
  const std::size_t modelAt = at + 8;
  at = modelAt + M;
  const std::uint64_t D = section(bytes, at, end, "exemplar data", what);
  const std::size_t dataAt = at + 8;
  at = dataAt + D;
  REEF_CHECK(at == end, what, ": ", end - at, " unexpected bytes after the exemplar data (damaged or truncated file)");
  Sha256 sha;
  sha.update(bytes.data(), end);
  const auto digest = sha.digest();
  REEF_CHECK(std::memcmp(digest.data(), bytes.data() + end, kShaSize) == 0, what,
             ": checksum mismatch (the file is damaged; copy the pack again)");

  try {
    return parseSections(bytes, jsonAt, J, modelAt, M, dataAt, D, what);
  } catch (const Error& e) {
    const std::string m = e.what();
    if (m.compare(0, what.size(), what) == 0) throw;
    REEF_FAIL(what, ": ", m);
  }
}

namespace {

DivePack parseSections(const std::string& bytes, std::size_t jsonAt, std::uint64_t J, std::size_t modelAt,
                       std::uint64_t M, std::size_t dataAt, std::uint64_t D, const std::string& what) {
  const Json header = Json::parse(bytes.substr(jsonAt, J), what + " header");
  REEF_CHECK(header.isObject(), what, ": the header is not a JSON object");
  REEF_CHECK(header.has("format") && header["format"].isString() &&
                 header["format"].asString() == "reefsearch-dive-pack",
             what, ": the header does not say format reefsearch-dive-pack");
  DivePack pack;
  pack.search = header["search"].asString(what + " search");
  const Json& eng = header["engine"];
  pack.engine.fit = parseFitMode(eng["fit"].asString(what + " engine.fit"));
  const std::int64_t size = eng["size"].asInt(what + " engine.size");
  REEF_CHECK(size >= 32 && size <= 4096, what, ": engine.size ", size, " is out of range");
  pack.engine.size = static_cast<int>(size);
  pack.engine.negativeGain = eng["negative_gain"].asDouble(what + " engine.negative_gain");
  // Packs written before centring existed used the raw cosine.
  pack.engine.centre = eng.has("centre") ? parseCentre(eng["centre"].asString(what + " engine.centre")) : Centre::None;
  const auto version = static_cast<std::uint32_t>(getLE(bytes, 8, 4));
  REEF_CHECK((pack.engine.centre == Centre::Frame) == (version >= 2), what, ": pack version ", version,
             " does not match its engine centring '", centreName(pack.engine.centre), "' (damaged file)");
  pack.engine.check();
  pack.steer.holdSeconds = header["steer"]["hold_seconds"].asDouble(what + " steer.hold_seconds");
  pack.steer.check();
  if (const Json* p = header.find("provenance")) pack.provenance = *p;
  if (const Json* p = header.find("precision")) {
    pack.precision = (*p)["run"].asString(what + " precision.run");
    pack.exemplarPrecision = (*p)["exemplars"].asString(what + " precision.exemplars");
    try {
      resolvePrecision(pack.precision);
      resolvePrecision(pack.exemplarPrecision);
    } catch (const Error& e) {
      REEF_FAIL(what, ": ", e.what());
    }
  }
  pack.model = parseModelBlob(bytes.substr(modelAt, M), what + " model");
  const Json& mj = header["model"];
  REEF_CHECK(mj["name"].asString(what + " model.name") == pack.model.name &&
                 mj["backend"].asString(what + " model.backend") == pack.model.backend,
             what, ": the header's model does not match the model blob");

  const auto& items = header["exemplars"].items(what + " exemplars");
  REEF_CHECK(!items.empty(), what, ": no exemplars");
  REEF_CHECK(items.size() <= 100000, what, ": ", items.size(), " exemplars is not plausible");
  std::size_t offset = 0;
  bool positive = false;
  for (std::size_t i = 0; i < items.size(); ++i) {
    const Json& e = items[i];
    const std::string ew = what + " exemplar " + std::to_string(i + 1);
    ExemplarGrid g;
    g.label = e["label"].asString(ew + " label");
    g.weight = e["weight"].asDouble(ew + " weight");
    g.negative = e["negative"].asBool(ew + " negative");
    const std::int64_t c = e["channels"].asInt(ew + " channels"), r = e["rows"].asInt(ew + " rows"),
                       k = e["cols"].asInt(ew + " cols");
    REEF_CHECK(c >= 1 && c <= 65536 && r >= 1 && r <= 128 && k >= 1 && k <= 128, ew, ": implausible grid ", c, "x", r,
               "x", k);
    REEF_CHECK(std::isfinite(g.weight) && g.weight > 0, ew, ": weight must be > 0");
    g.channels = static_cast<int>(c);
    g.rows = static_cast<int>(r);
    g.cols = static_cast<int>(k);
    if (!pack.exemplars.empty())
      REEF_CHECK(g.channels == pack.exemplars.front().channels, ew, ": ", g.channels, " channels, exemplar 1 has ",
                 pack.exemplars.front().channels);
    const std::size_t n = static_cast<std::size_t>(c * r * k);
    REEF_CHECK(n * sizeof(float) <= D - offset, what, ": the exemplar data is shorter than the grids the header lists");
    g.data.resize(n);
    std::memcpy(g.data.data(), bytes.data() + dataAt + offset, n * sizeof(float));
    offset += n * sizeof(float);
    for (float v : g.data) REEF_CHECK(std::isfinite(v), ew, ": a NaN or infinite descriptor value");
    positive = positive || !g.negative;
    pack.exemplars.push_back(std::move(g));
  }
  REEF_CHECK(offset == D, what, ": ", D - offset, " bytes of exemplar data beyond the grids the header lists");
  REEF_CHECK(positive, what, ": no positive exemplar");
  return pack;
}

}  // namespace

void writePackFile(const DivePack& pack, const std::string& path) { writeFileAtomic(path, serializePack(pack)); }

DivePack readPackFile(const std::string& path) { return parsePack(readFile(path), path); }

Json packSummary(const DivePack& pack) {
  Json j = Json::object();
  j.set("search", pack.search).set("model", pack.model.name).set("backend", pack.model.backend);
  j.set("model_weights_bytes", static_cast<std::int64_t>(pack.model.weights.size()));
  j.set("engine", pack.engine.toJson());
  j.set("hold_seconds", pack.steer.holdSeconds);
  j.set("precision", pack.precision).set("exemplar_precision", pack.exemplarPrecision);
  Json ex = Json::array();
  for (const auto& g : pack.exemplars) {
    Json e = Json::object();
    e.set("label", g.label).set("weight", g.weight).set("negative", g.negative);
    Json grid = Json::array();
    grid.push(g.channels).push(g.rows).push(g.cols);
    e.set("grid", grid);
    ex.push(e);
  }
  j.set("exemplars", ex);
  j.set("format_version", static_cast<std::int64_t>(pack.engine.centre == Centre::Frame ? 2 : 1));
  return j;
}

}  // namespace reef
