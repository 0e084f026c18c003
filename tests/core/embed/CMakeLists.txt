# core/embed tests. The parity tests run tests/core/embed/make_reference.py with Debian's
# python3-torchvision (REEF_PYTHON) into a temporary folder; nothing is downloaded.
reef_add_gtest(embed_weights_test SOURCES weights_test.cpp DEPS reef_embed LABELS embed TIMEOUT 300)
reef_add_gtest(embed_test SOURCES embed_test.cpp DEPS reef_embed LABELS embed TIMEOUT 600)

# The project service (core/project/embed_service.cpp). Until core/project/CMakeLists.txt lists that
# source in reef_project, the test compiles it itself.
set(_embed_service_sources embed_service_test.cpp)
get_target_property(_reef_project_sources reef_project SOURCES)
if(NOT "embed_service.cpp" IN_LIST _reef_project_sources)
  list(APPEND _embed_service_sources ${PROJECT_SOURCE_DIR}/core/project/embed_service.cpp)
endif()
reef_add_gtest(embed_service_test SOURCES ${_embed_service_sources} DEPS reef_project reef_embed LABELS embed TIMEOUT 600)

# The CLI commands of app/cli/cmd_embed.cpp, through a small stand-in main (cli_driver.cpp).
add_executable(embed_cli_driver cli_driver.cpp ${PROJECT_SOURCE_DIR}/app/cli/cmd_embed.cpp
  ${PROJECT_SOURCE_DIR}/app/cli/args.cpp ${PROJECT_SOURCE_DIR}/app/cli/progress.cpp)
reef_needs_torch_plugin(embed_cli_driver)
if(NOT "embed_service.cpp" IN_LIST _reef_project_sources)
  target_sources(embed_cli_driver PRIVATE ${PROJECT_SOURCE_DIR}/core/project/embed_service.cpp)
endif()
target_include_directories(embed_cli_driver PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(embed_cli_driver PRIVATE reef_project reef_embed)
reef_set_warnings(embed_cli_driver)
reef_add_gtest(embed_cli_test SOURCES embed_cli_test.cpp DEPS reef_project reef_embed LABELS embed TIMEOUT 600)
add_dependencies(embed_cli_test embed_cli_driver)
target_compile_definitions(embed_cli_test PRIVATE REEF_EMBED_CLI="$<TARGET_FILE:embed_cli_driver>")

# The benchmark tools of tests/bench/embed, as long as tests/bench/CMakeLists.txt does not add that
# folder itself (tests/bench/embed/CMakeLists.txt also returns early when added twice).
file(READ ${PROJECT_SOURCE_DIR}/tests/bench/CMakeLists.txt _reef_bench_list)
if(NOT _reef_bench_list MATCHES "add_subdirectory\\(embed\\)")
  add_subdirectory(${PROJECT_SOURCE_DIR}/tests/bench/embed ${CMAKE_BINARY_DIR}/tests/bench/embed-from-core)
endif()
