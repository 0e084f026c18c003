#pragma once
// An options struct's table (core/util/options.h) as CLI options: each field with a flag becomes
// --flag (its help, metavar and the struct's default; choices and integer lists checked by CLI11),
// read back into the struct, and the struct's check() worded with the flags: the core's
// "batch must be in [2, 1024], got 1" is "--batch must be in [2, 1024], got 1" here.

#include <map>
#include <set>
#include <string>

#include "app/cli/args.h"
#include "core/util/options.h"

namespace reef::cli {

// `skip`: keys of fields this command declares in its own way (or not at all). `withDefaults` false:
// the options have no default (a command that changes only what is given, e.g. a stored setting).
template <class T>
void declareTable(Args& args, const OptionTable<T>& table, const std::set<std::string>& skip = {},
                  bool withDefaults = true) {
  const T d{};
  for (const auto& f : table.fields()) {
    if (f.flag.empty() || skip.count(f.key)) continue;
    const Json def = f.get(d);
    switch (f.kind) {
      case OptionKind::Bool: args.option(f.flag, "", f.help); break;
      case OptionKind::IntList: {
        std::string s;
        for (const auto& v : def.items()) s += (s.empty() ? "" : ",") + std::to_string(v.asInt());
        args.intList(f.flag, f.metavar, f.help, withDefaults ? s : "", static_cast<int>(f.lo), static_cast<int>(f.hi));
        break;
      }
      case OptionKind::Text:
        args.option(f.flag, f.metavar, f.help, withDefaults ? def.asString() : "");
        if (!f.choices.empty()) args.choices(f.flag, f.choices);
        break;
      default: args.option(f.flag, f.metavar, f.help, withDefaults ? def.dump() : ""); break;
    }
  }
}

// Whether any of the table's options (not in `skip`) was given.
template <class T>
bool anyGiven(const Args& args, const OptionTable<T>& table, const std::set<std::string>& skip = {}) {
  for (const auto& f : table.fields())
    if (!f.flag.empty() && !skip.count(f.key) && args.has(f.flag)) return true;
  return false;
}

// `o` with every field given on the command line set (the others keep o's values).
template <class T>
T readTable(const Args& args, const OptionTable<T>& table, T o = T{}, const std::set<std::string>& skip = {}) {
  for (const auto& f : table.fields()) {
    if (f.flag.empty() || skip.count(f.key) || !args.has(f.flag)) continue;
    Json v;
    switch (f.kind) {
      case OptionKind::Bool: v = Json(true); break;
      case OptionKind::Int:
      case OptionKind::UInt64: v = Json(static_cast<std::int64_t>(args.getInt(f.flag))); break;
      case OptionKind::Double: v = Json(args.getDouble(f.flag)); break;
      case OptionKind::IntList: {
        v = Json::array();
        for (int x : args.getInts(f.flag)) v.push(x);
        break;
      }
      default: v = Json(args.get(f.flag)); break;
    }
    try {
      table.set(o, f, v);
    } catch (const OptionError& e) {
      throw UsageError("--" + f.flag + " " + e.rest());
    }
  }
  return o;
}

// o.check() (checkWith: any check) with the core's field names worded as this CLI's flags (also in
// a rule between fields: "--images goes with --coralnet"); a usage error (exit 2). `own` names the
// flags a command declares by hand for a field (cluster's --pca for "pca"); a field with no flag
// here keeps the core's wording (its key).
template <class T, class F>
void checkWith(const OptionTable<T>& table, F&& check, const std::map<std::string, std::string>& own = {}) {
  try {
    check();
  } catch (const OptionError& e) {
    throw UsageError(e.worded([&](const std::string& key) {
      const auto* f = table.find(key);
      const auto it = own.find(key);
      const std::string flag = it != own.end() ? it->second : f && !f->flag.empty() ? f->flag : std::string();
      return flag.empty() ? key : "--" + flag;
    }));
  } catch (const std::exception& e) {
    throw UsageError(e.what());
  }
}
template <class T>
void checkTable(const OptionTable<T>& table, const T& o, const std::map<std::string, std::string>& own = {}) {
  checkWith(table, [&] { o.check(); }, own);
}

// The keys of a table's fields (to skip a nested table's fields that a command declares itself).
template <class T>
std::set<std::string> keysOf(const OptionTable<T>& table) {
  std::set<std::string> keys;
  for (const auto& f : table.fields()) keys.insert(f.key);
  return keys;
}

}  // namespace reef::cli
