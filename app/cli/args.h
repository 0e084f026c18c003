#pragma once
// A small declarative argument parser for the CLI's subcommands: options are declared with their
// help text, parsing fails with a UsageError (exit code 2) on anything unknown or missing.

#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace reef::cli {

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class Args {
 public:
  Args(std::string command, std::string synopsis, std::string description);
  // Declares --name VALUE (metavar non-empty) or a flag --name (metavar empty).
  Args& option(const std::string& name, const std::string& metavar, const std::string& help,
               const std::string& defaultValue = "");
  // Declares positionals: min..max count (max < 0: unbounded).
  Args& positionals(const std::string& metavar, int min, int max, const std::string& help);

  // Parses argv after the subcommand. Returns false when --help was given (help printed to stdout).
  bool parse(int argc, char** argv);

  bool has(const std::string& name) const;
  std::string get(const std::string& name) const;  // value or declared default
  double getDouble(const std::string& name) const;
  long long getInt(const std::string& name) const;
  const std::vector<std::string>& positional() const { return m_positional; }
  std::string help() const;

 private:
  struct Opt {
    std::string metavar, help, def;
  };
  std::string m_command, m_synopsis, m_description;
  std::vector<std::pair<std::string, Opt>> m_opts;
  std::map<std::string, std::string> m_values;
  std::vector<std::string> m_positional;
  std::string m_posMetavar, m_posHelp;
  int m_posMin = 0, m_posMax = 0;
};

}  // namespace reef::cli
