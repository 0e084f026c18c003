// The command-line reading shared by the benchmarks of tests/bench/search.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string>

namespace reef::bench {

// The value after option argv[i] (i moves on to it); exits with status 2 when there is none.
inline std::string nextArg(int argc, char** argv, int& i) {
  if (i + 1 >= argc) {
    std::fprintf(stderr, "%s needs a value\n", argv[i]);
    std::exit(2);
  }
  return argv[++i];
}

}  // namespace reef::bench
