# bench_ward: the C++ side of tests/bench/cluster/bench_ward.py (not a test).
add_executable(bench_ward bench_ward.cpp)
target_link_libraries(bench_ward PRIVATE reef_cluster reef_util)
reef_set_warnings(bench_ward)
