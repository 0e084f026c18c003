// libFuzzer target: reef::parseWeights (core/embed/weights.h): torch zip (.pth), legacy torch
// pickles and .safetensors, detected from the content.
#include <cstdint>
#include <string>

#include "core/embed/weights.h"
#include "core/util/error.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  try {
    std::string format;
    reef::StateDict sd = reef::parseWeights(bytes, "fuzz.weights", &format);
    if (format != "pth-zip" && format != "pth-legacy" && format != "safetensors") __builtin_trap();
    for (const auto& name : sd.names()) {
      const reef::WeightTensor* t = sd.find(name);
      if (!t) __builtin_trap();
      std::int64_t n = 1;
      for (std::int64_t d : t->shape) {
        if (d < 0) __builtin_trap();
        n *= d;
      }
      if (n != t->numel() || static_cast<std::int64_t>(t->data.size()) != n) __builtin_trap();
      (void)t->shapeString();
    }
    if (!sd.empty()) (void)reef::tensorsSha256(sd, sd.names());
  } catch (const reef::Error&) {
  }
  return 0;
}
