# libFuzzer harnesses (Clang only): every decoder under ASan + UBSan, no recovery.
#
# Not added by the main host build (g++); either add_subdirectory(fuzz) from tests/CMakeLists.txt
# in a Clang build tree, or, in any build, let run_fuzzers.sh build them with clang++ directly:
#   bash tests/fuzz/run_fuzzers.sh BUILD_DIR SOURCE_DIR SECONDS_EACH
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(STATUS "fsmc fuzz harnesses: skipped (need Clang, have ${CMAKE_CXX_COMPILER_ID}); tests/fuzz/run_fuzzers.sh builds them with clang++")
  return()
endif()

# The source tree root, from this file's location (works however the directory is added).
get_filename_component(FSMC_FUZZ_ROOT "${CMAKE_CURRENT_SOURCE_DIR}/../.." ABSOLUTE)

set(FSMC_FUZZ_SANITIZERS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all)
set(FSMC_FUZZ_SECONDS 12 CACHE STRING "Seconds each fuzz harness runs in CTest")

# The project sources the harnesses link, compiled instrumented (not the normal libraries, which
# are built without sanitizer coverage).
add_library(fsmc_fuzz_deps STATIC
    ${FSMC_FUZZ_ROOT}/sim_host/formats/src/frame_decoder.cpp
    ${FSMC_FUZZ_ROOT}/sim_host/formats/src/candump_log.cpp
    ${FSMC_FUZZ_ROOT}/sim_host/core/src/sil_config.cpp
    ${FSMC_FUZZ_ROOT}/sim_host/core/src/dronecan_load.cpp
    ${FSMC_FUZZ_ROOT}/sim_host/formats/src/config_json.cpp
    ${FSMC_FUZZ_ROOT}/sim_host/formats/src/schedule.cpp
    ${FSMC_FUZZ_ROOT}/sim_host/formats/src/number_parse.cpp
    ${FSMC_FUZZ_ROOT}/hal/host/src/virtual_can_bus.cpp)
# fsmc/version.hpp (GetNodeInfo's version), generated as firmware/CMakeLists.txt does; the commit
# variables live in firmware/'s scope, so the fuzz build reports commit 0 unless they are visible.
if(NOT DEFINED FSMC_VCS_COMMIT)
  set(FSMC_VCS_COMMIT 00000000)
  set(FSMC_VCS_DIRTY false)
endif()
configure_file(${FSMC_FUZZ_ROOT}/firmware/src/version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/fsmc/version.hpp @ONLY)
target_include_directories(fsmc_fuzz_deps PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/generated
    ${FSMC_FUZZ_ROOT}/firmware/include ${FSMC_FUZZ_ROOT}/hal/include
    ${FSMC_FUZZ_ROOT}/hal/host/include ${FSMC_FUZZ_ROOT}/sim_host/core/include ${FSMC_FUZZ_ROOT}/sim_host/formats/include)
# fsmc/dronecan/types.hpp (the DSDL codecs), generated from dsdl/ as firmware/CMakeLists.txt does.
if(NOT DEFINED FSMC_PYTHON)
  set(FSMC_PYTHON /usr/bin/python3)
endif()
file(GLOB_RECURSE FSMC_FUZZ_DSDL_FILES CONFIGURE_DEPENDS ${FSMC_FUZZ_ROOT}/dsdl/*.uavcan)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/generated/fsmc/dronecan/types.hpp
  COMMAND ${FSMC_PYTHON} ${FSMC_FUZZ_ROOT}/tools/dsdl_codegen.py --root ${FSMC_FUZZ_ROOT}/dsdl
          --list ${FSMC_FUZZ_ROOT}/dsdl/types.txt --out ${CMAKE_CURRENT_BINARY_DIR}/generated/fsmc/dronecan/types.hpp
  DEPENDS ${FSMC_FUZZ_ROOT}/tools/dsdl_codegen.py ${FSMC_FUZZ_ROOT}/tools/dsdl_signature.py
          ${FSMC_FUZZ_ROOT}/dsdl/types.txt ${FSMC_FUZZ_DSDL_FILES}
  VERBATIM)
add_custom_target(fsmc_fuzz_dsdl_types DEPENDS ${CMAKE_CURRENT_BINARY_DIR}/generated/fsmc/dronecan/types.hpp)
add_dependencies(fsmc_fuzz_deps fsmc_fuzz_dsdl_types)
# fsmc/mavlink/messages.hpp (the MAVLink codecs), generated from mavlink/ as firmware/CMakeLists.txt does.
file(GLOB FSMC_FUZZ_MAVLINK_XML CONFIGURE_DEPENDS ${FSMC_FUZZ_ROOT}/mavlink/*.xml)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/generated/fsmc/mavlink/messages.hpp
  COMMAND ${FSMC_PYTHON} ${FSMC_FUZZ_ROOT}/tools/mavlink_codegen.py --xml ${FSMC_FUZZ_ROOT}/mavlink/common.xml
          --out ${CMAKE_CURRENT_BINARY_DIR}/generated/fsmc/mavlink/messages.hpp
  DEPENDS ${FSMC_FUZZ_ROOT}/tools/mavlink_codegen.py ${FSMC_FUZZ_MAVLINK_XML}
  VERBATIM)
add_custom_target(fsmc_fuzz_mavlink_messages DEPENDS ${CMAKE_CURRENT_BINARY_DIR}/generated/fsmc/mavlink/messages.hpp)
add_dependencies(fsmc_fuzz_deps fsmc_fuzz_mavlink_messages)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(nlohmann_json QUIET)
target_link_libraries(fsmc_fuzz_deps PUBLIC Eigen3::Eigen)
if(nlohmann_json_FOUND)
  target_link_libraries(fsmc_fuzz_deps PUBLIC nlohmann_json::nlohmann_json)
endif()
target_compile_features(fsmc_fuzz_deps PUBLIC cxx_std_20)
# -fsanitize=fuzzer-no-link: coverage for the library, libFuzzer's main only in the harnesses.
target_compile_options(fsmc_fuzz_deps PRIVATE -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -g -O1)

foreach(h fuzz_can_frames fuzz_slcan fuzz_candump fuzz_config fuzz_schedule fuzz_dronecan_rx fuzz_dronecan_dsdl fuzz_dronecan_fc fuzz_dronecan_dna fuzz_mavlink_parser)
  add_executable(${h} ${h}.cpp)
  target_link_libraries(${h} PRIVATE fsmc_fuzz_deps)
  target_compile_options(${h} PRIVATE ${FSMC_FUZZ_SANITIZERS} -g -O1)
  target_link_options(${h} PRIVATE ${FSMC_FUZZ_SANITIZERS})
  # Run on a copy of the seed corpus, so the committed corpus is never written.
  add_test(NAME fuzz.${h}
           COMMAND bash -c "rm -rf \"$0.work\" && mkdir -p \"$0.work\" && cp -r \"$1/.\" \"$0.work/\" && \"$0\" -max_total_time=$2 -rss_limit_mb=2048 -timeout=10 -print_final_stats=1 -artifact_prefix=\"$0.\" \"$0.work\""
                   $<TARGET_FILE:${h}> ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${h} ${FSMC_FUZZ_SECONDS})
  set_tests_properties(fuzz.${h} PROPERTIES TIMEOUT 300)
endforeach()
