#include "core/util/json.h"

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "core/util/error.h"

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

std::string jsonQuote(const std::string& s) {
  std::string out = "\"";
  for (unsigned char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\r': out += "\\r"; break;
      case '\t': out += "\\t"; break;
      default:
        if (c < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out += buf;
        } else {
          out += static_cast<char>(c);
        }
    }
  }
  out += '"';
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
        out += "null";
      } else if (m_integral) {
        out += std::to_string(static_cast<long long>(m_int));
      } else if (std::fabs(m_number) < 9e15 && m_number == std::floor(m_number)) {
        out += std::to_string(static_cast<long long>(m_number));
      } else {
        // Nine significant digits when they are exact (short, stable output), otherwise 17: a
        // double written here must read back as the same double.
        char buf[32];
        std::snprintf(buf, sizeof buf, "%.9g", m_number);
        if (std::strtod(buf, nullptr) != m_number) std::snprintf(buf, sizeof buf, "%.17g", m_number);
        out += buf;
      }
      break;
    }
    case Type::String: out += jsonQuote(m_string); break;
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
        out += jsonQuote(m_fields[i].first);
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

namespace {

class Parser {
 public:
  Parser(const std::string& text, const std::string& what) : m_s(text), m_what(what) {}
  Json document() {
    Json v = value(0);
    space();
    if (m_pos != m_s.size()) fail("trailing characters");
    return v;
  }

