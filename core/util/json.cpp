#include "core/util/json.h"

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "core/util/error.h"

#include <nlohmann/json.hpp>

namespace reef {

Json& Json::set(const std::string& key, Json value) {
  m_type = Type::Object;
  for (auto& f : m_fields) {
    if (f.first == key) {
      f.second = std::move(value);
      return *this;
    }
  }
  m_fields.emplace_back(key, std::move(value));
  return *this;
}

Json& Json::push(Json value) {
  m_type = Type::Array;
  m_items.push_back(std::move(value));
  return *this;
}

namespace {

using Ordered = nlohmann::ordered_json;

// Our value as nlohmann's (insertion order kept). Integral doubles below 2^53 are written as
// integers, as before; non-finite numbers as null (JSON has no NaN or infinity).
Ordered toNlohmann(const Json& j) {
  switch (j.type()) {
    case Json::Type::Null: return nullptr;
    case Json::Type::Bool: return j.asBool();
    case Json::Type::Number: {
      const double d = j.asDouble();
      if (!std::isfinite(d)) return nullptr;
      if (j.isIntegral()) return j.asInt();
      if (std::fabs(d) < 9e15 && d == std::floor(d)) return static_cast<std::int64_t>(d);
      return d;
    }
    case Json::Type::String: return j.asString();
    case Json::Type::Array: {
      Ordered a = Ordered::array();
      for (const auto& v : j.items()) a.push_back(toNlohmann(v));
      return a;
    }
    case Json::Type::Object: {
      Ordered o = Ordered::object();
      for (const auto& [k, v] : j.members()) o.emplace(k, toNlohmann(v));
      return o;
    }
  }
  return nullptr;
}

// Bytes that are not UTF-8 (a file name from another locale) are written as U+FFFD.
constexpr auto kInvalidUtf8 = nlohmann::json::error_handler_t::replace;

}  // namespace

std::string jsonQuote(const std::string& s) { return Ordered(s).dump(-1, ' ', false, kInvalidUtf8); }

std::string Json::dump(int indent) const { return toNlohmann(*this).dump(indent, ' ', false, kInvalidUtf8); }

bool Json::asBool(const std::string& what) const {
  REEF_CHECK(m_type == Type::Bool, what, ": expected a boolean");
  return m_bool;
}
double Json::asDouble(const std::string& what) const {
  REEF_CHECK(m_type == Type::Number, what, ": expected a number");
  return m_number;
}
std::int64_t Json::asInt(const std::string& what) const {
  REEF_CHECK(m_type == Type::Number && m_integral, what, ": expected an integer");
  return m_int;
}
const std::string& Json::asString(const std::string& what) const {
  REEF_CHECK(m_type == Type::String, what, ": expected a string");
  return m_string;
}
const std::vector<Json>& Json::items(const std::string& what) const {
  REEF_CHECK(m_type == Type::Array, what, ": expected an array");
  return m_items;
}
const std::vector<std::pair<std::string, Json>>& Json::members(const std::string& what) const {
  REEF_CHECK(m_type == Type::Object, what, ": expected an object");
  return m_fields;
}
bool Json::has(const std::string& key) const { return find(key) != nullptr; }
const Json* Json::find(const std::string& key) const {
  if (m_type != Type::Object) return nullptr;
  for (auto& f : m_fields)
    if (f.first == key) return &f.second;
  return nullptr;
}
const Json& Json::operator[](const std::string& key) const {
  REEF_CHECK(m_type == Type::Object, "JSON: expected an object with key '", key, "'");
  const Json* v = find(key);
  REEF_CHECK(v, "JSON: missing key '", key, "'");
  return *v;
}
const Json& Json::operator[](size_t index) const {
  const auto& v = items();
  REEF_CHECK(index < v.size(), "JSON: index ", index, " out of range");
  return v[index];
}
size_t Json::size() const {
  if (m_type == Type::Array) return m_items.size();
  if (m_type == Type::Object) return m_fields.size();
  return 0;
}

// Builds our value from nlohmann's SAX events. nlohmann checks the grammar (RFC 8259), escapes,
// surrogates, UTF-8 and number ranges; this adds what it allows and we do not: duplicate keys and
// nesting deeper than kMaxDepth. Integers keep their exact int64 value.
class JsonSaxBuilder {
 public:
  using Sax = nlohmann::json::json_sax_t;
  explicit JsonSaxBuilder(const std::string& what) : m_what(what) {}

