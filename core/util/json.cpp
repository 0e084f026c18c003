#include "core/util/json.h"

#include <cctype>
#include <charconv>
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

// Writing stays ours: strings keep their bytes as they are (a file name from another locale that
// is not UTF-8 must come back byte for byte, and reads back: see parse), doubles as they always
// were written. nlohmann/json's writer would replace or drop such bytes and print doubles another way.
namespace {

// Appends s as a JSON string literal: runs of plain bytes in one append, escapes where needed.
void appendQuoted(std::string& out, const std::string& s) {
  out += '"';
  size_t run = 0;
  for (size_t i = 0; i < s.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (c >= 0x20 && c != '"' && c != '\\') continue;
    out.append(s, run, i - run);
    run = i + 1;
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\r': out += "\\r"; break;
      case '\t': out += "\\t"; break;
      default: {
        char buf[8];
        std::snprintf(buf, sizeof buf, "\\u%04x", c);
        out += buf;
      }
    }
  }
  out.append(s, run, s.size() - run);
  out += '"';
}

}  // namespace

std::string jsonQuote(const std::string& s) {
  std::string out;
  appendQuoted(out, s);
  return out;
}

std::string Json::dump(int indent) const {
  std::string out;
  write(out, indent, 0);
  return out;
}

void Json::write(std::string& out, int indent, int depth) const {
  auto newline = [&](int d) {
    if (indent < 0) return;
    out += '\n';
    out.append(static_cast<size_t>(indent * d), ' ');
  };
  switch (m_type) {
    case Type::Null: out += "null"; break;
    case Type::Bool: out += m_bool ? "true" : "false"; break;
    case Type::Number: {
      if (!std::isfinite(m_number)) {
        out += "null";  // JSON has no NaN or infinity
      } else if (m_integral) {
        out += std::to_string(static_cast<long long>(m_int));
      } else if (std::fabs(m_number) < 9e15 && m_number == std::floor(m_number)) {
        out += std::to_string(static_cast<long long>(m_number));  // integral doubles as integers
      } else {
        // Nine significant digits when they read back exactly (short, stable), else 17: the text
        // earlier versions wrote (%.9g / %.17g; stored records and run keys stay the same), by
        // std::to_chars, which is specified as printf's %g and needs no locale.
        char buf[40];
        auto r = std::to_chars(buf, buf + sizeof buf, m_number, std::chars_format::general, 9);
        double back = 0;
        std::from_chars(buf, r.ptr, back);
        if (back != m_number) r = std::to_chars(buf, buf + sizeof buf, m_number, std::chars_format::general, 17);
        out.append(buf, r.ptr);
      }
      break;
    }
    case Type::String: appendQuoted(out, m_string); break;
    case Type::Array: {
      out += '[';
      for (size_t i = 0; i < m_items.size(); ++i) {
        if (i) out += ',';
        newline(depth + 1);
        m_items[i].write(out, indent, depth + 1);
      }
      if (!m_items.empty()) newline(depth);
      out += ']';
      break;
    }
    case Type::Object: {
      out += '{';
      for (size_t i = 0; i < m_fields.size(); ++i) {
        if (i) out += ',';
        newline(depth + 1);
        appendQuoted(out, m_fields[i].first);
        out += indent < 0 ? ":" : ": ";
        m_fields[i].second.write(out, indent, depth + 1);
      }
      if (!m_fields.empty()) newline(depth);
      out += '}';
      break;
    }
  }
}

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
  bool start_object(std::size_t) { return open(false); }
  bool start_array(std::size_t) { return open(true); }
  // The member goes onto the scratch list with its key here and gets its value in add(), so the
  // key is copied once. A duplicate is looked for among this object's members only.
  bool key(Sax::string_t& k) {
    for (size_t i = m_frames.back().start; i < m_members.size(); ++i)
      if (m_members[i].first == k) return fail("duplicate key '" + k + "'");
    m_members.emplace_back(k, Json());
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
  // The children of the open containers wait on two scratch lists (values of arrays, members of
  // objects); a closed container takes its own from the end of the list into a vector of exactly
  // their number. Growing each container's vector as its children came was a third of the parse.
  struct Frame {
    bool array;
    size_t start;  // where this container's children begin on its scratch list
  };
  bool open(bool array) {
    if (m_frames.size() >= static_cast<size_t>(Json::kMaxDepth)) return fail("nested too deep: more than " + std::to_string(Json::kMaxDepth) + " levels");
    m_frames.push_back({array, array ? m_values.size() : m_members.size()});
    return true;
  }
  bool close() {
    const Frame f = m_frames.back();
    m_frames.pop_back();
    Json done;
    if (f.array) {
      done = Json::array();
      done.m_items.assign(std::make_move_iterator(m_values.begin() + f.start), std::make_move_iterator(m_values.end()));
      m_values.resize(f.start);
    } else {
      done = Json::object();
      done.m_fields.assign(std::make_move_iterator(m_members.begin() + f.start), std::make_move_iterator(m_members.end()));
      m_members.resize(f.start);
    }
    return add(std::move(done));
  }
  bool add(Json v) {
    if (m_frames.empty()) m_root = std::move(v);
    else if (m_frames.back().array) m_values.push_back(std::move(v));
    else m_members.back().second = std::move(v);  // key() added the member
    return true;
  }
  std::string m_what;
  std::vector<Frame> m_frames;
  std::vector<Json> m_values;
  std::vector<std::pair<std::string, Json>> m_members;
  Json m_root;
  std::string m_error;
  std::size_t m_errorOffset = 0;  // nlohmann's position of a grammar error (0: not known)
};

