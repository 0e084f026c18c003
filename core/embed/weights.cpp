// Weight files: common parts, format detection and .safetensors (the .pth readers are in
// weights_pth.cpp).

#include "core/embed/weights.h"

#include <sys/stat.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "core/util/json.h"
#include "core/embed/sha256.h"
#include "core/embed/weights_internal.h"
#include "core/util/error.h"
#include "core/util/fileio.h"
#include "core/util/json.h"

namespace reef {

std::int64_t WeightTensor::numel() const {
  std::int64_t n = 1;
  for (auto s : shape) n *= s;
  return n;
}

std::string WeightTensor::shapeString() const {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i) {
    if (i) s += ", ";
    s += std::to_string(shape[i]);
  }
  return s + "]";
}

void StateDict::set(const std::string& name, WeightTensor tensor) {
  auto it = m_tensors.find(name);
  if (it == m_tensors.end()) {
    m_names.push_back(name);
    m_tensors.emplace(name, std::move(tensor));
  } else {
    it->second = std::move(tensor);
  }
}

const WeightTensor* StateDict::find(const std::string& name) const {
  auto it = m_tensors.find(name);
  return it == m_tensors.end() ? nullptr : &it->second;
}

WeightTensor* StateDict::find(const std::string& name) {
  auto it = m_tensors.find(name);
  return it == m_tensors.end() ? nullptr : &it->second;
}

namespace detail {

int dtypeSize(const std::string& dtype) {
  if (dtype == "F64" || dtype == "I64") return 8;
  if (dtype == "F32" || dtype == "I32") return 4;
  if (dtype == "F16" || dtype == "BF16" || dtype == "I16") return 2;
  if (dtype == "I8" || dtype == "U8" || dtype == "BOOL") return 1;
  return 0;
}

namespace {
float halfToFloat(std::uint16_t h) {
  std::uint32_t sign = static_cast<std::uint32_t>(h & 0x8000) << 16;
  std::uint32_t exp = (h >> 10) & 0x1F;
  std::uint32_t mant = h & 0x3FF;
  std::uint32_t bits;
  if (exp == 0) {
    if (mant == 0) {
      bits = sign;
    } else {  // subnormal
      int e = -1;
      do {
        ++e;
        mant <<= 1;
      } while ((mant & 0x400) == 0);
      mant &= 0x3FF;
      bits = sign | (static_cast<std::uint32_t>(127 - 15 - e) << 23) | (mant << 13);
    }
  } else if (exp == 31) {
    bits = sign | 0x7F800000u | (mant << 13);
  } else {
    bits = sign | ((exp + 127 - 15) << 23) | (mant << 13);
  }
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}
}  // namespace

float readElement(const unsigned char* p, const std::string& dtype) {
  if (dtype == "F32") {
    float f;
    std::memcpy(&f, p, 4);
    return f;
  }
  if (dtype == "F64") {
    double d;
    std::memcpy(&d, p, 8);
    return static_cast<float>(d);
  }
  if (dtype == "F16") {
    std::uint16_t h;
    std::memcpy(&h, p, 2);
    return halfToFloat(h);
  }
  if (dtype == "BF16") {
    std::uint32_t bits = static_cast<std::uint32_t>(p[0] | (p[1] << 8)) << 16;
    float f;
    std::memcpy(&f, &bits, 4);
    return f;
  }
  if (dtype == "I64") {
    std::int64_t v;
    std::memcpy(&v, p, 8);
    return static_cast<float>(v);
  }
  if (dtype == "I32") {
    std::int32_t v;
    std::memcpy(&v, p, 4);
    return static_cast<float>(v);
  }
  if (dtype == "I16") {
    std::int16_t v;
    std::memcpy(&v, p, 2);
    return static_cast<float>(v);
  }
  if (dtype == "I8") return static_cast<float>(static_cast<std::int8_t>(p[0]));
  if (dtype == "U8" || dtype == "BOOL") return static_cast<float>(p[0]);
  REEF_FAIL("internal: unknown dtype ", dtype);
}

void stripModulePrefix(StateDict& sd) {
  if (sd.empty()) return;
  const std::string prefix = "module.";
  for (const auto& n : sd.names())
    if (n.compare(0, prefix.size(), prefix) != 0) return;
  StateDict out;
  for (const auto& n : sd.names()) out.set(n.substr(prefix.size()), std::move(*sd.find(n)));
  sd = std::move(out);
}

}  // namespace detail

