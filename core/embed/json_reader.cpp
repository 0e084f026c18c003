#include "core/embed/json_reader.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <set>

#include "core/util/error.h"

namespace reef {

namespace {
const char* typeName(JsonValue::Type t) {
  switch (t) {
    case JsonValue::Type::Null: return "null";
    case JsonValue::Type::Bool: return "a boolean";
    case JsonValue::Type::Number: return "a number";
    case JsonValue::Type::String: return "a string";
    case JsonValue::Type::Array: return "an array";
    case JsonValue::Type::Object: return "an object";
  }
  return "?";
}
}  // namespace

bool JsonValue::asBool(const std::string& what) const {
  REEF_CHECK(m_type == Type::Bool, what, ": expected a boolean, found ", typeName(m_type));
  return m_bool;
}
double JsonValue::asNumber(const std::string& what) const {
  REEF_CHECK(m_type == Type::Number, what, ": expected a number, found ", typeName(m_type));
  return m_number;
}
std::int64_t JsonValue::asInt(const std::string& what) const {
  REEF_CHECK(m_type == Type::Number && m_isInt, what, ": expected an integer, found ",
             m_type == Type::Number ? "a non-integral number" : typeName(m_type));
  return m_int;
}
const std::string& JsonValue::asString(const std::string& what) const {
  REEF_CHECK(m_type == Type::String, what, ": expected a string, found ", typeName(m_type));
  return m_string;
}
const std::vector<JsonValue>& JsonValue::items(const std::string& what) const {
  REEF_CHECK(m_type == Type::Array, what, ": expected an array, found ", typeName(m_type));
  return m_items;
}
const std::vector<std::pair<std::string, JsonValue>>& JsonValue::members(const std::string& what) const {
  REEF_CHECK(m_type == Type::Object, what, ": expected an object, found ", typeName(m_type));
  return m_members;
}
const JsonValue* JsonValue::find(const std::string& key) const {
  if (m_type != Type::Object) return nullptr;
  for (const auto& m : m_members)
    if (m.first == key) return &m.second;
  return nullptr;
}

class JsonParser {
 public:
  JsonParser(const std::string& text, const std::string& what) : m_s(text), m_what(what) {}

  JsonValue document() {
    skipWs();
    JsonValue v = value(0);
    skipWs();
    if (m_pos != m_s.size()) fail("unexpected text after the JSON value");
    return v;
  }

 private:
  [[noreturn]] void fail(const std::string& msg) const {
    REEF_FAIL(m_what, ": invalid JSON at byte ", m_pos, ": ", msg);
  }
  bool atEnd() const { return m_pos >= m_s.size(); }
  char peek() const { return atEnd() ? '\0' : m_s[m_pos]; }
  void skipWs() {
    while (!atEnd() && (m_s[m_pos] == ' ' || m_s[m_pos] == '\t' || m_s[m_pos] == '\n' || m_s[m_pos] == '\r'))
      ++m_pos;
  }
  void expect(char c) {
    if (peek() != c || atEnd()) fail(std::string("expected '") + c + "'");
    ++m_pos;
  }
  void literal(const char* word) {
    size_t n = std::strlen(word);
    if (m_s.compare(m_pos, n, word) != 0) fail("unknown literal");
    m_pos += n;
  }

  JsonValue value(int depth) {
    if (depth >= JsonValue::kMaxDepth) fail("nesting too deep");
    if (atEnd()) fail("unexpected end of input");
    JsonValue v;
    char c = peek();
    if (c == '{') {
      v.m_type = JsonValue::Type::Object;
      ++m_pos;
      skipWs();
      if (peek() == '}' && !atEnd()) {
        ++m_pos;
        return v;
      }
      std::set<std::string> keys;
      for (;;) {
        skipWs();
        if (peek() != '"' || atEnd()) fail("expected a string key");
        std::string key = string();
        if (!keys.insert(key).second) fail("duplicate key \"" + key + "\"");
        skipWs();
        expect(':');
        skipWs();
        JsonValue member = value(depth + 1);
        v.m_members.emplace_back(std::move(key), std::move(member));
        skipWs();
        if (peek() == ',' && !atEnd()) {
          ++m_pos;
          continue;
        }
        expect('}');
        return v;
      }
    }
    if (c == '[') {
      v.m_type = JsonValue::Type::Array;
      ++m_pos;
      skipWs();
      if (peek() == ']' && !atEnd()) {
        ++m_pos;
        return v;
      }
      for (;;) {
        skipWs();
        v.m_items.push_back(value(depth + 1));
        skipWs();
        if (peek() == ',' && !atEnd()) {
          ++m_pos;
          continue;
        }
        expect(']');
        return v;
      }
    }
    if (c == '"') {
      v.m_type = JsonValue::Type::String;
      v.m_string = string();
      return v;
    }
    if (c == 't') {
      literal("true");
      v.m_type = JsonValue::Type::Bool;
      v.m_bool = true;
      return v;
    }
    if (c == 'f') {
      literal("false");
      v.m_type = JsonValue::Type::Bool;
      return v;
    }
    if (c == 'n') {
      literal("null");
      return v;
    }
    if (c == '-' || (c >= '0' && c <= '9')) return number();
    fail("unexpected character");
  }

