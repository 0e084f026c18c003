// core/util/json's parse and dump of one file, best of --repeat: prints one JSON line with the
// seconds of each (bench_json.py sets them against Python's json on the same file), and the floor
// of nlohmann/json's parser on it: its SAX parse into a handler that keeps nothing (the lexer and
// the grammar alone), which no reader built on it can beat.
//
//   bench_json FILE [--repeat N]

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include <nlohmann/json.hpp>

#include "core/util/fileio.h"
#include "core/util/json.h"

namespace {

// Accepts every event and keeps nothing.
struct NullSax {
  using S = nlohmann::json::json_sax_t;
  bool null() { return true; }
  bool boolean(bool) { return true; }
  bool number_integer(S::number_integer_t) { return true; }
  bool number_unsigned(S::number_unsigned_t) { return true; }
  bool number_float(S::number_float_t, const S::string_t&) { return true; }
  bool string(S::string_t&) { return true; }
  bool binary(S::binary_t&) { return true; }
  bool start_object(std::size_t) { return true; }
  bool key(S::string_t&) { return true; }
  bool end_object() { return true; }
  bool start_array(std::size_t) { return true; }
  bool end_array() { return true; }
  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception&) { return false; }
};

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench_json FILE [--repeat N]\n");
    return 2;
  }
  int repeat = 5;
  for (int i = 2; i + 1 < argc; ++i)
    if (!std::strcmp(argv[i], "--repeat")) repeat = std::atoi(argv[i + 1]);
  const std::string text = reef::readFile(argv[1]);
  double parse = 1e30, dump = 1e30, pretty = 1e30, lexFloor = 1e30;
  size_t bytes = 0;
  for (int r = 0; r < repeat; ++r) {
    auto t0 = std::chrono::steady_clock::now();
    reef::Json j = reef::Json::parse(text, argv[1]);
    auto t1 = std::chrono::steady_clock::now();
    std::string out = j.dump();
    auto t2 = std::chrono::steady_clock::now();
    std::string out2 = j.dump(2);
    auto t3 = std::chrono::steady_clock::now();
    bytes = out.size();
    NullSax sax;
    auto t4 = std::chrono::steady_clock::now();
    if (!nlohmann::json::sax_parse(text, &sax, nlohmann::json::input_format_t::json, true)) return 1;
    lexFloor = std::min(lexFloor, std::chrono::duration<double>(std::chrono::steady_clock::now() - t4).count());
    parse = std::min(parse, std::chrono::duration<double>(t1 - t0).count());
    dump = std::min(dump, std::chrono::duration<double>(t2 - t1).count());
    pretty = std::min(pretty, std::chrono::duration<double>(t3 - t2).count());
  }
  std::printf("{\"parse_s\": %.6f, \"dump_s\": %.6f, \"dump_pretty_s\": %.6f, \"nlohmann_floor_s\": %.6f, "
              "\"bytes_in\": %zu, \"bytes_out\": %zu}\n",
              parse, dump, pretty, lexFloor, text.size(), bytes);
  return 0;
}
