// The message of the reef::Error that f() throws, or "(no error)" when it throws none, for tests of
// bad input (a message that names the thing). Other exceptions pass through.
#pragma once

#include <string>
#include <utility>

#include "core/util/error.h"

namespace reef {

template <typename F>
std::string errorOf(F&& f) {
  try {
    std::forward<F>(f)();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace reef
