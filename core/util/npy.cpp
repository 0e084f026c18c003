#include "core/util/npy.h"

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "core/util/error.h"
#include "core/util/fileio.h"

namespace reef {

std::int64_t NpyArray::size() const {
  std::int64_t n = 1;
  for (auto s : shape) n *= s;
  return n;
}

namespace {

std::string headerValue(const std::string& header, const std::string& key, const std::string& what) {
  auto pos = header.find("'" + key + "'");
  REEF_CHECK(pos != std::string::npos, what, ": not a valid .npy file (no '", key, "' in header)");
  pos = header.find(':', pos);
  REEF_CHECK(pos != std::string::npos, what, ": not a valid .npy file (bad header)");
  ++pos;
  while (pos < header.size() && header[pos] == ' ') ++pos;
  if (pos < header.size() && header[pos] == '(') {
    auto end = header.find(')', pos);
    REEF_CHECK(end != std::string::npos, what, ": not a valid .npy file (bad shape)");
    return header.substr(pos, end - pos + 1);
  }
  auto end = header.find_first_of(",}", pos);
  REEF_CHECK(end != std::string::npos, what, ": not a valid .npy file (bad header)");
  return header.substr(pos, end - pos);
}

template <typename T>
void convert(const char* src, std::int64_t n, std::vector<double>& out) {
  out.resize(static_cast<size_t>(n));
  for (std::int64_t i = 0; i < n; ++i) {
    T v;
    std::memcpy(&v, src + i * static_cast<std::int64_t>(sizeof(T)), sizeof(T));
    out[static_cast<size_t>(i)] = static_cast<double>(v);
  }
}

std::string shapeString(const std::vector<std::int64_t>& shape) {
  std::ostringstream s;
  s << "(";
  for (size_t i = 0; i < shape.size(); ++i) s << shape[i] << (shape.size() == 1 || i + 1 < shape.size() ? ", " : "");
  s << ")";
  std::string r = s.str();
  if (shape.size() > 1 && r.size() > 2 && r[r.size() - 2] == ' ') r.erase(r.size() - 3, 2);
  return r;
}

void writeNpy(const std::string& path, const std::vector<std::int64_t>& shape, const char* descr,
              const void* data, size_t itemSize) {
  std::string header = std::string("{'descr': '") + descr + "', 'fortran_order': False, 'shape': " +
                       shapeString(shape) + ", }";
  size_t total = 10 + header.size() + 1;
  size_t pad = (64 - total % 64) % 64;
  header.append(pad, ' ');
  header.push_back('\n');
  std::string out("\x93NUMPY\x01\x00", 8);
  auto hl = static_cast<std::uint16_t>(header.size());
  out.push_back(static_cast<char>(hl & 0xff));
  out.push_back(static_cast<char>(hl >> 8));
  out += header;
  std::int64_t n = 1;
  for (auto s : shape) n *= s;
  out.append(static_cast<const char*>(data), static_cast<size_t>(n) * itemSize);
  writeFileAtomic(path, out);
}

}  // namespace

namespace {

// The header of an .npy image: shape and dtype (no data); *dataOffset where the data starts and
// *item the bytes per value. Needs only the header's bytes.
NpyArray parseNpyHeader(const std::string& bytes, const std::string& what, size_t* dataOffset, size_t* itemBytes) {
  REEF_CHECK(bytes.size() >= 10 && bytes.compare(0, 6, "\x93NUMPY") == 0, what,
             ": not a .npy file (bad magic)");
  int major = static_cast<unsigned char>(bytes[6]);
  size_t headerLen = 0, offset = 0;
  if (major == 1) {
    headerLen = static_cast<unsigned char>(bytes[8]) | (static_cast<unsigned char>(bytes[9]) << 8);
    offset = 10;
  } else if (major == 2 || major == 3) {
    REEF_CHECK(bytes.size() >= 12, what, ": truncated .npy header");
    headerLen = 0;
    for (int i = 3; i >= 0; --i) headerLen = (headerLen << 8) | static_cast<unsigned char>(bytes[8 + i]);
    offset = 12;
  } else {
    REEF_FAIL(what, ": unsupported .npy version ", major);
  }
  REEF_CHECK(headerLen <= bytes.size() - offset, what, ": truncated .npy header");
  std::string header = bytes.substr(offset, headerLen);
  offset += headerLen;

  NpyArray a;
  std::string descr = headerValue(header, "descr", what);
  if (descr.size() >= 2 && (descr.front() == '\'' || descr.front() == '"')) descr = descr.substr(1, descr.size() - 2);
  a.dtype = descr;
  std::string fortran = headerValue(header, "fortran_order", what);
  REEF_CHECK(fortran.find("False") != std::string::npos, what,
             ": Fortran-order arrays are not supported (save with numpy.ascontiguousarray)");
  std::string shape = headerValue(header, "shape", what);
  REEF_CHECK(shape.size() >= 2 && shape.front() == '(' && shape.back() == ')', what,
             ": not a valid .npy file (bad shape ", shape, ")");
  {
    std::string inner = shape.substr(1, shape.size() - 2);
    std::int64_t nonZero = 1;  // product of the non-zero extents: must fit, in bytes, in an int64
    std::stringstream ss(inner);
    std::string tok;
    while (std::getline(ss, tok, ',')) {
      auto b = tok.find_first_not_of(' ');
      if (b == std::string::npos) continue;
      tok = tok.substr(b);
      char* end = nullptr;
      long long v = std::strtoll(tok.c_str(), &end, 10);
      REEF_CHECK(end != tok.c_str() && v >= 0 && v < (1LL << 40), what, ": bad shape ", shape);
      if (v > 0) {
        REEF_CHECK(nonZero <= (INT64_MAX / 8) / v, what, ": bad shape ", shape, " (too many elements)");
        nonZero *= v;
      }
      a.shape.push_back(v);
    }
  }
  size_t item = 0;
  if (descr == "<f4") item = 4;
  else if (descr == "<f8") item = 8;
  else if (descr == "<i4") item = 4;
  else if (descr == "<i8") item = 8;
  else if (descr == "|u1" || descr == "<u1") item = 1;
  else REEF_FAIL(what, ": unsupported dtype ", descr, " (use float32, float64, int32, int64 or uint8)");
  *dataOffset = offset;
  *itemBytes = item;
  return a;
}

}  // namespace

NpyArray parseNpy(const std::string& bytes, const std::string& what) {
  size_t offset = 0, item = 0;
  NpyArray a = parseNpyHeader(bytes, what, &offset, &item);
  const std::string& descr = a.dtype;
  const std::string shape = "(" + [&] {
    std::string t;
    for (auto v : a.shape) t += std::to_string(v) + ",";
    return t;
  }() + ")";
  std::int64_t n = a.size();
  REEF_CHECK(n >= 0 && static_cast<double>(n) * item <= static_cast<double>(bytes.size() - offset), what,
             ": truncated .npy data (shape ", shape, " needs ", n * static_cast<std::int64_t>(item),
             " bytes, file has ", bytes.size() - offset, ")");
  const char* src = bytes.data() + offset;
  if (descr == "<f4") convert<float>(src, n, a.data);
  else if (descr == "<f8") convert<double>(src, n, a.data);
  else if (descr == "<i4") convert<std::int32_t>(src, n, a.data);
  else if (descr == "<i8") convert<std::int64_t>(src, n, a.data);
  else convert<std::uint8_t>(src, n, a.data);
  return a;
}

NpyArray readNpy(const std::string& path) { return parseNpy(readFile(path), path); }

NpyFloats readNpyF32(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  REEF_CHECK(in, path, ": cannot open");
  in.seekg(0, std::ios::end);
  const auto fileSize = static_cast<std::uint64_t>(in.tellg());
  in.seekg(0);
  std::string head(static_cast<size_t>(std::min<std::uint64_t>(fileSize, 1 << 20)), '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  size_t offset = 0, item = 0;
  const NpyArray h = parseNpyHeader(head, path, &offset, &item);
  REEF_CHECK(h.dtype == "<f4" || h.dtype == "<f8", path, ": expected float32 or float64, got ", h.dtype);
  NpyFloats out;
  out.shape = h.shape;
  out.dtype = h.dtype;
  const std::int64_t n = h.size();
  REEF_CHECK(static_cast<double>(offset) + static_cast<double>(n) * static_cast<double>(item) <= static_cast<double>(fileSize),
             path, ": truncated .npy data (needs ", n * static_cast<std::int64_t>(item), " bytes after the header, file has ",
             fileSize - offset, ")");
  out.data.resize(static_cast<size_t>(n));
  in.clear();
  in.seekg(static_cast<std::streamoff>(offset));
  if (item == 4) {
    in.read(reinterpret_cast<char*>(out.data.data()), static_cast<std::streamsize>(n * 4));
  } else {
    std::vector<double> chunk(1 << 16);
    for (std::int64_t done = 0; done < n;) {
      const std::int64_t take = std::min<std::int64_t>(n - done, static_cast<std::int64_t>(chunk.size()));
      in.read(reinterpret_cast<char*>(chunk.data()), static_cast<std::streamsize>(take * 8));
      for (std::int64_t i = 0; i < take; ++i) out.data[static_cast<size_t>(done + i)] = static_cast<float>(chunk[static_cast<size_t>(i)]);
      done += take;
    }
  }
  REEF_CHECK(in, path, ": read error in the data");
  return out;
}

void writeNpyF32(const std::string& path, const std::vector<std::int64_t>& shape, const float* data) {
  writeNpy(path, shape, "<f4", data, 4);
}
void writeNpyF64(const std::string& path, const std::vector<std::int64_t>& shape, const double* data) {
  writeNpy(path, shape, "<f8", data, 8);
}

}  // namespace reef
