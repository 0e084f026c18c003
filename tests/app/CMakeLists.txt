reef_add_gtest(cli_test SOURCES cli_test.cpp DEPS reef_util ${OpenCV_LIBS} TIMEOUT 300)
add_dependencies(cli_test reefsearch)
target_compile_definitions(cli_test PRIVATE REEF_CLI="$<TARGET_FILE:reefsearch>")
