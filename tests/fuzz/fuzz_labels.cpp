// libFuzzer target: reef::readGroundTruth (core/project/simulate.h), the labels CSV
// ("sequence_id,class", RFC 4180 quoting) of `reefsearch simulate`. It only reads from a path, so
// the bytes go to a temporary file first.
#include <cstdint>
#include <cstdio>
#include <string>

#include "core/project/simulate.h"
#include "core/util/error.h"
#include "fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = reef_fuzz::tempDir() + "/labels.csv";
  reef_fuzz::writeBytes(path, data, size);
  try {
    auto truth = reef::readGroundTruth(path);
    if (truth.empty()) __builtin_trap();  // documented: no rows is an error
    for (const auto& [id, name] : truth)
      if (name.empty()) __builtin_trap();
  } catch (const reef::Error&) {
  }
  std::remove(path.c_str());
  return 0;
}
