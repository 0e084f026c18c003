# bench_json: core/util/json's parse and dump (bench_json.py runs it against Python's json).
add_executable(bench_json bench_json.cpp)
# nlohmann/json directly too: the floor of its parser (a SAX handler that keeps nothing).
target_link_libraries(bench_json PRIVATE reef_util nlohmann_json::nlohmann_json)
reef_set_warnings(bench_json)
