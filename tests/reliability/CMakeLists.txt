# Crash safety and hostile environments: "hours of a person's merging must never be lost".

# The writer that kill_harness.py SIGKILLs mid-edit.
add_executable(reef_edit_stream edit_stream.cpp)
target_link_libraries(reef_edit_stream PRIVATE reef_project)
reef_set_warnings(reef_edit_stream)

# The same for the GUI: the workbench driven by QTest key clicks (offscreen).
if(TARGET reef_ui)
  add_executable(reef_gui_edit_stream gui_edit_stream.cpp)
  target_link_libraries(reef_gui_edit_stream PRIVATE reef_ui Qt5::Test)
  set_target_properties(reef_gui_edit_stream PROPERTIES AUTOMOC ON)
  reef_set_warnings(reef_gui_edit_stream)
endif()

# Disk full, project file deleted while open, read-only file and mount, two writers.
reef_add_gtest(hostile_test SOURCES hostile_test.cpp DEPS reef_project LABELS reliability TIMEOUT 300)

# SIGKILL during edits and CLI jobs; the project must open, pass integrity_check and hold every
# edit that returned. The smoke run is small (CI); run the script by hand for more trials.
if(TARGET reefsearch)
  add_test(NAME kill_harness_smoke
    COMMAND ${REEF_PYTHON_EXE} ${CMAKE_CURRENT_SOURCE_DIR}/kill_harness.py
            --reefsearch $<TARGET_FILE:reefsearch>
            --edit-stream $<TARGET_FILE:reef_edit_stream>
            $<$<TARGET_EXISTS:reef_gui_edit_stream>:--gui-stream=$<TARGET_FILE:reef_gui_edit_stream>>
            --trials 25 --seed 1 --max-delay 1.5)
  set_tests_properties(kill_harness_smoke PROPERTIES TIMEOUT 180 LABELS "reliability")
endif()
