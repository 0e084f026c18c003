#pragma once
// One options struct's fields, each bound once (COLMAP's option manager is the model): its key (the
// stored JSON's, and what every front end names it after), its help text, its range or choices and
// its check. The default is the struct's own initialiser. The stored JSON (toJson / fromJson), the
// CLI's options (app/cli/options_cli.h: --key-with-dashes unless the table names another flag) and
// the GUI's form (ranges, the labels in messages) all read the table, so a field is written once.
//
//   static const OptionTable<TrainOptions> t = OptionTable<TrainOptions>()
//       .text("mode", &TrainOptions::mode, "weak, clusters or sequences", {"weak", "clusters", "sequences"})
//       .integer("batch", &TrainOptions::batch, "triplets per optimisation step", 2, 1024);
//
// A bad value is an OptionError whose message starts with the field's key ("batch must be in
// [2, 1024], got 1"); each front end words it its own way (the CLI "--batch must be ...", the train
// dialog "Batch: must be ...").

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "core/util/error.h"
#include "core/util/json.h"

namespace reef {

class OptionError : public Error {
 public:
  OptionError(std::string field, const std::string& message) : Error(message), m_field(std::move(field)) {}
  // A rule between fields (OptionTable::exactlyOne, needs, onlyWith): `parts` alternate text and
  // field keys (text, key, text, key, ...); what() joins them with the keys as they are.
  static OptionError relation(const std::vector<std::string>& parts) {
    std::string m, first;
    for (std::size_t i = 0; i < parts.size(); ++i) {
      m += parts[i];
      if (i % 2 && first.empty()) first = parts[i];
    }
    OptionError e(first, m);
    e.m_parts = parts;
    return e;
  }
  const std::string& field() const { return m_field; }
  bool isRelation() const { return !m_parts.empty(); }  // made by relation(): names fields inside it
  // The message without the leading key: "must be in [2, 1024], got 1".
  std::string rest() const {
    std::string m = what();
    if (m.compare(0, m_field.size(), m_field) == 0) m.erase(0, m_field.size());
    while (!m.empty() && m.front() == ' ') m.erase(0, 1);
    return m;
  }
  // The message with every field named as a front end names it (the CLI: its flag; a form: its
  // label): "--batch must be ...", "--images goes with --coralnet".
  std::string worded(const std::function<std::string(const std::string&)>& name) const {
    if (m_parts.empty()) {
      const std::string m = what();
      if (m.compare(0, m_field.size(), m_field) != 0) return m;
      return name(m_field) + " " + rest();
    }
    std::string m;
    for (std::size_t i = 0; i < m_parts.size(); ++i) m += i % 2 ? name(m_parts[i]) : m_parts[i];
    return m;
  }

 private:
  std::string m_field;
  std::vector<std::string> m_parts;
};

enum class OptionKind { Int, UInt64, Double, Bool, Text, IntList, Custom, Constant };

// An integer field's hi at or above this has no upper bound (INT_MAX).
constexpr long long kOptionUnbounded = 2147483647LL;

// What a field is, apart from how it reaches its struct (shared by the tables of nested structs).
struct OptionFieldInfo {
  std::string key, help, metavar;
  std::string flag;            // the CLI's name ("" = the CLI declares it itself)
  OptionKind kind = OptionKind::Custom;
  bool stored = true;          // written by toJson (and read by fromJson)
  double lo = 0, hi = 0;       // Int / Double / IntList range (Double: lo < v when loOpen)
  bool loOpen = false, hiOpen = false;
  int multipleOf = 0;          // Int: a multiple of this (0 = any)
  std::size_t minCount = 0, maxCount = 0;  // IntList
  std::vector<std::string> choices;        // Text: allowed values ("" allowed when allowEmpty)
  bool allowEmpty = false;
};

inline std::string optionRange(const OptionFieldInfo& f);

template <class T>
class OptionTable {
 public:
  struct Field : OptionFieldInfo {
    std::function<Json(const T&)> get;
    std::function<void(T&, const Json&)> set;         // from a stored value (type errors name the key)
    std::function<std::string(const T&)> check;       // "" or what is wrong, without the key
    std::function<bool(const T&)> storedWhen;         // toJson writes the field only when this holds (unset: always)
    std::string range() const { return optionRange(*this); }  // "[2, 1024]", "(0, 1)", "one of a, b"
  };