  bool null() { return add(Json()); }
  bool boolean(bool b) { return add(Json(b)); }
  bool number_integer(Sax::number_integer_t v) { return add(Json(static_cast<std::int64_t>(v))); }
  bool number_unsigned(Sax::number_unsigned_t v) {
    if (v <= static_cast<std::uint64_t>(INT64_MAX)) return add(Json(static_cast<std::int64_t>(v)));
    return add(Json(static_cast<double>(v)));
  }
  bool number_float(Sax::number_float_t v, const Sax::string_t&) { return add(Json(static_cast<double>(v))); }
  // Copied, not moved: the lexer keeps its token buffer's capacity for the next string.
  bool string(Sax::string_t& s) { return add(Json(s)); }
  bool binary(Sax::binary_t&) { return fail("binary value"); }
  bool start_object(std::size_t) { return open(Json::object()); }
  bool start_array(std::size_t) { return open(Json::array()); }
  bool key(Sax::string_t& k) {
    if (m_stack.back().has(k)) return fail("duplicate key '" + k + "'");
    m_keys.back().assign(k);
    return true;
  }
  bool end_object() { return close(); }
  bool end_array() { return close(); }
  bool parse_error(std::size_t position, const std::string&, const nlohmann::detail::exception& e) {
    // nlohmann's message starts "[json.exception.parse_error.101] parse error at line 1, column 2: ".
    std::string why = e.what();
    auto colon = why.find(": ");
    if (colon != std::string::npos) why = why.substr(colon + 2);
    m_errorOffset = position;
    return fail(why);
  }

  Json take(bool parsed) {
    if (m_error.empty() && parsed) return std::move(m_root);
    const std::string why = m_error.empty() ? "parse error" : m_error;
    if (m_errorOffset) REEF_FAIL(m_what, ": invalid JSON at offset ", m_errorOffset, " (", why, ")");
    REEF_FAIL(m_what, ": invalid JSON (", why, ")");
  }

 private:
  bool fail(const std::string& why) {
    if (m_error.empty()) m_error = why;
    return false;
  }
  bool open(Json container) {
    if (m_stack.size() >= static_cast<size_t>(Json::kMaxDepth)) return fail("nested too deep: more than " + std::to_string(Json::kMaxDepth) + " levels");
    m_stack.push_back(std::move(container));
    m_keys.emplace_back();
    return true;
  }
  bool close() {
    Json done = std::move(m_stack.back());
    m_stack.pop_back();
    m_keys.pop_back();
    return add(std::move(done));
  }
  bool add(Json v) {
    if (m_stack.empty()) {
      m_root = std::move(v);
      return true;
    }
    Json& top = m_stack.back();
    if (top.isArray()) top.m_items.push_back(std::move(v));
    else top.m_fields.emplace_back(m_keys.back(), std::move(v));  // key() refused a duplicate
    return true;
  }
  std::string m_what;
  std::vector<Json> m_stack;
  std::vector<std::string> m_keys;
  Json m_root;
  std::string m_error;
  std::size_t m_errorOffset = 0;  // nlohmann's position of a grammar error (0: not known)
};

Json Json::parse(const std::string& text, const std::string& what) {
  JsonSaxBuilder b(what);
  bool ok = false;
  try {
    ok = nlohmann::json::sax_parse(text, &b, nlohmann::json::input_format_t::json, /*strict=*/true);
  } catch (const nlohmann::json::exception& e) {
    REEF_FAIL(what, ": invalid JSON (", e.what(), ")");
  }
  return b.take(ok);
}

}  // namespace reef
