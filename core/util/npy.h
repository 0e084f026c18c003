#pragma once
// Reading and writing NumPy .npy files (format versions 1.0-3.0, C order, little-endian
// float32/float64/int32/int64/uint8). Used for descriptors (`reefsearch describe`), linkage input and
// output (`reefsearch linkage`) and test references written by Python. Fortran-order, big-endian,
// object or structured arrays are refused with a message naming the file.

#include <cstdint>
#include <string>
#include <vector>

namespace reef {

struct NpyArray {
  std::vector<std::int64_t> shape;
  // Values converted to double on load (exact for every supported dtype but int64 > 2^53).
  std::vector<double> data;
  std::string dtype;  // descr as in the file: "<f4", "<f8", "<i4", "<i8", "|u1"

  std::int64_t size() const;
};

// Throws reef::Error with the path on any problem (missing, truncated, unsupported dtype).
NpyArray readNpy(const std::string& path);
// A float32 or float64 array read as float32 straight into memory (no double copy of the whole
// file): for large matrices (`reefsearch linkage` of 10^6 x 768). Other dtypes are refused.
struct NpyFloats {
  std::vector<std::int64_t> shape;
  std::vector<float> data;
  std::string dtype;
};
NpyFloats readNpyF32(const std::string& path);
// Parses an in-memory .npy image (the fuzzable core of readNpy); `what` names it in messages.
NpyArray parseNpy(const std::string& bytes, const std::string& what);

// Writes C-order arrays. Throws reef::Error if the file cannot be written; writes to a temporary
// file and renames so a failed write never leaves a truncated file behind.
void writeNpyF32(const std::string& path, const std::vector<std::int64_t>& shape, const float* data);
void writeNpyF64(const std::string& path, const std::vector<std::int64_t>& shape, const double* data);

}  // namespace reef
