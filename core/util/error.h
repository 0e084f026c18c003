#pragma once
// Errors of the engine. Every failure that a user can cause (bad input, a file that cannot be
// written, a project from a newer version) is an reef::Error with a one-line message that names the
// thing at fault; the CLI prints it after "error: " and exits 1, the GUI shows it in a message box.

#include <sstream>
#include <stdexcept>
#include <string>

namespace reef {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

// Thrown by JobContext::checkCancelled() when the user asked to stop. Not a failure: callers roll
// back what the job was doing and report "cancelled".
class Cancelled : public Error {
 public:
  Cancelled() : Error("cancelled") {}
};

namespace detail {
template <typename... Args>
std::string concat(Args&&... args) {
  std::ostringstream out;
  (out << ... << args);
  return out.str();
}
}  // namespace detail

}  // namespace reef

// REEF_CHECK(cond, parts...): throws reef::Error(parts...) when cond is false.
#define REEF_CHECK(cond, ...)                                  \
  do {                                                         \
    if (!(cond)) throw ::reef::Error(::reef::detail::concat(__VA_ARGS__)); \
  } while (0)

#define REEF_FAIL(...) throw ::reef::Error(::reef::detail::concat(__VA_ARGS__))
