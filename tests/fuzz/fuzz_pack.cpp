// libFuzzer target: reef::parsePack (core/search/pack.h), the dive pack reader: any byte string
// either parses into a consistent pack (at least one exemplar, grids of the sizes they claim,
// positive weights) or throws reef::Error.
//
// A mutated pack almost never carries a matching SHA-256, so on its own the fuzzer would only ever
// reach the checksum refusal. Each input is therefore parsed twice: as it is, and with the correct
// checksum appended (the input taken as the bytes before the checksum), which lets mutations reach
// the header JSON, the model blob and the grids behind the check.
#include <cstdint>
#include <string>

#include "core/embed/sha256.h"
#include "core/search/pack.h"
#include "core/util/error.h"

namespace {

void parseOne(const std::string& bytes) {
  try {
    reef::DivePack p = reef::parsePack(bytes, "fuzz.pack");
    if (p.exemplars.empty()) __builtin_trap();
    for (const auto& g : p.exemplars)
      if (g.data.size() != static_cast<std::size_t>(g.channels) * g.rows * g.cols || !(g.weight > 0)) __builtin_trap();
    (void)reef::packSummary(p).dump();
  } catch (const reef::Error&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  parseOne(bytes);
  reef::Sha256 sha;
  sha.update(bytes);
  const auto digest = sha.digest();
  parseOne(bytes + std::string(reinterpret_cast<const char*>(digest.data()), digest.size()));
  return 0;
}
