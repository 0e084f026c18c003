#pragma once
// A small JSON value for machine-readable output (`--json`) and the parameter records stored with
// every artefact. Objects keep insertion order so output is stable and diffable.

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
  Json(int v) : m_type(Type::Number), m_number(v), m_integral(true) {}
  Json(std::int64_t v) : m_type(Type::Number), m_number(static_cast<double>(v)), m_integral(true) {}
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

  // Reading (throw reef::Error on a type mismatch or a missing key).
  bool asBool() const;
  double asDouble() const;
  std::int64_t asInt() const;
  const std::string& asString() const;
  const std::vector<Json>& items() const;                              // array elements
  const std::vector<std::pair<std::string, Json>>& fields() const;     // object fields in order
  bool has(const std::string& key) const;
  const Json& operator[](const std::string& key) const;                // object member
  const Json& operator[](size_t index) const;                          // array element
  size_t size() const;                                                 // array or object size

  // Parses JSON text (RFC 8259; depth-limited). Throws reef::Error naming `what` and the offset.
  static Json parse(const std::string& text, const std::string& what = "JSON");
  // Compact (indent < 0) or pretty-printed text.
  std::string dump(int indent = -1) const;

 private:
  void write(std::string& out, int indent, int depth) const;
  Type m_type = Type::Null;
  bool m_bool = false;
  double m_number = 0;
  bool m_integral = false;
  std::string m_string;
  std::vector<Json> m_items;
  std::vector<std::pair<std::string, Json>> m_fields;
};

// Escapes a string as a JSON string literal (with quotes).
std::string jsonQuote(const std::string& s);

}  // namespace reef