  // An integer member (int or std::int64_t) in [lo, hi], optionally a multiple of `multipleOf`;
  // hi >= kOptionUnbounded: no upper bound (said as ">= lo").
  template <class I>
  OptionTable& integer(const std::string& key, I T::*m, const std::string& help, long long lo, long long hi,
                       int multipleOf = 0) {
    Field f = base(key, help, OptionKind::Int, "N");
    f.lo = static_cast<double>(lo);
    f.hi = static_cast<double>(hi);
    f.multipleOf = multipleOf;
    f.get = [m](const T& o) { return Json(static_cast<std::int64_t>(o.*m)); };
    f.set = [m, key](T& o, const Json& j) {
      const std::int64_t v = j.asInt(key);
      if (v < static_cast<std::int64_t>(std::numeric_limits<I>::min()) ||
          v > static_cast<std::int64_t>(std::numeric_limits<I>::max()))
        throw OptionError(key, key + " is out of range, got " + std::to_string(v));
      o.*m = static_cast<I>(v);
    };
    f.check = [m, lo, hi, multipleOf](const T& o) {
      const long long v = o.*m;
      if (v < lo || (hi < kOptionUnbounded && v > hi) || (multipleOf && v % multipleOf)) {
        const std::string range = hi >= kOptionUnbounded ? ">= " + std::to_string(lo)
                                                         : "in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
        return "must be " + std::string(multipleOf ? "a multiple of " + std::to_string(multipleOf) + " " : "") + range +
               ", got " + std::to_string(v);
      }
      return std::string();
    };
    return push(std::move(f));
  }
  OptionTable& uint64(const std::string& key, std::uint64_t T::*m, const std::string& help) {
    Field f = base(key, help, OptionKind::UInt64, "N");
    f.lo = 0;
    f.hi = 9.2e18;
    f.get = [m](const T& o) { return Json(static_cast<std::int64_t>(o.*m)); };
    f.set = [m, key](T& o, const Json& j) {
      const std::int64_t v = j.asInt(key);
      if (v < 0) throw OptionError(key, key + " must be >= 0, got " + std::to_string(v));
      o.*m = static_cast<std::uint64_t>(v);
    };
    return push(std::move(f));
  }
  // A double in [lo, hi] (open ends as asked); hi = infinity: no upper bound (finite values only).
  template <class F>
  OptionTable& real(const std::string& key, F T::*m, const std::string& help, double lo, double hi, bool loOpen,
                    bool hiOpen) {
    Field f = base(key, help, OptionKind::Double, "X");
    f.lo = lo;
    f.hi = hi;
    f.loOpen = loOpen;
    f.hiOpen = hiOpen;
    f.get = [m](const T& o) { return Json(static_cast<double>(o.*m)); };
    f.set = [m, key](T& o, const Json& j) { o.*m = static_cast<F>(j.asDouble(key)); };
    const std::string r = f.range();
    f.check = [m, lo, hi, loOpen, hiOpen, r](const T& o) {
      const double v = static_cast<double>(o.*m);
      const bool ok = std::isfinite(v) && (std::isinf(lo) || (loOpen ? v > lo : v >= lo)) &&
                      (std::isinf(hi) || (hiOpen ? v < hi : v <= hi));
      if (ok) return std::string();
      const std::string got = std::isfinite(v) ? Json(v).dump() : std::isnan(v) ? "nan" : v > 0 ? "inf" : "-inf";
      if (std::isinf(lo) && std::isinf(hi)) return "must be a finite number, got " + got;
      return "must be " + std::string(std::isinf(hi) ? "" : "in ") + r + ", got " + got;
    };
    return push(std::move(f));
  }
  OptionTable& flag(const std::string& key, bool T::*m, const std::string& help) {
    Field f = base(key, help, OptionKind::Bool, "");
    f.get = [m](const T& o) { return Json(o.*m); };
    f.set = [m, key](T& o, const Json& j) { o.*m = j.asBool(key); };
    return push(std::move(f));
  }
  // A string; with choices, one of them ("" too when allowEmpty: "what fits").
  OptionTable& text(const std::string& key, std::string T::*m, const std::string& help,
                    std::vector<std::string> choices = {}, bool allowEmpty = false) {
    Field f = base(key, help, OptionKind::Text, "S");
    f.choices = choices;
    f.allowEmpty = allowEmpty;
    f.get = [m](const T& o) { return Json(o.*m); };
    f.set = [m, key](T& o, const Json& j) { o.*m = j.asString(key); };
    const std::string r = f.range();
    f.check = [m, choices, allowEmpty, r](const T& o) {
      const std::string& v = o.*m;
      if (choices.empty() || (allowEmpty && v.empty()) || std::find(choices.begin(), choices.end(), v) != choices.end())
        return std::string();
      return "must be " + r + ", got '" + v + "'";
    };
    return push(std::move(f));
  }
  OptionTable& intList(const std::string& key, std::vector<int> T::*m, const std::string& help, int lo, int hi,
                       std::size_t minCount, std::size_t maxCount) {
    Field f = base(key, help, OptionKind::IntList, "N[,N...]");
    f.lo = lo;
    f.hi = hi;
    f.minCount = minCount;
    f.maxCount = maxCount;
    f.get = [m](const T& o) {
      Json a = Json::array();
      for (int v : o.*m) a.push(v);
      return a;
    };
    f.set = [m, key](T& o, const Json& j) {
      (o.*m).clear();
      for (const auto& v : j.items(key)) (o.*m).push_back(static_cast<int>(v.asInt(key)));
    };
    f.check = [m, lo, hi, minCount, maxCount](const T& o) {
      const auto& v = o.*m;
      if (v.size() < minCount || v.size() > maxCount)
        return "takes " + std::to_string(minCount) + " to " + std::to_string(maxCount) + " values, got " + std::to_string(v.size());
      for (int x : v)
        if (x < lo || x > hi)
          return "values must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + std::to_string(x);
      return std::string();
    };
    return push(std::move(f));
  }
  // An enum member stored (and given on the CLI) by its name: one of `choices`, read with `parse`.
  template <class E>
  OptionTable& named(const std::string& key, E T::*m, const std::string& help, const char* (*nameOf)(E),
                     E (*parse)(const std::string&), std::vector<std::string> choices) {
    Field f = base(key, help, OptionKind::Text, "S");
    f.choices = std::move(choices);
    f.get = [m, nameOf](const T& o) { return Json(nameOf(o.*m)); };
    f.set = [m, key, parse](T& o, const Json& j) { o.*m = parse(j.asString(key)); };
    return push(std::move(f));
  }
  // A field stored in its own way (e.g. a tri-state written as a boolean once resolved).
  OptionTable& custom(const std::string& key, const std::string& help, std::function<Json(const T&)> get,
                      std::function<void(T&, const Json&)> set, std::function<std::string(const T&)> check) {
    Field f = base(key, help, OptionKind::Custom, "");
    f.flag.clear();
    f.get = std::move(get);
    f.set = std::move(set);
    f.check = std::move(check);
    return push(std::move(f));
  }
  // A fixed description written with the record (the optimiser, the distance): never read back.
  OptionTable& constant(const std::string& key, Json value) {
    Field f = base(key, "", OptionKind::Constant, "");
    f.flag.clear();
    f.get = [value](const T&) { return value; };
    return push(std::move(f));
  }

