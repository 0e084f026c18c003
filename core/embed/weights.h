#pragma once
// Weight files: reading torchvision/PyTorch state-dict files and .safetensors files into a plain,
// LibTorch-free tensor map, and writing .safetensors. Fuzz-safe: garbage, truncated or hostile
// files raise reef::Error naming the file and the problem, never crash or execute anything (the
// pickle reader is a data-only interpreter that knows a handful of torch globals and nothing else).
//
// Supported formats (detected from the content, not the extension):
//  - "pth-zip":    torch.save() since PyTorch 1.6 (a zip read by libzip, <prefix>/data.pkl pickled
//                  with protocol 2 + <prefix>/data/<key> raw little-endian storages);
//  - "pth-legacy": torch.save(..., _use_new_zipfile_serialization=False) (consecutive pickles
//                  followed by the raw storages);
//  - "safetensors": 8-byte little-endian header length, JSON header, raw data.
// The object may be a state dict (an OrderedDict or dict of tensors) or a checkpoint dict holding
// one under "state_dict" or "model". A "module." prefix on every name (DataParallel) is removed.

#include <cstdint>
#include <map>
#include <string>
#include <unordered_map>
#include <vector>

namespace reef {

struct WeightTensor {
  std::vector<std::int64_t> shape;  // empty = scalar (0-d)
  // Values converted to float32 in C order (exact for F32/F16/BF16 and integers below 2^24).
  std::vector<float> data;
  std::string dtype = "F32";  // as stored, safetensors spelling: F32 F64 F16 BF16 I64 I32 I16 I8 U8 BOOL
  std::int64_t numel() const;
  std::string shapeString() const;  // "[64, 3, 7, 7]"
};

// Named tensors in file order.
class StateDict {
 public:
  // Adds or replaces a tensor.
  void set(const std::string& name, WeightTensor tensor);
  const WeightTensor* find(const std::string& name) const;
  WeightTensor* find(const std::string& name);
  const std::vector<std::string>& names() const { return m_names; }
  std::size_t size() const { return m_names.size(); }
  bool empty() const { return m_names.empty(); }

 private:
  std::vector<std::string> m_names;
  std::unordered_map<std::string, WeightTensor> m_tensors;
};

struct WeightFile {
  std::string path;
  std::string format;  // "pth-zip", "pth-legacy" or "safetensors"
  std::string sha256;  // of the whole file, hex
  std::int64_t bytes = 0;
  StateDict tensors;
};

// Reads and parses a weight file (format detected from its first bytes). Throws reef::Error naming
// the path for a missing, truncated, corrupted (CRC) or foreign file.
WeightFile readWeightFile(const std::string& path);
// The same on bytes in memory; `what` names the source in messages. Returns the format in *format.
StateDict parseWeights(const std::string& bytes, const std::string& what, std::string* format = nullptr);
StateDict parseTorchZip(const std::string& bytes, const std::string& what);
StateDict parseTorchLegacy(const std::string& bytes, const std::string& what);
StateDict parseSafetensors(const std::string& bytes, const std::string& what);

// Serialises to .safetensors (F32 tensors, I64 ones stay I64), with optional string metadata.
std::string serializeSafetensors(const StateDict& tensors, const std::map<std::string, std::string>& metadata = {});
// Atomic write (core/util/fileio.h).
void writeSafetensors(const std::string& path, const StateDict& tensors,
                      const std::map<std::string, std::string>& metadata = {});

// SHA-256 over the given tensors in the given order (name, shape and float32 little-endian values):
// the identity of a set of weights independent of the file format that carried them. Throws
// reef::Error if a name is missing.
std::string tensorsSha256(const StateDict& tensors, const std::vector<std::string>& names);

}  // namespace reef
