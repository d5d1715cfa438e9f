cmake_minimum_required(VERSION 3.18)
project(mipgather VERSION 0.1.0 LANGUAGES CXX C)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(MG_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(MG_FUZZ "Build libFuzzer targets (needs clang)" OFF)
option(MG_WITH_VDB "Build mg-export-vdb (OpenVDB); the sanitizer build leaves it out" ON)

# Dependencies: all from Debian's apt (tools/setup.sh installs them).
# TBB and OpenEXR come from their CMake configs first, so OpenVDB's Find modules
# (added to the module path below) do not shadow them.
find_package(TBB CONFIG REQUIRED)
find_package(OpenEXR CONFIG REQUIRED)
find_package(embree 3 REQUIRED)
find_package(TinyGLTF CONFIG REQUIRED)
find_package(GTest REQUIRED)
find_package(PNG REQUIRED)
find_package(JPEG REQUIRED)
if(MG_WITH_VDB)
  list(APPEND CMAKE_MODULE_PATH /usr/lib/x86_64-linux-gnu/cmake/OpenVDB /usr/lib/cmake/OpenVDB)
  find_package(OpenVDB REQUIRED)
endif()

# Warnings as an INTERFACE target (STYLE.md).
add_library(mg_warnings INTERFACE)
target_compile_options(mg_warnings INTERFACE -Wall -Wextra -Wno-unused-parameter)
if(MG_SANITIZE)
  add_compile_options(-fsanitize=address,undefined,float-cast-overflow -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined,float-cast-overflow)
endif()

# Every test's $TMPDIR: emptied before the suite, and whatever is left in it afterwards fails
# test_tmpdir.leftovers (tests/CMakeLists.txt).
set(MG_TEST_TMPDIR ${CMAKE_BINARY_DIR}/test-tmp)
include(cmake/MgTargets.cmake)
enable_testing()
include(GoogleTest)

add_subdirectory(formats)
add_subdirectory(stages)
add_subdirectory(tools)
add_subdirectory(tests)
