#include "app/cli/args.h"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <sstream>

#include "core/util/error.h"
#include "core/util/options.h"

namespace reef::cli {

namespace {

// A base-10 integer, the whole text (CLI11's own cast would also take 010 as octal and 0x10).
bool decimal(const std::string& text, long long* v) {
  if (text.empty()) return false;
  char* end = nullptr;
  errno = 0;
  *v = std::strtoll(text.c_str(), &end, 10);
  return errno == 0 && end == text.c_str() + text.size();
}

}  // namespace

struct Args::Impl {
  struct Opt {
    std::string name, metavar, help, def, note;
    bool flag = false, repeat = false, list = false;
    std::string value;                // a single value
    std::vector<std::string> values;  // a repeatable option's values
    CLI::Option* cli = nullptr;
  };
  std::string command, synopsis, description;
  CLI::App app;
  std::vector<std::unique_ptr<Opt>> opts;  // stable addresses: CLI11 writes into them
  std::vector<std::string> positional;
  std::string posMetavar, posHelp;
  int posMin = 0, posMax = 0;

  Opt& declared(const std::string& name) const {
    for (auto& o : opts)
      if (o->name == name) return *o;
    throw std::logic_error("reefsearch " + command + ": option --" + name + " read but never declared");
  }
  Opt& add(const std::string& name, const std::string& metavar, const std::string& help, const std::string& def) {
    for (auto& o : opts)
      if (o->name == name) throw std::logic_error("reefsearch " + command + ": option --" + name + " declared twice");
    opts.push_back(std::make_unique<Opt>());
    Opt& o = *opts.back();
    o.name = name;
    o.metavar = metavar;
    o.help = help;
    o.def = def;
    return o;
  }
  std::string seeHelp() const { return " (see reefsearch " + command + " --help)"; }
};

Args::Args(std::string command, std::string synopsis, std::string description) : m(std::make_unique<Impl>()) {
  m->command = std::move(command);
  m->synopsis = std::move(synopsis);
  m->description = std::move(description);
  m->app.name("reefsearch " + m->command);
  m->app.set_help_flag();  // --help is ours (declared below), printed with help()
  m->app.add_option("positionals", m->positional)->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  option("help", "", "show this help and exit");
}

Args::~Args() = default;

Args& Args::option(const std::string& name, const std::string& metavar, const std::string& help,
                   const std::string& defaultValue) {
  auto& o = m->add(name, metavar, help, defaultValue);
  if (metavar.empty()) {
    o.flag = true;
    o.cli = m->app.add_flag("--" + name, help)->disable_flag_override();
  } else {
    o.cli = m->app.add_option("--" + name, o.value, help)->type_name(metavar);
  }
  o.cli->multi_option_policy(CLI::MultiOptionPolicy::Throw);
  return *this;
}

Args& Args::repeatable(const std::string& name, const std::string& metavar, const std::string& help) {
  auto& o = m->add(name, metavar, help + " (repeatable)", "");
  o.repeat = true;
  o.cli = m->app.add_option("--" + name, o.values, help)->type_name(metavar)->expected(1)->multi_option_policy(
      CLI::MultiOptionPolicy::TakeAll);
  return *this;
}

Args& Args::intList(const std::string& name, const std::string& metavar, const std::string& help,
                    const std::string& defaultValue, int lo, int hi) {
  auto& o = m->add(name, metavar, help, defaultValue);
  o.list = true;
  o.note = "integers in [" + std::to_string(lo) + ", " + std::to_string(hi) + "] separated by commas";
  // One value (given twice is refused as for any option), checked by a CLI11 validator: integers in
  // [lo, hi] split at commas by CLI11's own splitter.
  o.cli = m->app.add_option("--" + name, o.value, help)
              ->type_name(metavar)
              ->check(CLI::Validator(
                  [lo, hi](std::string& text) -> std::string {
                    const auto parts = CLI::detail::split(text, ',');
                    if (text.empty() || parts.empty()) return "an empty list";
                    for (const auto& p : parts) {
                      long long v = 0;
                      if (!decimal(p, &v)) return "'" + p + "' is not an integer";
                      if (v < lo || v > hi) return std::to_string(v) + " is out of range";
                    }
                    return "";
                  },
                  "INT[,INT...]", "integer list"));
  o.cli->multi_option_policy(CLI::MultiOptionPolicy::Throw);
  return *this;
}

Args& Args::positionals(const std::string& metavar, int min, int max, const std::string& help) {
  m->posMetavar = metavar;
  m->posMin = min;
  m->posMax = max;
  m->posHelp = help;
  return *this;
}

Args& Args::choices(const std::string& name, const std::vector<std::string>& allowed) {
  auto& o = m->declared(name);
  o.cli->check(CLI::IsMember(allowed));
  std::string list;
  for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
  o.note = "one of " + list;
  return *this;
}

Args& Args::required(const std::string& name) {
  m->declared(name).cli->required();
  return *this;
}

Args& Args::excludes(const std::string& a, const std::string& b) {
  m->declared(a).cli->excludes(m->declared(b).cli);
  return *this;
}

Args& Args::together(const std::string& a, const std::string& b) {
  m->declared(a).cli->needs(m->declared(b).cli);
  m->declared(b).cli->needs(m->declared(a).cli);
  return *this;
}

bool Args::parse(int argc, char** argv) {
  // --help anywhere prints the help, whatever else is wrong with the line (as before).
  for (int i = 0; i < argc; ++i)
    if (std::string(argv[i]) == "--help") {
      std::cout << help();
      return false;
    }
  // A value given to a flag (--json=yes, --json=): CLI11 would take it as the flag's truth value.
  for (int i = 0; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--") break;
    const auto eq = a.find('=');
    if (a.rfind("--", 0) != 0 || eq == std::string::npos) continue;
    for (auto& o : m->opts)
      if (o->flag && a.compare(2, eq - 2, o->name) == 0 && eq - 2 == o->name.size())
        throw UsageError("--" + o->name + " takes no value" + m->seeHelp());
  }
  std::vector<std::string> args;
  for (int i = argc - 1; i >= 0; --i) args.emplace_back(argv[i]);  // CLI11 takes them reversed
  try {
    m->app.parse(args);
  } catch (const CLI::ParseError& e) {
    std::string what = e.what();
    if (dynamic_cast<const CLI::ExtrasError*>(&e)) {
      // An unknown option, or a value for a flag: name the first such word.
      for (const auto& a : m->app.remaining())
        if (a.rfind("--", 0) == 0) {
          const std::string name = a.substr(2, a.find('=') - 2);
          bool known = false;
          for (auto& o : m->opts) known = known || o->name == name;
          throw UsageError((known ? "--" + name + " takes no value" : "unknown option --" + name) + m->seeHelp());
        }
    }
    for (auto& o : m->opts)
      if (o->flag && what.rfind(o->name + " was given a disallowed flag override", 0) == 0)
        throw UsageError("--" + o->name + " takes no value" + m->seeHelp());
    if (dynamic_cast<const CLI::ArgumentMismatch*>(&e)) {
      for (auto& o : m->opts)
        if (!o->repeat && o->cli->count() > 1)
          throw UsageError("--" + o->name + " given twice (it takes one value" + (o->list ? ": a list separated by commas" : "") +
                           "; see reefsearch " + m->command + " --help)");
    }
    for (auto& o : m->opts)
      if (!o->note.empty() && what.find("--" + o->name) != std::string::npos && dynamic_cast<const CLI::ValidationError*>(&e))
        throw UsageError("--" + o->name + " expects " + o->note + " (" + what + ")");
    throw UsageError(what + m->seeHelp());
  }
  const int n = static_cast<int>(m->positional.size());
  if (n < m->posMin) throw UsageError("missing " + m->posMetavar + m->seeHelp());
  if (m->posMax >= 0 && n > m->posMax) throw UsageError("too many arguments: " + m->positional.back());
  return true;
}

bool Args::has(const std::string& name) const { return m->declared(name).cli->count() != 0; }

std::string Args::get(const std::string& name) const {
  const auto& o = m->declared(name);
  if (o.flag) return o.cli->count() ? "1" : "";
  if (o.repeat) throw std::logic_error("reefsearch " + m->command + ": --" + name + " is repeatable (getAll)");
  return o.cli->count() ? o.value : o.def;
}

std::vector<std::string> Args::getAll(const std::string& name) const {
  const auto& o = m->declared(name);
  if (!o.repeat) throw std::logic_error("reefsearch " + m->command + ": --" + name + " is not repeatable");
  return o.values;
}

std::vector<int> Args::getInts(const std::string& name) const {
  const auto& o = m->declared(name);
  if (!o.list) throw std::logic_error("reefsearch " + m->command + ": --" + name + " is not an integer list");
  const std::string text = o.cli->count() ? o.value : o.def;
  std::vector<int> out;
  if (text.empty()) return out;
  for (const auto& part : CLI::detail::split(text, ',')) {
    long long v = 0;
    if (!decimal(part, &v)) throw std::logic_error("reefsearch " + m->command + ": bad default of --" + name);
    out.push_back(static_cast<int>(v));
  }
  return out;
}

double Args::getDouble(const std::string& name) const {
  std::string v = get(name);
  char* end = nullptr;
  double d = std::strtod(v.c_str(), &end);
  if (v.empty() || *end) throw UsageError("--" + name + " expects a number, got '" + v + "'");
  return d;
}

long long Args::getInt(const std::string& name) const {
  std::string v = get(name);
  char* end = nullptr;
  long long d = std::strtoll(v.c_str(), &end, 10);
  if (v.empty() || *end) throw UsageError("--" + name + " expects an integer, got '" + v + "'");
  return d;
}

std::pair<int, int> Args::getSize(const std::string& name, bool square) const {
  const std::string v = get(name);
  if (v.empty()) return {0, 0};
  const std::string expected = square ? "N or WxH, e.g. 512 or 640x480" : "WxH, e.g. 640x480";
  const auto x = v.find('x');
  long long w = 0, h = 0;
  const bool ok = x == std::string::npos ? square && decimal(v, &w) && (h = w, true)
                                         : decimal(v.substr(0, x), &w) && decimal(v.substr(x + 1), &h);
  if (!ok || w <= 0 || h <= 0 || w > 1000000 || h > 1000000)
    throw UsageError("--" + name + " expects " + expected + ", got '" + v + "'");
  return {static_cast<int>(w), static_cast<int>(h)};
}

const std::vector<std::string>& Args::positional() const { return m->positional; }

std::string Args::help() const {
  std::ostringstream o;
  o << "usage: reefsearch " << m->command << " " << m->synopsis << "\n\n" << m->description << "\n";
  if (!m->posHelp.empty()) o << "\n  " << m->posMetavar << "\n      " << m->posHelp << "\n";
  o << "\noptions:\n";
  for (auto& opt : m->opts) {
    std::string left = "--" + opt->name + (opt->metavar.empty() ? "" : " " + opt->metavar);
    o << "  " << left << "\n      " << opt->help;
    if (!opt->note.empty()) o << "; " << opt->note;
    if (opt->cli->get_required()) o << " (required)";
    if (!opt->def.empty()) o << " (default: " << opt->def << ")";
    o << "\n";
  }
  return o.str();
}

int runCommand(const char* name, int (*run)(int argc, char** argv), int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const UsageError& e) {
    std::fprintf(stderr, "reefsearch %s: %s\n", name, e.what());
    return 2;
  } catch (const Cancelled&) {
    std::fprintf(stderr, "error: cancelled; nothing of the unfinished step was written\n");
    return 1;
  } catch (const OptionError& e) {
    // A rule found while working names its fields by key: worded as this CLI's flags. Any other
    // OptionError (a stored record's bad field) keeps the core's words.
    if (!e.isRelation()) {
      std::fprintf(stderr, "error: %s\n", e.what());
      return 1;
    }
    const std::string m = e.worded([](const std::string& key) {
      std::string flag = key;
      std::replace(flag.begin(), flag.end(), '_', '-');
      return "--" + flag;
    });
    std::fprintf(stderr, "error: %s\n", m.c_str());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}

}  // namespace reef::cli