StateDict parseSafetensors(const std::string& bytes, const std::string& what) {
  REEF_CHECK(bytes.size() >= 8, what, ": not a .safetensors file (shorter than its 8-byte header length)");
  std::uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | static_cast<unsigned char>(bytes[static_cast<size_t>(i)]);
  REEF_CHECK(n >= 2 && n <= 100u * 1024 * 1024, what, ": not a .safetensors file (header length ", n, ")");
  REEF_CHECK(n <= bytes.size() - 8, what, ": truncated .safetensors file (header of ", n, " bytes, file of ",
             bytes.size(), ")");
  Json header = Json::parse(bytes.substr(8, n), what + " header");
  const size_t dataStart = 8 + static_cast<size_t>(n);
  const std::uint64_t dataSize = bytes.size() - dataStart;
  StateDict sd;
  for (const auto& [name, entry] : header.members(what + " header")) {
    if (name == "__metadata__") continue;
    const std::string ctx = what + ": tensor '" + name + "'";
    REEF_CHECK(entry.isObject(), ctx, ": header entry is not an object");
    const Json* dt = entry.find("dtype");
    const Json* sh = entry.find("shape");
    const Json* off = entry.find("data_offsets");
    REEF_CHECK(dt && sh && off, ctx, ": header entry lacks dtype, shape or data_offsets");
    WeightTensor t;
    t.dtype = dt->asString(ctx + " dtype");
    const int esize = detail::dtypeSize(t.dtype);
    REEF_CHECK(esize > 0, ctx, ": unsupported dtype ", t.dtype);
    std::int64_t numel = 1;
    for (const auto& d : sh->items(ctx + " shape")) {
      std::int64_t v = d.asInt(ctx + " shape");
      REEF_CHECK(v >= 0 && v <= (std::int64_t(1) << 31), ctx, ": bad dimension ", v);
      numel *= v;
      REEF_CHECK(numel <= (std::int64_t(1) << 31), ctx, ": too many elements");
      t.shape.push_back(v);
    }
    REEF_CHECK(t.shape.size() <= 8, ctx, ": more than 8 dimensions");
    const auto& o = off->items(ctx + " data_offsets");
    REEF_CHECK(o.size() == 2, ctx, ": data_offsets must have two entries");
    std::int64_t b = o[0].asInt(ctx + " data_offsets"), e = o[1].asInt(ctx + " data_offsets");
    REEF_CHECK(b >= 0 && e >= b && static_cast<std::uint64_t>(e) <= dataSize, ctx, ": data_offsets [", b, ", ", e,
               "] outside the data (", dataSize, " bytes; truncated file?)");
    REEF_CHECK(e - b == numel * esize, ctx, ": data_offsets span ", e - b, " bytes but shape ", t.shapeString(),
               " of ", t.dtype, " needs ", numel * esize);
    t.data.resize(static_cast<size_t>(numel));
    const auto* p = reinterpret_cast<const unsigned char*>(bytes.data()) + dataStart + b;
    if (t.dtype == "F32") {
      std::memcpy(t.data.data(), p, static_cast<size_t>(numel) * 4);
    } else {
      for (std::int64_t i = 0; i < numel; ++i) t.data[static_cast<size_t>(i)] = detail::readElement(p + i * esize, t.dtype);
    }
    REEF_CHECK(sd.find(name) == nullptr, ctx, ": duplicate name");
    sd.set(name, std::move(t));
  }
  REEF_CHECK(!sd.empty(), what, ": the .safetensors file holds no tensors");
  detail::stripModulePrefix(sd);
  return sd;
}

