#pragma once
// A small declarative argument parser for the CLI's subcommands: options are declared with their
// help text, parsing fails with a UsageError (exit code 2) on anything unknown or missing, or an
// option given twice unless it is declared repeatable (its values accumulate: getAll).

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
  // Declares --name VALUE that may be given several times; getAll() returns every value in order.
  Args& repeatable(const std::string& name, const std::string& metavar, const std::string& help);
  // Declares positionals: min..max count (max < 0: unbounded).
  Args& positionals(const std::string& metavar, int min, int max, const std::string& help);

  // Parses argv after the subcommand. Returns false when --help was given (help printed to stdout).
  bool parse(int argc, char** argv);

  bool has(const std::string& name) const;
  // The value or the declared default; an undeclared name is a programming error (std::logic_error).
  std::string get(const std::string& name) const;
  std::vector<std::string> getAll(const std::string& name) const;  // a repeatable option's values
  double getDouble(const std::string& name) const;
  long long getInt(const std::string& name) const;
  const std::vector<std::string>& positional() const { return m_positional; }
  std::string help() const;

 private:
  struct Opt {
    std::string metavar, help, def;
    bool repeat = false;
  };
  const Opt& declared(const std::string& name) const;
  std::string m_command, m_synopsis, m_description;
  std::vector<std::pair<std::string, Opt>> m_opts;
  std::map<std::string, std::string> m_values;
  std::map<std::string, std::vector<std::string>> m_lists;
  std::vector<std::string> m_positional;
  std::string m_posMetavar, m_posHelp;
  int m_posMin = 0, m_posMax = 0;
};

// Runs an options struct's check() and turns its reef::Error into a UsageError (exit code 2): a bad
// option value is a usage error in every command.
template <class Options>
void checkOptions(const Options& o) {
  try {
    o.check();
  } catch (const std::exception& e) {
    throw UsageError(e.what());
  }
}

}  // namespace reef::cli
