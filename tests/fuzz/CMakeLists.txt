# libFuzzer targets for every reader of outside input (tests/fuzz/README in run_fuzz.sh).
# Built only with -DREEF_FUZZ=ON and clang; use -DREEF_WITH_TORCH=OFF so nothing links LibTorch:
#   CC=clang CXX=clang++ cmake -G Ninja -S . -B build-fuzz -DREEF_FUZZ=ON -DREEF_WITH_TORCH=OFF \
#     -DREEF_BUILD_GUI=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo
#   tests/fuzz/run_fuzz.sh 60
option(REEF_FUZZ "Build the libFuzzer targets of tests/fuzz (clang only)" OFF)
if(NOT REEF_FUZZ)
  return()
endif()
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(WARNING "REEF_FUZZ=ON needs clang (CXX=clang++); the fuzz targets are not built")
  return()
endif()
if(REEF_TORCH)
  message(WARNING "REEF_FUZZ=ON: configure with -DREEF_WITH_TORCH=OFF so the LibTorch plugin is not built with the fuzzer flags")
endif()

# Coverage + sanitizers for the code under test: every reef library these targets link is
# instrumented (fuzzer-no-link), the targets themselves get the libFuzzer main.
set(REEF_FUZZ_SANITIZERS address,undefined)
set(REEF_FUZZ_COMPILE_FLAGS -fsanitize=fuzzer-no-link,${REEF_FUZZ_SANITIZERS}
    -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)
foreach(lib reef_util reef_store reef_embed reef_search reef_project reef_cluster reef_track reef_video reef_synth)
  if(TARGET ${lib})
    target_compile_options(${lib} PRIVATE ${REEF_FUZZ_COMPILE_FLAGS})
    # Whatever else links an instrumented library in this build (tests, the CLI) needs the runtimes.
    target_link_options(${lib} INTERFACE -fsanitize=${REEF_FUZZ_SANITIZERS})
  endif()
endforeach()

set(REEF_FUZZ_CORPUS_DIR ${CMAKE_CURRENT_SOURCE_DIR}/corpus)

# reef_add_fuzzer(NAME SOURCE DEPS lib ...)
function(reef_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  add_executable(${name} ${name}.cpp)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
  target_compile_options(${name} PRIVATE ${REEF_FUZZ_COMPILE_FLAGS})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,${REEF_FUZZ_SANITIZERS})
  reef_set_warnings(${name})
  # Regression: every kept corpus input once (no mutation), so a fixed finding stays fixed.
  if(EXISTS ${REEF_FUZZ_CORPUS_DIR}/${name})
    add_test(NAME ${name}_corpus COMMAND ${name} -runs=0 -timeout=5 -rss_limit_mb=2048
             ${REEF_FUZZ_CORPUS_DIR}/${name})
    set_tests_properties(${name}_corpus PROPERTIES LABELS "fuzz" TIMEOUT 300)
  endif()
endfunction()

reef_add_fuzzer(fuzz_npy DEPS reef_util)
reef_add_fuzzer(fuzz_json DEPS reef_util)
reef_add_fuzzer(fuzz_weights DEPS reef_embed reef_util)
reef_add_fuzzer(fuzz_project DEPS reef_project reef_store reef_util)
reef_add_fuzzer(fuzz_labels DEPS reef_project reef_util)
reef_add_fuzzer(fuzz_pack DEPS reef_search reef_embed reef_util)
reef_add_fuzzer(fuzz_model_blob DEPS reef_embed reef_util)

add_custom_target(reef_fuzzers DEPENDS fuzz_npy fuzz_json fuzz_weights fuzz_project fuzz_labels fuzz_pack fuzz_model_blob)
