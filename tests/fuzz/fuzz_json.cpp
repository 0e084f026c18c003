// libFuzzer target: reef::Json::parse (core/util/json.h), plus a dump/re-parse round trip of
// every document that parses (dump() must produce text that parse() accepts and that dumps the same).
#include <cstdint>
#include <string>

#include "core/util/error.h"
#include "core/util/json.h"

namespace {
// Reads every value once through the typed accessors (each may throw reef::Error only).
void walk(const reef::Json& j, int depth) {
  if (depth > reef::Json::kMaxDepth + 1) __builtin_trap();
  switch (j.type()) {
    case reef::Json::Type::Array:
      for (const auto& item : j.items()) walk(item, depth + 1);
      break;
    case reef::Json::Type::Object:
      for (const auto& [key, value] : j.members()) {
        if (j.find(key) == nullptr) __builtin_trap();
        walk(value, depth + 1);
      }
      break;
    case reef::Json::Type::Number:
      (void)j.asDouble();
      try {
        (void)j.asInt();
      } catch (const reef::Error&) {
      }
      break;
    case reef::Json::Type::String:
      (void)j.asString();
      break;
    case reef::Json::Type::Bool:
      (void)j.asBool();
      break;
    case reef::Json::Type::Null:
      break;
  }
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  reef::Json doc;
  try {
    doc = reef::Json::parse(text, "fuzz.json");
  } catch (const reef::Error&) {
    return 0;
  }
  walk(doc, 0);
  const std::string once = doc.dump();
  const std::string pretty = doc.dump(2);
  // What we write we must read back (a failure here is a finding, not an expected outcome).
  const reef::Json again = reef::Json::parse(once, "fuzz.json round trip");
  if (again.dump() != once) __builtin_trap();
  if (reef::Json::parse(pretty, "fuzz.json pretty round trip").dump() != once) __builtin_trap();
  return 0;
}
