#include "core/util/json.h"

#include <cmath>
#include <cstdio>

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
      } else if (m_integral || (std::fabs(m_number) < 9e15 && m_number == std::floor(m_number))) {
        out += std::to_string(static_cast<long long>(m_number));
      } else {
        char buf[32];
        std::snprintf(buf, sizeof buf, "%.9g", m_number);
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

}  // namespace reef
