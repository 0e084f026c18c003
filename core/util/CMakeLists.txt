reef_add_library(reef_util
  SOURCES npy.cpp fileio.cpp json.cpp csv.cpp plugin.cpp memory.cpp
  DEPS Threads::Threads ${CMAKE_DL_LIBS})
# plugin.cpp: the ABI string the LibTorch plugin must match, and where the build tree keeps it.
set_property(SOURCE plugin.cpp APPEND PROPERTY COMPILE_DEFINITIONS REEF_VERSION_STRING="${PROJECT_VERSION}")
if(REEF_TORCH)
  set_property(SOURCE plugin.cpp APPEND PROPERTY COMPILE_DEFINITIONS
    REEF_TORCH_PLUGIN_BUILD_PATH="${REEF_TORCH_PLUGIN_DIR}/libreefsearch-torch.so" REEF_BUILD_DIR="${CMAKE_BINARY_DIR}/")
endif()
