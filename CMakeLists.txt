cmake_minimum_required(VERSION 3.25)
project(ahead VERSION 0.1.0
  DESCRIPTION "Deterministic real-time controller for human-aware navigation (AHead-VLN)"
  LANGUAGES C CXX)  # C: CycloneDDS's generated code

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_C_STANDARD 11)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

option(AHEAD_WERROR "Treat compiler warnings as errors (on in CI)" OFF)
set(AHEAD_SANITIZE "" CACHE STRING "Sanitizers: empty, 'address,undefined' or 'thread'")

# Warnings for the project's own targets (link ahead_warnings); third-party headers
# come in through imported targets, which CMake marks as system includes.
add_library(ahead_warnings INTERFACE)
target_compile_options(ahead_warnings INTERFACE -Wall -Wextra -Wshadow -Wnon-virtual-dtor
  $<$<BOOL:${AHEAD_WERROR}>:-Werror>)

# libFuzzer (clang only; tools/fuzz): coverage instrumentation everywhere, the fuzzer's
# main in the fuzz_* targets (fuzz/CMakeLists.txt).
option(AHEAD_FUZZ "Build the libFuzzer targets (needs clang; see tools/fuzz)" OFF)
if(AHEAD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "AHEAD_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

# LibTorch (Debian's libtorch-dev): the learned PRA's training tool (tools/pra_train) and
# the LibTorch side of `ahead bench pra --vs-libtorch`. Off by default: the default build,
# the loop and tools/test do not need Torch (tools/pra_train/README.md).
option(AHEAD_WITH_TORCH "Build tools/pra_train and ahead's LibTorch comparison (needs libtorch-dev)" OFF)

if(AHEAD_SANITIZE)
  add_compile_options(-fsanitize=${AHEAD_SANITIZE} -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${AHEAD_SANITIZE})
  add_compile_definitions(AHEAD_SANITIZED=1)
endif()

# The repository root is the include root: #include "rt/executive.hpp".
include_directories(${CMAKE_SOURCE_DIR})

find_package(Threads REQUIRED)
# Logging on the non-RT threads and in the tools (not in rt/ or the pure cores). Found
# here so that its imported target is visible to every folder that links it.
find_package(spdlog REQUIRED)

execute_process(COMMAND git -C ${CMAKE_SOURCE_DIR} rev-parse --short=12 HEAD
  OUTPUT_VARIABLE AHEAD_GIT_COMMIT OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT AHEAD_GIT_COMMIT)
  set(AHEAD_GIT_COMMIT unknown)
endif()

enable_testing()

# Dependency direction (DESIGN.md section 4):
#   tools -> firmware_like -> {planning, perception} -> rt; hal, sim_hal implement hal.
add_subdirectory(rt)
add_subdirectory(hal)
add_subdirectory(sim_hal)
add_subdirectory(perception)
add_subdirectory(planning)
add_subdirectory(firmware_like)
add_subdirectory(tools)
add_subdirectory(tests)
add_subdirectory(fuzz)