  // Every field of a nested struct's table, reached through `member` (keys stay the inner table's).
  template <class U>
  OptionTable& nest(U T::*member, const OptionTable<U>& inner) {
    for (const auto& in : inner.fields()) {
      Field f = base(in.key, in.help, in.kind, in.metavar);
      static_cast<OptionFieldInfo&>(f) = static_cast<const OptionFieldInfo&>(in);
      if (in.get) f.get = [member, g = in.get](const T& o) { return g(o.*member); };
      if (in.set) f.set = [member, st = in.set](T& o, const Json& j) { st(o.*member, j); };
      if (in.check) f.check = [member, c = in.check](const T& o) { return c(o.*member); };
      if (in.storedWhen) f.storedWhen = [member, w = in.storedWhen](const T& o) { return w(o.*member); };
      push(std::move(f));
    }
    m_rules.push_back([member, inner](const OptionTable&, const T& o) {
      inner.checkRules(o.*member);
      return std::vector<std::string>();
    });
    return *this;
  }

  // Modifiers of the field added last.
  OptionTable& notStored() { return last([](Field& f) { f.stored = false; }); }
  // Stored only when `when` holds (a record whose fields depend on its kind); read back when present.
  OptionTable& storedIf(std::function<bool(const T&)> when) { return last([&](Field& f) { f.storedWhen = std::move(when); }); }
  OptionTable& cliFlag(const std::string& flag) { return last([&](Field& f) { f.flag = flag; }); }
  OptionTable& metavar(const std::string& mv) { return last([&](Field& f) { f.metavar = mv; }); }
  // A check of its own (also run for a field whose range the table knows): "" or what is wrong.
  OptionTable& also(std::function<std::string(const T&)> extra) {
    return last([&](Field& f) {
      auto first = f.check;
      f.check = [first, extra](const T& o) {
        std::string m = first ? first(o) : std::string();
        return m.empty() ? extra(o) : m;
      };
    });
  }

