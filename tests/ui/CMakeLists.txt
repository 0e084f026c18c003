reef_add_qtest(main_window_test SOURCES main_window_test.cpp DEPS reef_ui TIMEOUT 900)
target_compile_definitions(main_window_test PRIVATE REEF_SCREENSHOT_DIR="${CMAKE_BINARY_DIR}/screenshots")
reef_add_qtest(workbench_test SOURCES workbench_test.cpp DEPS reef_ui)
target_compile_definitions(workbench_test PRIVATE REEF_SCREENSHOT_DIR="${CMAKE_BINARY_DIR}/screenshots")
