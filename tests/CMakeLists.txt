# Test references in Python must be Debian's interpreter (it has numpy, scipy, torch, sklearn).
set(REEF_PYTHON_EXE "/usr/bin/python3" CACHE FILEPATH "Python with Debian's numpy/scipy/torch")
set(REEF_PYTHON_EXE "${REEF_PYTHON_EXE}" PARENT_SCOPE)

foreach(module util store synth video track cluster embed search train eval project)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/core/${module}/CMakeLists.txt)
    add_subdirectory(core/${module})
  endif()
endforeach()
if(REEF_BUILD_GUI AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/ui/CMakeLists.txt)
  add_subdirectory(ui)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/app/CMakeLists.txt)
  add_subdirectory(app)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()

# libFuzzer targets: tests/fuzz/CMakeLists.txt declares REEF_FUZZ (OFF by default, clang only).
add_subdirectory(fuzz)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/reliability/CMakeLists.txt)
  add_subdirectory(reliability)
endif()

# The layering rules (core/ without Qt, no engine module above its place, LibTorch out of headers,
# no SQL in ui/, CLI and GUI apart), checked on every include; and the checker on planted violations.
add_test(NAME layering_test COMMAND ${REEF_PYTHON_EXE} ${CMAKE_CURRENT_SOURCE_DIR}/layering/check_layering.py ${PROJECT_SOURCE_DIR})
add_test(NAME layering_checker_test COMMAND ${REEF_PYTHON_EXE} ${CMAKE_CURRENT_SOURCE_DIR}/layering/check_layering.py --self-test)
set_tests_properties(layering_test layering_checker_test PROPERTIES LABELS "layering" TIMEOUT 60)
# What the programs link and load: LibTorch only through its plugin, and only for the commands that
# need a neural network; the light CLI without image codecs (tests/layering/check_binaries.py).
add_test(NAME binaries_test COMMAND ${REEF_PYTHON_EXE} ${CMAKE_CURRENT_SOURCE_DIR}/layering/check_binaries.py ${CMAKE_BINARY_DIR})
set_tests_properties(binaries_test PROPERTIES LABELS "layering" TIMEOUT 300)
# The .debs: the main package works without LibTorch, the torch package adds the plugin.
add_test(NAME package_test COMMAND ${REEF_PYTHON_EXE} ${CMAKE_CURRENT_SOURCE_DIR}/packaging/check_package.py ${CMAKE_BINARY_DIR})
set_tests_properties(package_test PROPERTIES LABELS "packaging" TIMEOUT 300 SKIP_RETURN_CODE 77)

# The survey recipes (packaging/survey, docs/survey.md): shards tracked one after the other, with GNU
# parallel and as a SLURM job array on a single-node SLURM this test starts (root only), each
# combined and clustered; every result holds exactly the sum of its shards. Skips (77) without
# parallel, SLURM or munge, or when the daemons do not come up.
add_test(NAME survey_test COMMAND ${REEF_PYTHON_EXE} ${CMAKE_CURRENT_SOURCE_DIR}/survey/survey_test.py ${CMAKE_BINARY_DIR} --slurm)
set_tests_properties(survey_test PROPERTIES LABELS "survey" TIMEOUT 900 SKIP_RETURN_CODE 77)

