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

NpyArray parseNpy(const std::string& bytes, const std::string& what) {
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

void writeNpyF32(const std::string& path, const std::vector<std::int64_t>& shape, const float* data) {
  writeNpy(path, shape, "<f4", data, 4);
}
void writeNpyF64(const std::string& path, const std::vector<std::int64_t>& shape, const double* data) {
  writeNpy(path, shape, "<f8", data, 8);
}

}  // namespace reef
