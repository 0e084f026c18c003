#include "app/cli/args.h"

#include <cstdlib>
#include <iostream>
#include <sstream>

namespace reef::cli {

Args::Args(std::string command, std::string synopsis, std::string description)
    : m_command(std::move(command)), m_synopsis(std::move(synopsis)), m_description(std::move(description)) {
  option("help", "", "show this help and exit");
}

Args& Args::option(const std::string& name, const std::string& metavar, const std::string& help,
                   const std::string& defaultValue) {
  m_opts.push_back({name, Opt{metavar, help, defaultValue}});
  return *this;
}

Args& Args::repeatable(const std::string& name, const std::string& metavar, const std::string& help) {
  m_opts.push_back({name, Opt{metavar, help + " (repeatable)", "", true}});
  return *this;
}

Args& Args::positionals(const std::string& metavar, int min, int max, const std::string& help) {
  m_posMetavar = metavar;
  m_posMin = min;
  m_posMax = max;
  m_posHelp = help;
  return *this;
}

bool Args::parse(int argc, char** argv) {
  for (int i = 0; i < argc; ++i) {
    std::string a = argv[i];
    if (a.size() > 2 && a.compare(0, 2, "--") == 0) {
      std::string name = a.substr(2), value;
      bool inlineValue = false;
      auto eq = name.find('=');
      if (eq != std::string::npos) {
        value = name.substr(eq + 1);
        name = name.substr(0, eq);
        inlineValue = true;
      }
      const Opt* opt = nullptr;
      for (auto& o : m_opts)
        if (o.first == name) opt = &o.second;
      if (!opt) throw UsageError("unknown option --" + name + " (see reefsearch " + m_command + " --help)");
      if (name == "help") {
        std::cout << help();
        return false;
      }
      if (opt->metavar.empty()) {
        if (inlineValue) throw UsageError("--" + name + " takes no value");
        value = "1";
      } else if (!inlineValue) {
        if (i + 1 >= argc) throw UsageError("--" + name + " needs a value " + opt->metavar);
        value = argv[++i];
      }
      if (opt->repeat) {
        m_lists[name].push_back(value);
      } else if (m_values.count(name)) {
        throw UsageError("--" + name + " given twice (it takes one value; see reefsearch " + m_command + " --help)");
      }
      m_values[name] = value;
    } else {
      m_positional.push_back(a);
    }
  }
  int n = static_cast<int>(m_positional.size());
  if (n < m_posMin) throw UsageError("missing " + m_posMetavar + " (see reefsearch " + m_command + " --help)");
  if (m_posMax >= 0 && n > m_posMax) throw UsageError("too many arguments: " + m_positional.back());
  return true;
}

bool Args::has(const std::string& name) const { return m_values.count(name) != 0; }

const Args::Opt& Args::declared(const std::string& name) const {
  for (auto& o : m_opts)
    if (o.first == name) return o.second;
  throw std::logic_error("reefsearch " + m_command + ": option --" + name + " read but never declared");
}

std::string Args::get(const std::string& name) const {
  const Opt& opt = declared(name);
  auto it = m_values.find(name);
  return it != m_values.end() ? it->second : opt.def;
}

std::vector<std::string> Args::getAll(const std::string& name) const {
  if (!declared(name).repeat) throw std::logic_error("reefsearch " + m_command + ": --" + name + " is not repeatable");
  auto it = m_lists.find(name);
  return it != m_lists.end() ? it->second : std::vector<std::string>{};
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

std::string Args::help() const {
  std::ostringstream o;
  o << "usage: reefsearch " << m_command << " " << m_synopsis << "\n\n" << m_description << "\n";
  if (!m_posHelp.empty()) o << "\n  " << m_posMetavar << "\n      " << m_posHelp << "\n";
  o << "\noptions:\n";
  for (auto& [name, opt] : m_opts) {
    std::string left = "--" + name + (opt.metavar.empty() ? "" : " " + opt.metavar);
    o << "  " << left << "\n      " << opt.help;
    if (!opt.def.empty()) o << " (default: " << opt.def << ")";
    o << "\n";
  }
  return o.str();
}

}  // namespace reef::cli
