#pragma once
// A small JSON value for machine-readable output (`--json`) and the parameter records stored with
// every artefact. Objects keep insertion order so output is stable and diffable. Reading goes
// through nlohmann/json's parser (only json.cpp includes it); writing is ours (json.cpp).

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace reef {

class Json {
 public:
  enum class Type { Null, Bool, Number, String, Array, Object };

  Json() = default;  // null
  Json(bool b) : m_type(Type::Bool), m_bool(b) {}
  Json(int v) : m_type(Type::Number), m_number(v), m_integral(true), m_int(v) {}
  Json(std::int64_t v) : m_type(Type::Number), m_number(static_cast<double>(v)), m_integral(true), m_int(v) {}
  Json(double v) : m_type(Type::Number), m_number(v) {}
  Json(const char* s) : m_type(Type::String), m_string(s) {}
  Json(std::string s) : m_type(Type::String), m_string(std::move(s)) {}

  static Json object() { Json j; j.m_type = Type::Object; return j; }
  static Json array() { Json j; j.m_type = Type::Array; return j; }

  // Object: sets (or replaces) a key. Returns *this for chaining.
  Json& set(const std::string& key, Json value);
  // Array: appends.
  Json& push(Json value);

  Type type() const { return m_type; }
  bool isNull() const { return m_type == Type::Null; }
  bool isObject() const { return m_type == Type::Object; }
  bool isArray() const { return m_type == Type::Array; }
  bool isString() const { return m_type == Type::String; }
  bool isNumber() const { return m_type == Type::Number; }
  bool isIntegral() const { return m_type == Type::Number && m_integral; }  // written as / parsed from an integer

  // Reading. Each throws reef::Error("<what>: expected ...") on a type mismatch; `what` names the
  // value in messages ("model.safetensors header dtype").
  bool asBool(const std::string& what = "JSON") const;
  double asDouble(const std::string& what = "JSON") const;
  double asNumber(const std::string& what = "JSON") const { return asDouble(what); }
  // An integer: written as one, or parsed from a literal without fraction or exponent; exact over
  // the whole int64 range.
  std::int64_t asInt(const std::string& what = "JSON") const;
  const std::string& asString(const std::string& what = "JSON") const;
  const std::vector<Json>& items(const std::string& what = "JSON") const;                            // array
  const std::vector<std::pair<std::string, Json>>& members(const std::string& what = "JSON") const;  // object, in order
  const std::vector<std::pair<std::string, Json>>& fields() const { return members(); }
  bool has(const std::string& key) const;
  // Object lookup; nullptr when absent or when this is not an object.
  const Json* find(const std::string& key) const;
  const Json& operator[](const std::string& key) const;                // object member (throws if absent)
  const Json& operator[](size_t index) const;                          // array element
  size_t size() const;                                                 // array or object size

  static constexpr int kMaxDepth = 64;
  // Parses one JSON document with nlohmann/json (RFC 8259) and refuses what that allows: duplicate
  // keys and nesting deeper than kMaxDepth. String bytes that are not UTF-8 (as dump() writes a
  // name from another locale) are read back as they are. Any input either parses or throws
  // reef::Error naming `what` and, for a grammar error, the byte offset (fuzz-safe).
  static Json parse(const std::string& text, const std::string& what = "JSON");
  // Compact (indent < 0) or pretty-printed text: doubles with 9 significant digits when those read
  // back exactly, else 17 (as always); integral doubles below 2^53 as integers, NaN and infinity as
  // null, string bytes as they are (also bytes that are not UTF-8, which parse() reads back).
  std::string dump(int indent = -1) const;

 private:
  friend class JsonSaxBuilder;    // json.cpp: builds values from the parser's events
  friend class JsonByteRestorer;  // json.cpp: bytes that were not UTF-8, put back after the parse
  void write(std::string& out, int indent, int depth) const;
  Type m_type = Type::Null;
  bool m_bool = false;
  double m_number = 0;
  bool m_integral = false;
  std::int64_t m_int = 0;
  std::string m_string;
  std::vector<Json> m_items;
  std::vector<std::pair<std::string, Json>> m_fields;
};

// Escapes a string as a JSON string literal (with quotes).
std::string jsonQuote(const std::string& s);

}  // namespace reef
