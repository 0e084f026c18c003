// libFuzzer target: reef::parseNpy (core/util/npy.h), the in-memory core of readNpy.
#include <cmath>
#include <cstdint>
#include <string>

#include "core/util/error.h"
#include "core/util/npy.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  try {
    reef::NpyArray a = reef::parseNpy(bytes, "fuzz.npy");
    // The result must be self-consistent: the shape's product is the number of values.
    std::int64_t n = 1;
    for (std::int64_t d : a.shape) {
      if (d < 0) __builtin_trap();
      n *= d;
    }
    if (n != a.size() || static_cast<std::int64_t>(a.data.size()) != n) __builtin_trap();
    volatile double sink = 0;
    for (double v : a.data) sink = sink + (std::isnan(v) ? 0.0 : 1.0);
  } catch (const reef::Error&) {
  }
  return 0;
}
