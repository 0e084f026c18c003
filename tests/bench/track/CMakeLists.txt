# bench_track: trackSource against the bare decode + ORB + BFMatcher pipeline (not a ctest test).
add_executable(bench_track bench_track.cpp)
target_link_libraries(bench_track PRIVATE reef_track)
target_compile_definitions(bench_track PRIVATE REEF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
reef_set_warnings(bench_track)

# measure_track: the measurements behind the tracking defaults (see core/track/README.md).
add_executable(measure_track measure_track.cpp)
target_link_libraries(measure_track PRIVATE reef_track)
target_compile_definitions(measure_track PRIVATE REEF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
reef_set_warnings(measure_track)
