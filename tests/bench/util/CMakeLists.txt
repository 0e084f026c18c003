# bench_json: core/util/json's parse and dump (bench_json.py runs it against Python's json).
add_executable(bench_json bench_json.cpp)
target_link_libraries(bench_json PRIVATE reef_util)
reef_set_warnings(bench_json)
