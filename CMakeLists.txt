cmake_minimum_required(VERSION 3.16)
project(ReefSearch VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(REEF_BUILD_GUI "Build the Qt GUI (reefsearch-studio)" ON)
option(REEF_BUILD_TESTS "Build the tests" ON)
option(REEF_WITH_TORCH "Build the LibTorch ResNet18 backend" ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

# Every test links the whole engine with its debug information: about 115 MB an executable, 2.8 GB
# for a build with tests. Compressing the executables' debug sections at link time (gdb reads them)
# brings that to about a third, so that CI fits on a machine with little free disk.
include(CheckLinkerFlag)
check_linker_flag(CXX "-Wl,--compress-debug-sections=zlib" REEF_LINKER_COMPRESSES_DEBUG)
if(REEF_LINKER_COMPRESSES_DEBUG)
  add_link_options("-Wl,--compress-debug-sections=zlib")
endif()

# What install() puts in the main package (packaging/CMakeLists.txt); the plugin is `torch`.
set(CMAKE_INSTALL_DEFAULT_COMPONENT_NAME main)

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(ReefHelpers)

find_package(Threads REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio features2d calib3d)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)  # libcrypto: SHA-256 (core/embed/sha256.cpp)
find_package(nlohmann_json 3.10 REQUIRED)           # JSON text (core/util/json.cpp only; header-only)
find_package(CLI11 2.1 REQUIRED)                    # the CLI's options (app/cli/args.cpp only; header-only)
# The .pth zip container (core/embed/weights_pth.cpp). Through pkg-config: Debian 12's
# libzip-config.cmake names the command-line tools (/usr/bin/zipcmp...) of a package libzip-dev does
# not pull in, and fails without them.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)
if(REEF_BUILD_GUI)
  find_package(Qt5 5.15 REQUIRED COMPONENTS Core Gui Widgets Test)
endif()

# LibTorch is needed by the ResNet18 network and the trainable networks only, and those are built
# into a plugin opened at run time (core/util/plugin.h): REEF_TORCH says whether it is built. Every
# program links without LibTorch either way.
set(REEF_TORCH OFF)
if(REEF_WITH_TORCH)
  find_package(Torch QUIET)
  if(TORCH_FOUND AND TARGET torch)
    set(REEF_TORCH ON)
  else()
    message(WARNING "LibTorch not found (install libtorch-dev): no LibTorch plugin; the resnet18 backend and training are disabled")
  endif()
endif()
set(REEF_TORCH_PLUGIN_DIR "${CMAKE_BINARY_DIR}/lib")

if(REEF_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  find_package(Python3 COMPONENTS Interpreter)
endif()

add_subdirectory(core)
if(REEF_BUILD_GUI)
  add_subdirectory(ui)
endif()
add_subdirectory(app)
add_subdirectory(resources)
if(REEF_BUILD_TESTS)
  add_subdirectory(tests)
endif()
add_subdirectory(packaging)