  JsonValue number() {
    size_t start = m_pos;
    auto digit = [&] { return !atEnd() && m_s[m_pos] >= '0' && m_s[m_pos] <= '9'; };
    bool integral = true;
    if (peek() == '-') ++m_pos;
    if (!digit()) fail("bad number");
    if (m_s[m_pos] == '0') {
      ++m_pos;
    } else {
      while (digit()) ++m_pos;
    }
    if (!atEnd() && m_s[m_pos] == '.') {
      integral = false;
      ++m_pos;
      if (!digit()) fail("bad number (digit expected after '.')");
      while (digit()) ++m_pos;
    }
    if (!atEnd() && (m_s[m_pos] == 'e' || m_s[m_pos] == 'E')) {
      integral = false;
      ++m_pos;
      if (!atEnd() && (m_s[m_pos] == '+' || m_s[m_pos] == '-')) ++m_pos;
      if (!digit()) fail("bad number (digit expected in exponent)");
      while (digit()) ++m_pos;
    }
    std::string lit = m_s.substr(start, m_pos - start);
    JsonValue v;
    v.m_type = JsonValue::Type::Number;
    v.m_number = std::strtod(lit.c_str(), nullptr);
    if (!std::isfinite(v.m_number)) fail("number out of range");
    if (integral) {
      errno = 0;
      char* end = nullptr;
      long long i = std::strtoll(lit.c_str(), &end, 10);
      if (errno == 0 && end && *end == '\0') {
        v.m_isInt = true;
        v.m_int = i;
      }
    }
    return v;
  }

  unsigned hex4() {
    if (m_pos + 4 > m_s.size()) fail("truncated \\u escape");
    unsigned u = 0;
    for (int i = 0; i < 4; ++i) {
      char h = m_s[m_pos++];
      u <<= 4;
      if (h >= '0' && h <= '9') u |= static_cast<unsigned>(h - '0');
      else if (h >= 'a' && h <= 'f') u |= static_cast<unsigned>(h - 'a' + 10);
      else if (h >= 'A' && h <= 'F') u |= static_cast<unsigned>(h - 'A' + 10);
      else fail("bad \\u escape");
    }
    return u;
  }

  static void utf8(std::string& out, unsigned cp) {
    if (cp < 0x80) {
      out += static_cast<char>(cp);
    } else if (cp < 0x800) {
      out += static_cast<char>(0xC0 | (cp >> 6));
      out += static_cast<char>(0x80 | (cp & 0x3F));
    } else if (cp < 0x10000) {
      out += static_cast<char>(0xE0 | (cp >> 12));
      out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
      out += static_cast<char>(0x80 | (cp & 0x3F));
    } else {
      out += static_cast<char>(0xF0 | (cp >> 18));
      out += static_cast<char>(0x80 | ((cp >> 12) & 0x3F));
      out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
      out += static_cast<char>(0x80 | (cp & 0x3F));
    }
  }

  std::string string() {
    expect('"');
    std::string out;
    for (;;) {
      if (atEnd()) fail("unterminated string");
      unsigned char c = static_cast<unsigned char>(m_s[m_pos++]);
      if (c == '"') return out;
      if (c < 0x20) fail("control character in string");
      if (c != '\\') {
        out += static_cast<char>(c);
        continue;
      }
      if (atEnd()) fail("unterminated escape");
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
          if (cp >= 0xD800 && cp <= 0xDBFF) {
            if (m_s.compare(m_pos, 2, "\\u") != 0) fail("lone surrogate");
            m_pos += 2;
            unsigned lo = hex4();
            if (lo < 0xDC00 || lo > 0xDFFF) fail("bad surrogate pair");
            cp = 0x10000 + ((cp - 0xD800) << 10) + (lo - 0xDC00);
          } else if (cp >= 0xDC00 && cp <= 0xDFFF) {
            fail("lone surrogate");
          }
          utf8(out, cp);
          break;
        }
        default: fail("unknown escape");
      }
    }
  }

  const std::string& m_s;
  std::string m_what;
  size_t m_pos = 0;
};

JsonValue parseJson(const std::string& text, const std::string& what) {
  return JsonParser(text, what).document();
}

}  // namespace reef