StateDict parseWeights(const std::string& bytes, const std::string& what, std::string* format) {
  auto starts = [&](const char* magic, size_t n) { return bytes.size() >= n && std::memcmp(bytes.data(), magic, n) == 0; };
  std::string fmt;
  StateDict sd;
  if (starts("PK\x03\x04", 4)) {
    fmt = "pth-zip";
    sd = parseTorchZip(bytes, what);
  } else if (starts("\x80\x02\x8a\x0a", 4)) {
    fmt = "pth-legacy";
    sd = parseTorchLegacy(bytes, what);
  } else if (bytes.size() > 9 && bytes[8] == '{') {
    fmt = "safetensors";
    sd = parseSafetensors(bytes, what);
  } else {
    REEF_FAIL(what, ": not a weight file (neither a PyTorch .pth state dict nor .safetensors)");
  }
  if (format) *format = fmt;
  return sd;
}

WeightFile readWeightFile(const std::string& path) {
  WeightFile f;
  f.path = path;
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode))
    REEF_CHECK(st.st_size <= (std::int64_t(4) << 30), path, ": ", st.st_size / (1 << 20),
               " MiB is far too large for a resnet18 weight file (about 45 MiB); not a weight file?");
  std::string bytes = readFile(path);
  f.bytes = static_cast<std::int64_t>(bytes.size());
  f.sha256 = sha256Hex(bytes);
  f.tensors = parseWeights(bytes, path, &f.format);
  return f;
}

std::string serializeSafetensors(const StateDict& tensors, const std::map<std::string, std::string>& metadata) {
  Json header = Json::object();
  if (!metadata.empty()) {
    Json meta = Json::object();
    for (const auto& [k, v] : metadata) meta.set(k, v);
    header.set("__metadata__", meta);
  }
  std::int64_t offset = 0;
  for (const auto& name : tensors.names()) {
    const WeightTensor& t = *tensors.find(name);
    REEF_CHECK(static_cast<std::int64_t>(t.data.size()) == t.numel(), "tensor ", name, ": ", t.data.size(),
               " values for shape ", t.shapeString());
    const bool i64 = t.dtype == "I64";
    Json shape = Json::array();
    for (auto s : t.shape) shape.push(s);
    std::int64_t size = t.numel() * (i64 ? 8 : 4);
    header.set(name, Json::object()
                         .set("dtype", i64 ? "I64" : "F32")
                         .set("shape", shape)
                         .set("data_offsets", Json::array().push(offset).push(offset + size)));
    offset += size;
  }
  std::string h = header.dump();
  while ((8 + h.size()) % 8 != 0) h += ' ';
  std::string out;
  out.reserve(8 + h.size() + static_cast<size_t>(offset));
  std::uint64_t n = h.size();
  for (int i = 0; i < 8; ++i) out += static_cast<char>((n >> (8 * i)) & 0xFF);
  out += h;
  for (const auto& name : tensors.names()) {
    const WeightTensor& t = *tensors.find(name);
    if (t.dtype == "I64") {
      for (float v : t.data) {
        std::int64_t i = static_cast<std::int64_t>(v);
        out.append(reinterpret_cast<const char*>(&i), 8);
      }
    } else {
      out.append(reinterpret_cast<const char*>(t.data.data()), t.data.size() * 4);
    }
  }
  return out;
}

void writeSafetensors(const std::string& path, const StateDict& tensors, const std::map<std::string, std::string>& metadata) {
  writeFileAtomic(path, serializeSafetensors(tensors, metadata));
}

std::string tensorsSha256(const StateDict& tensors, const std::vector<std::string>& names) {
  Sha256 h;
  for (const auto& name : names) {
    const WeightTensor* t = tensors.find(name);
    REEF_CHECK(t, "internal: tensorsSha256: no tensor ", name);
    h.update(name);
    h.update(t->shapeString());
    h.update(t->data.data(), t->data.size() * sizeof(float));
  }
  return h.hex();
}

}  // namespace reef
