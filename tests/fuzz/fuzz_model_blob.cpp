// libFuzzer target: reef::parseModelBlob (core/embed/model_blob.h), the model inside a dive pack and
// a project's models: any byte string either parses into a blob with a known backend or throws
// reef::Error. A parsed blob's own serialisation must parse back to the same blob.
#include <cstdint>
#include <string>

#include "core/embed/model_blob.h"
#include "core/util/error.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  try {
    reef::ModelBlob b = reef::parseModelBlob(bytes, "fuzz.blob");
    if (b.backend != "resnet18" && b.backend != "classic") __builtin_trap();
    reef::ModelBlob again = reef::parseModelBlob(reef::serializeModelBlob(b), "fuzz.blob (round trip)");
    if (again.name != b.name || again.backend != b.backend || again.weights != b.weights ||
        again.params.dump() != b.params.dump())
      __builtin_trap();
  } catch (const reef::Error&) {
  }
  return 0;
}
