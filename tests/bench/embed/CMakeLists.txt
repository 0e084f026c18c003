# bench_embed: the speed table and end-to-end embedding against the bare forward (not a ctest test).
# measure_embed: the measurements behind the sequence-embedding default (see core/embed/README.md).
# bench_sha256: the weight-file checksum's speed (bench_sha256.py runs it against hashlib).
# Guarded: tests/core/embed adds this folder itself until tests/bench/CMakeLists.txt lists it.
if(TARGET bench_embed)
  return()
endif()
get_target_property(_reef_project_sources reef_project SOURCES)
set(_embed_service_src)
if(NOT "embed_service.cpp" IN_LIST _reef_project_sources)
  set(_embed_service_src ${PROJECT_SOURCE_DIR}/core/project/embed_service.cpp)
endif()
foreach(tool bench_embed measure_embed)
  add_executable(${tool} ${tool}.cpp ${_embed_service_src})
  reef_needs_torch_plugin(${tool})
  target_link_libraries(${tool} PRIVATE reef_project reef_embed)
  target_compile_definitions(${tool} PRIVATE REEF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  reef_set_warnings(${tool})
endforeach()

add_executable(bench_sha256 bench_sha256.cpp)
target_link_libraries(bench_sha256 PRIVATE reef_embed)
reef_set_warnings(bench_sha256)