namespace {

// Bytes that are not UTF-8 (a file name from another locale, written byte for byte by dump()) would
// stop nlohmann's parser. Each such byte b becomes the private-use character U+F700 + b before the
// parse and is turned back into b in the strings afterwards (the same idea as Python's
// "surrogateescape"). Only a document that is not UTF-8 pays for this; in it, a real U+F780-U+F7FF
// would come back as a byte too.
constexpr unsigned kEscapeBase = 0xF700;

// The length of the valid UTF-8 sequence at s[i] (RFC 3629: no overlongs, surrogates or > U+10FFFF), 0 if none.
size_t utf8Length(const std::string& s, size_t i) {
  const auto b = [&](size_t k) { return k < s.size() ? static_cast<unsigned char>(s[k]) : 0u; };
  const unsigned c = b(i);
  auto cont = [&](size_t k, unsigned lo = 0x80, unsigned hi = 0xBF) { return b(k) >= lo && b(k) <= hi; };
  if (c < 0x80) return 1;
  if (c >= 0xC2 && c <= 0xDF) return cont(i + 1) ? 2 : 0;
  if (c == 0xE0) return cont(i + 1, 0xA0) && cont(i + 2) ? 3 : 0;
  if ((c >= 0xE1 && c <= 0xEC) || c == 0xEE || c == 0xEF) return cont(i + 1) && cont(i + 2) ? 3 : 0;
  if (c == 0xED) return cont(i + 1, 0x80, 0x9F) && cont(i + 2) ? 3 : 0;
  if (c == 0xF0) return cont(i + 1, 0x90) && cont(i + 2) && cont(i + 3) ? 4 : 0;
  if (c >= 0xF1 && c <= 0xF3) return cont(i + 1) && cont(i + 2) && cont(i + 3) ? 4 : 0;
  if (c == 0xF4) return cont(i + 1, 0x80, 0x8F) && cont(i + 2) && cont(i + 3) ? 4 : 0;
  return 0;
}

std::string escapeInvalidBytes(const std::string& text) {
  std::string out;
  out.reserve(text.size() + text.size() / 8);
  for (size_t i = 0; i < text.size();) {
    const size_t n = utf8Length(text, i);
    if (n) {
      out.append(text, i, n);
      i += n;
      continue;
    }
    const unsigned cp = kEscapeBase + static_cast<unsigned char>(text[i++]);
    out += static_cast<char>(0xE0 | (cp >> 12));
    out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  }
  return out;
}

void unescapeInvalidBytes(std::string& s) {
  std::string out;
  bool changed = false;
  for (size_t i = 0; i < s.size();) {
    const auto c0 = static_cast<unsigned char>(s[i]);
    if (c0 == 0xEF && i + 2 < s.size()) {
      const unsigned cp = ((c0 & 0x0Fu) << 12) | ((static_cast<unsigned char>(s[i + 1]) & 0x3Fu) << 6) |
                          (static_cast<unsigned char>(s[i + 2]) & 0x3Fu);
      if (cp >= kEscapeBase + 0x80 && cp <= kEscapeBase + 0xFF) {
        if (!changed) out.assign(s, 0, i);
        changed = true;
        out += static_cast<char>(cp - kEscapeBase);
        i += 3;
        continue;
      }
    }
    if (changed) out += s[i];
    ++i;
  }
  if (changed) s.swap(out);
}

}  // namespace

// Walks a parsed value and turns the escaped bytes back (unescapeInvalidBytes).
class JsonByteRestorer {
 public:
  static void run(Json& j) {
    if (j.m_type == Json::Type::String) unescapeInvalidBytes(j.m_string);
    for (auto& v : j.m_items) run(v);
    for (auto& [k, v] : j.m_fields) {
      unescapeInvalidBytes(k);
      run(v);
    }
  }
};

Json Json::parse(const std::string& text, const std::string& what) {
  auto once = [&](const std::string& t, bool* utf8Error) {
    JsonSaxBuilder b(what);
    bool ok = false;
    try {
      ok = nlohmann::json::sax_parse(t, &b, nlohmann::json::input_format_t::json, /*strict=*/true);
    } catch (const nlohmann::json::exception& e) {
      REEF_FAIL(what, ": invalid JSON (", e.what(), ")");
    }
    if (!ok && utf8Error) {
      try {
        return b.take(ok);
      } catch (const Error& e) {
        *utf8Error = std::string(e.what()).find("ill-formed UTF-8") != std::string::npos;
        if (!*utf8Error) throw;
        return Json();
      }
    }
    return b.take(ok);
  };
  bool utf8Error = false;
  Json j = once(text, &utf8Error);
  if (!utf8Error) return j;
  // Not UTF-8: a document written byte for byte from another locale's names (see above).
  j = once(escapeInvalidBytes(text), nullptr);
  JsonByteRestorer::run(j);
  return j;
}

}  // namespace reef
