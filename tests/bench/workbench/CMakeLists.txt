# Scale benchmark of the merge workbench (not a test: run by hand, see tests/bench/README.md).
add_executable(bench_workbench bench_workbench.cpp)
target_link_libraries(bench_workbench PRIVATE reef_ui)
reef_set_warnings(bench_workbench)
