# core/search tests (heatmap arithmetic, engine, steering, dive pack and runtime) and the project
# service core/project/search_service (exemplars in a project).
reef_add_gtest(search_test SOURCES heatmap_test.cpp engine_test.cpp steer_test.cpp steer_sim_test.cpp
  DEPS reef_testbed reef_search reef_synth reef_embed reef_util LABELS search TIMEOUT 600)
reef_add_gtest(search_pack_test SOURCES pack_test.cpp
  DEPS reef_search reef_synth reef_embed reef_util LABELS search TIMEOUT 600)
reef_add_gtest(search_service_test SOURCES search_service_test.cpp
  DEPS reef_project reef_search reef_synth reef_embed reef_util LABELS search TIMEOUT 600)

# The CLI commands of app/cli/cmd_search.cpp, through a small stand-in main (cli_driver.cpp).
add_executable(search_cli_driver cli_driver.cpp ${PROJECT_SOURCE_DIR}/app/cli/cmd_search.cpp
  ${PROJECT_SOURCE_DIR}/app/cli/args.cpp ${PROJECT_SOURCE_DIR}/app/cli/progress.cpp)
reef_needs_torch_plugin(search_cli_driver)
target_include_directories(search_cli_driver PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(search_cli_driver PRIVATE reef_project reef_search reef_embed)
reef_set_warnings(search_cli_driver)
reef_add_gtest(search_cli_test SOURCES search_cli_test.cpp
  DEPS reef_project reef_search reef_synth reef_embed reef_util LABELS search TIMEOUT 600)
add_dependencies(search_cli_test search_cli_driver)
target_compile_definitions(search_cli_test PRIVATE REEF_SEARCH_CLI="$<TARGET_FILE:search_cli_driver>")
reef_add_gtest(search_real_test SOURCES search_real_test.cpp
  DEPS reef_search reef_video reef_embed reef_util LABELS search real_data TIMEOUT 600)
# bf16 against fp32 (skips without LibTorch or bf16 instructions) and the pack's precision.
reef_add_gtest(precision_test SOURCES precision_test.cpp
  DEPS reef_eval reef_search reef_synth reef_embed reef_util LABELS search embed TIMEOUT 600)
