#pragma once
// A small, strict JSON reader (RFC 8259) for the headers of .safetensors files and the parameter
// records stored with models. Fuzz-safe: any input either parses or throws reef::Error with the
// byte offset; nesting is limited (kMaxDepth) so hostile input cannot exhaust the stack.
// Writing JSON is core/util/json.h's job; this is the reading half.

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace reef {

class JsonValue {
 public:
  enum class Type { Null, Bool, Number, String, Array, Object };
  static constexpr int kMaxDepth = 64;

  Type type() const { return m_type; }
  bool isNull() const { return m_type == Type::Null; }
  bool isObject() const { return m_type == Type::Object; }
  bool isArray() const { return m_type == Type::Array; }
  bool isString() const { return m_type == Type::String; }
  bool isNumber() const { return m_type == Type::Number; }

  // Typed access: throw reef::Error("<what>: expected ...") on a type mismatch.
  bool asBool(const std::string& what) const;
  double asNumber(const std::string& what) const;
  // An integer: the literal had no fraction/exponent and fits in int64 exactly.
  std::int64_t asInt(const std::string& what) const;
  const std::string& asString(const std::string& what) const;
  const std::vector<JsonValue>& items(const std::string& what) const;
  // Object members in file order (duplicate keys are refused by the parser).
  const std::vector<std::pair<std::string, JsonValue>>& members(const std::string& what) const;
  // Object lookup; nullptr when absent (or when this is not an object).
  const JsonValue* find(const std::string& key) const;

 private:
  friend class JsonParser;
  Type m_type = Type::Null;
  bool m_bool = false;
  double m_number = 0;
  bool m_isInt = false;
  std::int64_t m_int = 0;
  std::string m_string;
  std::vector<JsonValue> m_items;
  std::vector<std::pair<std::string, JsonValue>> m_members;
};

// Parses one JSON document (surrounding whitespace allowed, nothing else). `what` names the source
// in messages ("model.safetensors header").
JsonValue parseJson(const std::string& text, const std::string& what);

}  // namespace reef