  // Rules between fields, checked after every field's own check. A field is given when its value
  // differs from the default-constructed struct's (a text: not empty). Messages name the keys
  // (OptionError::relation), and each front end words them (OptionError::worded).
  // Exactly one of `keys` is given: "give one of a, b or c".
  OptionTable& exactlyOne(std::vector<std::string> keys) {
    for (const auto& k : keys) at(k);
    m_rules.push_back([keys](const OptionTable& t, const T& o) {
      int n = 0;
      for (const auto& k : keys) n += t.given(o, k);
      if (n == 1) return std::vector<std::string>();
      std::vector<std::string> parts{n ? "give only one of " : "give one of "};
      for (std::size_t i = 0; i < keys.size(); ++i) {
        parts.push_back(keys[i]);
        parts.push_back(i + 2 < keys.size() ? ", " : i + 2 == keys.size() ? " or " : "");
      }
      return parts;
    });
    return *this;
  }
  // When `key` is given, `other` is too: "a needs b (why)".
  OptionTable& needs(const std::string& key, const std::string& other, const std::string& why = "") {
    at(key), at(other);
    m_rules.push_back([key, other, why](const OptionTable& t, const T& o) {
      if (!t.given(o, key) || t.given(o, other)) return std::vector<std::string>();
      return std::vector<std::string>{"", key, " needs ", other, why.empty() ? "" : " (" + why + ")"};
    });
    return *this;
  }
  // `key` is given only with one of `others`: "a goes with b or c (why)".
  OptionTable& onlyWith(const std::string& key, std::vector<std::string> others, const std::string& why = "") {
    at(key);
    for (const auto& k : others) at(k);
    m_rules.push_back([key, others, why](const OptionTable& t, const T& o) {
      if (!t.given(o, key)) return std::vector<std::string>();
      for (const auto& k : others)
        if (t.given(o, k)) return std::vector<std::string>();
      std::vector<std::string> parts{"", key, " goes with "};
      for (std::size_t i = 0; i < others.size(); ++i) {
        parts.push_back(others[i]);
        parts.push_back(i + 2 < others.size() ? ", " : i + 2 == others.size() ? " or " : "");
      }
      parts.back() += why.empty() ? "" : " (" + why + ")";
      return parts;
    });
    return *this;
  }
  bool given(const T& o, const std::string& key) const {
    const Field& f = at(key);
    return f.get(o).dump() != f.get(T{}).dump();
  }

