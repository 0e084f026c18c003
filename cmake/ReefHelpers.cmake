# Helper functions shared by every target. Functions, not macros: no variable leaks.

# Warnings for our own code only (never for third-party headers).
function(reef_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wno-unused-parameter)
endfunction()

# reef_add_library(NAME SOURCES a.cpp b.cpp ... [DEPS lib ...] [PRIVATE_DEPS lib ...])
# One static library per core module; include paths are relative to the repository root
# (#include "core/util/error.h").
function(reef_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  target_compile_definitions(${name} PUBLIC QT_NO_KEYWORDS)
  set_target_properties(${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  reef_set_warnings(${name})
endfunction()

# reef_needs_torch_plugin(TARGET): a program that may open the LibTorch plugin (core/util/plugin.h)
# gets it built first, so that a test run never finds a stale or missing plugin.
function(reef_needs_torch_plugin target)
  if(TARGET reefsearch-torch)
    add_dependencies(${target} reefsearch-torch)
  endif()
endfunction()

# reef_add_gtest(NAME SOURCES a_test.cpp ... DEPS lib ... [LABELS l ...] [TIMEOUT s])
function(reef_add_gtest name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  reef_needs_torch_plugin(${name})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    REEF_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    REEF_PYTHON="${REEF_PYTHON_EXE}")
  reef_set_warnings(${name})
  add_test(NAME ${name} COMMAND ${name})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 600)
  endif()
  set_tests_properties(${name} PROPERTIES TIMEOUT ${ARG_TIMEOUT} LABELS "core;${ARG_LABELS}"
    ENVIRONMENT "REEF_SHARED_DATA=${PROJECT_SOURCE_DIR}/../shared/data")
endfunction()

# reef_add_qtest(NAME SOURCES a_test.cpp ... DEPS lib ...): QtTest, run offscreen.
function(reef_add_qtest name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  reef_needs_torch_plugin(${name})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} Qt5::Test)
  set_target_properties(${name} PROPERTIES AUTOMOC ON)
  reef_set_warnings(${name})
  add_test(NAME ${name} COMMAND ${name})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  set_tests_properties(${name} PROPERTIES TIMEOUT ${ARG_TIMEOUT} LABELS "ui"
    ENVIRONMENT "QT_QPA_PLATFORM=offscreen")
endfunction()
