# Scale benchmark of the merge workbench (not a test: run by hand, see tests/bench/README.md).
add_executable(bench_workbench bench_workbench.cpp)
target_link_libraries(bench_workbench PRIVATE reef_ui)
reef_set_warnings(bench_workbench)

# The live preview's worker with and without reading ahead, beside the bare engine loop
# (bench_preview.py drives it on real footage).
add_executable(bench_preview bench_preview.cpp)
target_link_libraries(bench_preview PRIVATE reef_ui)
reef_set_warnings(bench_preview)