  const std::vector<Field>& fields() const { return m_fields; }
  const Field* find(const std::string& key) const {
    for (const auto& f : m_fields)
      if (f.key == key) return &f;
    return nullptr;
  }
  const Field& at(const std::string& key) const {
    const Field* f = find(key);
    if (!f) throw std::logic_error("option table: no field '" + key + "'");
    return *f;
  }

  // The stored fields (and constants), in table order.
  Json toJson(const T& o) const {
    Json j = Json::object();
    for (const auto& f : m_fields)
      if (f.stored && (!f.storedWhen || f.storedWhen(o))) j.set(f.key, f.get(o));
    return j;
  }
  // `base` with every stored field present in `j` read back (absent ones keep base's value: a
  // record written before the field existed). A value of the wrong type is an OptionError naming it.
  T fromJson(const Json& j, T base = T{}) const {
    for (const auto& f : m_fields) {
      if (!f.stored || f.kind == OptionKind::Constant || !f.set) continue;
      const Json* v = j.find(f.key);
      if (!v) continue;
      set(base, f, *v);
    }
    return base;
  }
  // Sets one field from a value, turning a type error into an OptionError naming the field.
  void set(T& o, const Field& f, const Json& v) const {
    try {
      f.set(o, v);
    } catch (const OptionError&) {
      throw;
    } catch (const std::exception& e) {
      throw OptionError(f.key, f.key + ": " + e.what());
    }
  }
  // The first field whose value is wrong, as an OptionError whose message starts with its key;
  // then the first rule between fields that is broken (OptionError::relation).
  void check(const T& o) const {
    for (const auto& f : m_fields) {
      if (!f.check) continue;
      const std::string m = f.check(o);
      if (!m.empty()) throw OptionError(f.key, f.key + " " + m);
    }
    checkRules(o);
  }
  void checkRules(const T& o) const {
    for (const auto& rule : m_rules) {
      const std::vector<std::string> parts = rule(*this, o);
      if (!parts.empty()) throw OptionError::relation(parts);
    }
  }

 private:
  Field base(const std::string& key, const std::string& help, OptionKind kind, const std::string& metavar) {
    if (find(key)) throw std::logic_error("option table: field '" + key + "' bound twice");
    Field f;
    f.key = key;
    f.help = help;
    f.kind = kind;
    f.metavar = metavar;
    f.flag = key;
    std::replace(f.flag.begin(), f.flag.end(), '_', '-');
    return f;
  }
  OptionTable& push(Field f) {
    m_fields.push_back(std::move(f));
    return *this;
  }
  template <class Fn>
  OptionTable& last(Fn fn) {
    if (m_fields.empty()) throw std::logic_error("option table: a modifier before any field");
    fn(m_fields.back());
    return *this;
  }
  std::vector<Field> m_fields;
  std::vector<std::function<std::vector<std::string>(const OptionTable&, const T&)>> m_rules;  // text, key, text, key, ... when broken
};

inline std::string optionRange(const OptionFieldInfo& f) {
  auto num = [](double v) { return Json(v).dump(); };
  switch (f.kind) {
    case OptionKind::Int:
      if (f.hi >= static_cast<double>(kOptionUnbounded)) return ">= " + num(f.lo);
      return "[" + num(f.lo) + ", " + num(f.hi) + "]";
    case OptionKind::IntList: return "[" + num(f.lo) + ", " + num(f.hi) + "]";
    case OptionKind::Double:
      if (std::isinf(f.lo) && std::isinf(f.hi)) return "finite";
      if (std::isinf(f.hi)) return std::string(f.loOpen ? "> " : ">= ") + num(f.lo);  // no upper bound
      return std::string(f.loOpen ? "(" : "[") + num(f.lo) + ", " + num(f.hi) + (f.hiOpen ? ")" : "]");
    case OptionKind::Text: {
      std::string s;
      for (const auto& c : f.choices) s += (s.empty() ? "" : ", ") + c;
      return f.choices.empty() ? std::string() : "one of " + s;
    }
    default: return std::string();
  }
}

}  // namespace reef
