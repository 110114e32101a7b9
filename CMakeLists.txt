cmake_minimum_required(VERSION 3.25)
project(fsmc VERSION 0.1.0 DESCRIPTION "Fuzzy sliding-mode attitude controller for a mini-UAV" LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)            # -std=c++20, so GCC does not contract a*b+c into FMA
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(FSMC_BUILD_HOST "Build the host side: SIL simulator, tools, tests, benchmarks" ON)
option(FSMC_BUILD_BENCHMARKS "Build the Google Benchmark suite (bench_fsmc; host only)" ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# ccache (Debian's, tools/setup) in front of every compiler when it is installed: a tree built
# before (another clone, the same sources) recompiles from the cache. FSMC_CCACHE=OFF, or a
# launcher of your own (-DCMAKE_CXX_COMPILER_LAUNCHER=...), builds without it; ccache's own settings
# (CCACHE_DIR, CCACHE_BASEDIR, CCACHE_DISABLE=1) apply as usual.
option(FSMC_CCACHE "Compile through ccache when it is installed" ON)
if(FSMC_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  find_program(FSMC_CCACHE_PROGRAM ccache)
  if(FSMC_CCACHE_PROGRAM)
    set(CMAKE_CXX_COMPILER_LAUNCHER ${FSMC_CCACHE_PROGRAM})
    set(CMAKE_C_COMPILER_LAUNCHER ${FSMC_CCACHE_PROGRAM})
  endif()
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

# Flags every firmware translation unit is held to (the board build uses the same list).
set(FSMC_FIRMWARE_WARNINGS
    -Wall -Wextra -Wpedantic -Wconversion -Wsign-conversion -Wdouble-promotion -Wshadow
    -Wcast-align -Wnull-dereference -Werror)
set(FSMC_FIRMWARE_FLAGS -fno-exceptions -fno-rtti)
# hal/host and hal/linux are held to the same rules, except in a tree built with UBSan's vptr check
# (host-asan): that check reads the typeinfo of every polymorphic class a caller uses, so the
# backends' classes keep RTTI there; the host and board trees still compile them -fno-rtti.
set(FSMC_HAL_FLAGS ${FSMC_FIRMWARE_FLAGS})
if(CMAKE_CXX_FLAGS MATCHES "-fsanitize=[^ ]*(undefined|vptr)" AND NOT CMAKE_CXX_FLAGS MATCHES "-fno-sanitize=[^ ]*vptr")
  set(FSMC_HAL_FLAGS -fno-exceptions)
endif()

add_subdirectory(firmware)
add_subdirectory(hal)

if(FSMC_BUILD_HOST)
  find_package(CLI11 2.1 REQUIRED)
  find_package(nlohmann_json 3.10 REQUIRED)
  find_package(GTest REQUIRED)
  if(FSMC_BUILD_BENCHMARKS)
    find_package(benchmark REQUIRED)
  endif()
  enable_testing()
  add_subdirectory(sim_host)
  add_subdirectory(tests)
endif()