 private:
  [[noreturn]] void fail(const char* why) const { REEF_FAIL(m_what, ": invalid JSON at offset ", m_pos, " (", why, ")"); }
  void space() {
    while (m_pos < m_s.size() && (m_s[m_pos] == ' ' || m_s[m_pos] == '\n' || m_s[m_pos] == '\r' || m_s[m_pos] == '\t')) ++m_pos;
  }
  bool literal(const char* word) {
    size_t n = std::strlen(word);
    if (m_s.compare(m_pos, n, word) == 0) {
      m_pos += n;
      return true;
    }
    return false;
  }
  Json value(int depth) {
    if (depth >= Json::kMaxDepth) fail("nested too deep");
    space();
    if (m_pos >= m_s.size()) fail("unexpected end");
    char c = m_s[m_pos];
    if (c == '{') {
      ++m_pos;
      Json obj = Json::object();
      space();
      if (m_pos < m_s.size() && m_s[m_pos] == '}') {
        ++m_pos;
        return obj;
      }
      for (;;) {
        space();
        if (m_pos >= m_s.size() || m_s[m_pos] != '"') fail("expected a key");
        std::string key = string();
        if (obj.has(key)) fail("duplicate key");
        space();
        if (m_pos >= m_s.size() || m_s[m_pos] != ':') fail("expected ':'");
        ++m_pos;
        obj.set(key, value(depth + 1));
        space();
        if (m_pos < m_s.size() && m_s[m_pos] == ',') { ++m_pos; continue; }
        if (m_pos < m_s.size() && m_s[m_pos] == '}') { ++m_pos; return obj; }
        fail("expected ',' or '}'");
      }
    }
    if (c == '[') {
      ++m_pos;
      Json arr = Json::array();
      space();
      if (m_pos < m_s.size() && m_s[m_pos] == ']') {
        ++m_pos;
        return arr;
      }
      for (;;) {
        arr.push(value(depth + 1));
        space();
        if (m_pos < m_s.size() && m_s[m_pos] == ',') { ++m_pos; continue; }
        if (m_pos < m_s.size() && m_s[m_pos] == ']') { ++m_pos; return arr; }
        fail("expected ',' or ']'");
      }
    }
    if (c == '"') return Json(string());
    if (literal("true")) return Json(true);
    if (literal("false")) return Json(false);
    if (literal("null")) return Json();
    if (c == '-' || (c >= '0' && c <= '9')) {
      size_t start = m_pos;
      if (m_s[m_pos] == '-') ++m_pos;
      bool integral = true;
      while (m_pos < m_s.size() && std::strchr("0123456789.eE+-", m_s[m_pos])) {
        if (!std::isdigit(static_cast<unsigned char>(m_s[m_pos]))) integral = false;
        ++m_pos;
      }
      std::string num = m_s.substr(start, m_pos - start);
      // RFC 8259 grammar: -?(0|[1-9][0-9]*)(\.[0-9]+)?([eE][+-]?[0-9]+)?
      auto digit = [&](size_t k) { return k < num.size() && std::isdigit(static_cast<unsigned char>(num[k])); };
      size_t i = num[0] == '-' ? 1 : 0;
      if (!digit(i)) fail("bad number");
      if (num[i] == '0' && digit(i + 1)) fail("leading zero");
      while (digit(i)) ++i;
      if (i < num.size() && num[i] == '.') {
        if (!digit(++i)) fail("bad number");
        while (digit(i)) ++i;
      }
      if (i < num.size() && (num[i] == 'e' || num[i] == 'E')) {
        ++i;
        if (i < num.size() && (num[i] == '+' || num[i] == '-')) ++i;
        if (!digit(i)) fail("bad number");
        while (digit(i)) ++i;
      }
      if (i != num.size()) fail("bad number");
      char* end = nullptr;
      double d = std::strtod(num.c_str(), &end);
      if (end != num.c_str() + num.size() || !std::isfinite(d)) fail("bad number");
      if (integral) {
        errno = 0;
        long long v = std::strtoll(num.c_str(), &end, 10);
        if (errno == 0 && end == num.c_str() + num.size()) return Json(static_cast<std::int64_t>(v));
      }
      return Json(d);
    }
    fail("unexpected character");
  }
  static void utf8(std::string& out, unsigned cp) {
    if (cp < 0x80) out += static_cast<char>(cp);
    else if (cp < 0x800) { out += static_cast<char>(0xC0 | (cp >> 6)); out += static_cast<char>(0x80 | (cp & 0x3F)); }
    else if (cp < 0x10000) { out += static_cast<char>(0xE0 | (cp >> 12)); out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F)); out += static_cast<char>(0x80 | (cp & 0x3F)); }
    else { out += static_cast<char>(0xF0 | (cp >> 18)); out += static_cast<char>(0x80 | ((cp >> 12) & 0x3F)); out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F)); out += static_cast<char>(0x80 | (cp & 0x3F)); }
  }
  unsigned hex4() {
    if (m_pos + 4 > m_s.size()) fail("bad escape");
    unsigned v = 0;
    for (int i = 0; i < 4; ++i) {
      char h = m_s[m_pos++];
      v <<= 4;
      if (h >= '0' && h <= '9') v |= static_cast<unsigned>(h - '0');
      else if (h >= 'a' && h <= 'f') v |= static_cast<unsigned>(h - 'a' + 10);
      else if (h >= 'A' && h <= 'F') v |= static_cast<unsigned>(h - 'A' + 10);
      else fail("bad escape");
    }
    return v;
  }
  std::string string() {
    ++m_pos;  // opening quote
    std::string out;
    for (;;) {
      if (m_pos >= m_s.size()) fail("unterminated string");
      char c = m_s[m_pos++];
      if (c == '"') return out;
      if (static_cast<unsigned char>(c) < 0x20) fail("control character in string");
      if (c != '\\') {
        out += c;
        continue;
      }
      if (m_pos >= m_s.size()) fail("bad escape");
      char e = m_s[m_pos++];
      switch (e) {
        case '"': out += '"'; break;
        case '\\': out += '\\'; break;
        case '/': out += '/'; break;
        case 'b': out += '\b'; break;
        case 'f': out += '\f'; break;
        case 'n': out += '\n'; break;
        case 'r': out += '\r'; break;
        case 't': out += '\t'; break;
        case 'u': {
          unsigned cp = hex4();
          if (cp >= 0xDC00 && cp < 0xE000) fail("lone low surrogate");
          if (cp >= 0xD800 && cp < 0xDC00) {
            if (!(m_pos + 6 <= m_s.size() && m_s[m_pos] == '\\' && m_s[m_pos + 1] == 'u')) fail("lone high surrogate");
            m_pos += 2;
            unsigned lo = hex4();
            if (lo < 0xDC00 || lo >= 0xE000) fail("bad surrogate pair");
            cp = 0x10000 + ((cp - 0xD800) << 10) + (lo - 0xDC00);
          }
          utf8(out, cp);
          break;
        }
        default: fail("bad escape");
      }
    }
  }
  const std::string& m_s;
  std::string m_what;
  size_t m_pos = 0;
};

}  // namespace

Json Json::parse(const std::string& text, const std::string& what) { return Parser(text, what).document(); }

}  // namespace reef
