reef_add_library(reef_util
  SOURCES npy.cpp fileio.cpp json.cpp csv.cpp plugin.cpp memory.cpp
  DEPS Threads::Threads ${CMAKE_DL_LIBS}
  # nlohmann/json: header-only, included by json.cpp alone (its 25,000 lines stay out of our headers).
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
# plugin.cpp: the ABI string the LibTorch plugin must match, and where the build tree keeps it.
# The commit the build was configured at joins the ABI string, so that a plugin of another commit
# (whose structs may differ) is refused even while the version number stays the same.
execute_process(COMMAND git rev-parse --short=12 HEAD WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
  OUTPUT_VARIABLE REEF_GIT_COMMIT OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT REEF_GIT_COMMIT)
  set(REEF_GIT_COMMIT "unknown")
endif()
set_property(SOURCE plugin.cpp APPEND PROPERTY COMPILE_DEFINITIONS
  REEF_VERSION_STRING="${PROJECT_VERSION} ${REEF_GIT_COMMIT}")
if(REEF_TORCH)
  set_property(SOURCE plugin.cpp APPEND PROPERTY COMPILE_DEFINITIONS
    REEF_TORCH_PLUGIN_BUILD_PATH="${REEF_TORCH_PLUGIN_DIR}/libreefsearch-torch.so" REEF_BUILD_DIR="${CMAKE_BINARY_DIR}/")
endif()
