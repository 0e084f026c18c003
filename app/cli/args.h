#pragma once
// The CLI's subcommand options, parsed by CLI11 (libcli11-dev; only args.cpp includes it). A command
// declares each option once, with its help text and default, and what CLI11 checks for it: choices,
// a required option, options that exclude each other, comma-separated integer lists, repeatable
// options whose values accumulate. Parsing fails with a UsageError (exit code 2) naming the option
// on anything unknown, missing, out of its choices or range, or given twice when it takes one value.

#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace reef::cli {

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class Args {
 public:
  Args(std::string command, std::string synopsis, std::string description);
  ~Args();
  Args(const Args&) = delete;
  Args& operator=(const Args&) = delete;

  // Declares --name VALUE (metavar non-empty) or a flag --name (metavar empty).
  Args& option(const std::string& name, const std::string& metavar, const std::string& help,
               const std::string& defaultValue = "");
  // Declares --name VALUE that may be given several times; getAll() returns every value in order.
  Args& repeatable(const std::string& name, const std::string& metavar, const std::string& help);
  // Declares --name A,B,... : integers in [lo, hi] separated by commas (getInts).
  Args& intList(const std::string& name, const std::string& metavar, const std::string& help,
                const std::string& defaultValue, int lo, int hi);
  // Declares positionals: min..max count (max < 0: unbounded).
  Args& positionals(const std::string& metavar, int min, int max, const std::string& help);
  // Checks on declared options (CLI11 validators and conditions).
  Args& choices(const std::string& name, const std::vector<std::string>& allowed);
  Args& required(const std::string& name);
  Args& excludes(const std::string& a, const std::string& b);  // not both
  Args& together(const std::string& a, const std::string& b);  // both or neither

  // Parses argv after the subcommand. Returns false when --help was given (help printed to stdout).
  bool parse(int argc, char** argv);

  bool has(const std::string& name) const;
  // The value or the declared default; an undeclared name is a programming error (std::logic_error).
  std::string get(const std::string& name) const;
  std::vector<std::string> getAll(const std::string& name) const;  // a repeatable option's values
  std::vector<int> getInts(const std::string& name) const;          // an intList's values (or its default)
  double getDouble(const std::string& name) const;
  long long getInt(const std::string& name) const;
  // A size "WxH" (or "N" for N x N when `square` is allowed), base-10 positive integers; a
  // UsageError naming the option otherwise. {0, 0} when the option was not given and has no default.
  std::pair<int, int> getSize(const std::string& name, bool square = false) const;
  const std::vector<std::string>& positional() const;
  std::string help() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> m;
};

// Runs one command (argv without the program and the command's name) and turns what it throws into
// the message and exit code every reefsearch command has: a UsageError "reefsearch NAME: ..." and
// 2; a cancellation, a rule between options found while working (OptionError::relation, its
// fields worded as flags: "choose another --name") or any other failure "error: ..." and 1.
int runCommand(const char* name, int (*run)(int argc, char** argv), int argc, char** argv);

}  // namespace reef::cli
