# The studio as a real window (Xvfb, openbox, xdotool, import): a first user's session, the project
# file checked afterwards, screenshots in build/screenshots/real_window. Skips (77) without the tools.
add_test(NAME real_window_test
         COMMAND ${REEF_PYTHON_EXE} ${PROJECT_SOURCE_DIR}/tests/gui/real_window_test.py ${CMAKE_BINARY_DIR}
                 ${CMAKE_BINARY_DIR}/screenshots/real_window)
set_tests_properties(real_window_test PROPERTIES LABELS "ui;window" TIMEOUT 300 SKIP_RETURN_CODE 77)
reef_add_qtest(main_window_test SOURCES main_window_test.cpp DEPS reef_ui TIMEOUT 900)
target_compile_definitions(main_window_test PRIVATE REEF_SCREENSHOT_DIR="${CMAKE_BINARY_DIR}/screenshots")
reef_add_qtest(workbench_test SOURCES workbench_test.cpp DEPS reef_ui)
target_compile_definitions(workbench_test PRIVATE REEF_SCREENSHOT_DIR="${CMAKE_BINARY_DIR}/screenshots")
reef_add_qtest(workbench_view_test SOURCES workbench_view_test.cpp DEPS reef_ui)
target_compile_definitions(workbench_view_test PRIVATE REEF_SCREENSHOT_DIR="${CMAKE_BINARY_DIR}/screenshots")
reef_add_qtest(search_tab_test SOURCES search_tab_test.cpp DEPS reef_ui)
reef_add_qtest(search_model_test SOURCES search_model_test.cpp DEPS reef_ui)
reef_add_qtest(heatmap_worker_test SOURCES heatmap_worker_test.cpp DEPS reef_ui)
target_compile_definitions(search_tab_test PRIVATE REEF_SCREENSHOT_DIR="${CMAKE_BINARY_DIR}/screenshots")
reef_add_qtest(eval_report_test SOURCES eval_report_test.cpp DEPS reef_ui)
target_compile_definitions(eval_report_test PRIVATE REEF_SCREENSHOT_DIR="${CMAKE_BINARY_DIR}/screenshots")
reef_add_qtest(train_dialog_test SOURCES train_dialog_test.cpp DEPS reef_ui TIMEOUT 300)
target_compile_definitions(train_dialog_test PRIVATE REEF_SCREENSHOT_DIR="${CMAKE_BINARY_DIR}/screenshots")
reef_add_qtest(import_labels_dialog_test SOURCES import_labels_dialog_test.cpp DEPS reef_ui)
reef_add_qtest(project_session_test SOURCES project_session_test.cpp DEPS reef_ui)
