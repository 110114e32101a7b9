include(GoogleTest)

# fsmc_add_test(name source... LIBS lib...): one GoogleTest executable, its tests registered with CTest.
function(fsmc_add_test name)
  cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
  add_executable(${name} ${ARG_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  # A Release tree (build/host) compiles the suites at -O1, not -O3: a third less compile time for
  # them (most of a build from a fresh clone), and the same results, since nothing here allows the
  # compiler to reorder floating point (the host-asan tree, -O1 too, passes the same exact-value
  # and hash tests). The programs, libraries and benchmarks stay at -O3.
  target_compile_options(${name} PRIVATE -Wall -Wextra -Werror $<$<CONFIG:Release>:-O1>)
  target_compile_definitions(${name} PRIVATE FSMC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
  set_property(GLOBAL APPEND PROPERTY FSMC_QUICK_TARGETS ${name})
endfunction()

fsmc_add_test(test_plant test_plant.cpp LIBS fsmc_sim_plant)
fsmc_add_test(test_noise test_noise.cpp LIBS fsmc_sim_plant)
fsmc_add_test(test_fuzzy test_fuzzy.cpp LIBS fsmc_firmware)
fsmc_add_test(test_mixer test_mixer.cpp LIBS fsmc_firmware)
fsmc_add_test(test_estimator test_estimator.cpp LIBS fsmc_firmware)
# The estimator's unchecked Q2.30 products report a result that did not fit (uncheckedViolated()).
target_compile_definitions(test_estimator PRIVATE FSMC_FIXED_VERIFY_UNCHECKED)
fsmc_add_test(test_motor_model test_motor_model.cpp LIBS fsmc_sim_core)
fsmc_add_test(test_sensor_models test_sensor_models.cpp LIBS fsmc_sim_core)
fsmc_add_test(test_control_law test_control_law.cpp LIBS fsmc_firmware fsmc_sim_plant)
fsmc_add_test(test_can_frame test_can_frame.cpp LIBS fsmc_firmware fsmc_hal_host)
fsmc_add_test(test_attitude_loop test_attitude_loop.cpp LIBS fsmc_firmware fsmc_hal_host)
fsmc_add_test(test_sil test_sil.cpp LIBS fsmc_sim_formats)
fsmc_add_test(test_sil_imu test_sil_imu.cpp LIBS fsmc_sim_formats)
fsmc_add_test(test_cascaded_pid test_cascaded_pid.cpp LIBS fsmc_sim_core)
fsmc_add_test(test_config test_config.cpp LIBS fsmc_sim_formats)
fsmc_add_test(test_profiles test_profiles.cpp LIBS fsmc_sim_formats)
fsmc_add_test(test_scenarios test_scenarios.cpp LIBS fsmc_sim_formats)

# Benchmarks (not tests: run them with tools/bench; FSMC_BUILD_BENCHMARKS=OFF leaves them out).
if(FSMC_BUILD_BENCHMARKS)
  add_executable(bench_fsmc bench/bench_fsmc.cpp)
  target_link_libraries(bench_fsmc PRIVATE fsmc_sim_core benchmark::benchmark)
endif()

# Command-line behaviour of fsmc-sil on bad and good input.
add_test(NAME cli.fsmc_sil_errors COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/cli_errors.sh $<TARGET_FILE:fsmc-sil>)
# Every program's integer options: unsigned ones refuse negatives and values beyond 64 bits (one
# case per option, the list checked against each --help), decimal only; tools/bench-rt's counts.
add_test(NAME cli.boards COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/boards.sh ${PROJECT_SOURCE_DIR})  # tools/boards, the board list
add_test(NAME cli.integer_options COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/integer_options.sh ${CMAKE_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR})
add_test(NAME tools.plot_paper_report COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/plot_report.sh $<TARGET_FILE:fsmc-sil> ${PROJECT_SOURCE_DIR})
# tools/estimate --quick on the built programs: the estimate's error on known rotations, the report
# carrying the runs' numbers, sensors imu where the build flies it, its bad command lines.
add_test(NAME tools.estimate COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/estimate.sh ${CMAKE_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR})

# Q-format: the type's own suite, also built with UBSan (no overflow may wrap or be undefined).
# Label ubsan: a sanitizer run of a suite the quick tier already runs (test_fixed); the full tier's.
# A tree whose flags already have UBSan (host-asan) builds test_fixed itself with it: no second copy.
fsmc_add_test(test_fixed test_fixed.cpp LIBS fsmc_firmware)
if(NOT CMAKE_CXX_FLAGS MATCHES "-fsanitize=[^ ]*undefined")
  add_executable(test_fixed_ubsan test_fixed.cpp)
  target_link_libraries(test_fixed_ubsan PRIVATE fsmc_firmware GTest::gtest GTest::gtest_main)
  target_compile_options(test_fixed_ubsan PRIVATE -fsanitize=undefined -fno-sanitize-recover=all -Wall -Wextra -Werror)
  target_link_options(test_fixed_ubsan PRIVATE -fsanitize=undefined)
  add_test(NAME ubsan.test_fixed COMMAND test_fixed_ubsan)
  set_tests_properties(ubsan.test_fixed PROPERTIES LABELS ubsan)
endif()
# The unchecked Q16 operations verify themselves here (FSMC_FIXED_VERIFY_UNCHECKED): the law over
# any input, the fuzzy fast path and the shared trigonometry bit for bit.
fsmc_add_test(test_unchecked test_unchecked.cpp LIBS fsmc_firmware)
target_compile_definitions(test_unchecked PRIVATE FSMC_FIXED_VERIFY_UNCHECKED)

# No floating-point operation anywhere in the Q16 path (built for a Cortex-M0 without FPU).
find_program(FSMC_ARM_CXX arm-none-eabi-g++)
find_program(FSMC_ARM_NM arm-none-eabi-nm)
# Label arm: compiled with the ARM toolchain, not host code (the quick tier and the sanitizer pass leave it out).
add_test(NAME q16.no_float_in_q16_path
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/nofloat/check_no_float.sh
                 "${FSMC_ARM_CXX}" "${FSMC_ARM_NM}" ${PROJECT_SOURCE_DIR} ${EIGEN3_INCLUDE_DIR})
set_tests_properties(q16.no_float_in_q16_path PROPERTIES LABELS arm)
fsmc_add_test(test_q16 test_q16.cpp LIBS fsmc_sim_formats)

# The CAN protocol: end-to-end protection, the frame codecs, the DBC, the candump log format.
fsmc_add_test(test_e2e test_e2e.cpp LIBS fsmc_firmware)
fsmc_add_test(test_protocol test_protocol.cpp LIBS fsmc_firmware)
# DroneCAN (UAVCAN v0): the CAN transport layer against an independent implementation's vectors.
fsmc_add_test(test_dronecan_transport test_dronecan_transport.cpp LIBS fsmc_firmware)
fsmc_add_test(test_dronecan_decoder test_dronecan_decoder.cpp LIBS fsmc_sim_formats)
fsmc_add_test(test_dronecan_dsdl test_dronecan_dsdl.cpp LIBS fsmc_firmware)
fsmc_add_test(test_dbc test_dbc.cpp LIBS fsmc_sim_formats)
fsmc_add_test(test_candump_log test_candump_log.cpp LIBS fsmc_sim_formats)
# The host's node ID allocation table file.
fsmc_add_test(test_node_table_file test_node_table_file.cpp LIBS fsmc_sim_formats)
add_test(NAME cli.python_can_reads_sample_log
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/python_can_reads_log.sh --sample)

# DroneCAN DSDL (dsdl/): the data type signatures tools/dsdl_signature.py computes by the
# specification's rules must equal the table (the standard types' from an independent
# implementation, and fsmc.AttitudeTarget's). Debian's Python 3 (FSMC_PYTHON, standard library
# only), like the other Python checks.
set(FSMC_DSDL_TOOL ${FSMC_PYTHON} ${PROJECT_SOURCE_DIR}/tools/dsdl_signature.py --root ${PROJECT_SOURCE_DIR}/dsdl)
add_test(NAME dsdl.self_test COMMAND ${FSMC_DSDL_TOOL} --self-test)
add_test(NAME dsdl.signatures COMMAND ${FSMC_DSDL_TOOL} --check ${CMAKE_CURRENT_SOURCE_DIR}/dsdl/signatures.txt)
add_test(NAME dsdl.tool_errors COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/dsdl/tool_errors.sh ${PROJECT_SOURCE_DIR})
# No default data type ID of dsdl/ taken by a public definition (dsdl/public_ids.txt), and cases
# that show the check fails where a DroneCAN stack would refuse the namespaces.
add_test(NAME dsdl.ids COMMAND ${FSMC_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/dsdl/test_dsdl_ids.py)

# The code generator (tools/dsdl_codegen.py, which writes fsmc/dronecan/types.hpp) on the hand-made
# types of tests/dsdl/codegen/, every DSDL rule once: the header it writes compiled under the
# firmware rules (fsmc_dsdl_demo_check), its codecs against hand-worked vectors (test_dsdl_codegen),
# and the generator's own unittest (dsdl.codegen: errors, determinism, names, layout decisions).
set(FSMC_DSDL_DEMO_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/dsdl/codegen)
set(FSMC_DSDL_DEMO_HPP ${CMAKE_CURRENT_BINARY_DIR}/generated/dsdl_demo_types.hpp)
file(GLOB FSMC_DSDL_DEMO_FILES CONFIGURE_DEPENDS ${FSMC_DSDL_DEMO_ROOT}/demo/*.uavcan)
add_custom_command(
  OUTPUT ${FSMC_DSDL_DEMO_HPP}
  COMMAND ${FSMC_PYTHON} ${PROJECT_SOURCE_DIR}/tools/dsdl_codegen.py --root ${FSMC_DSDL_DEMO_ROOT}
          --list ${FSMC_DSDL_DEMO_ROOT}/types.txt --out ${FSMC_DSDL_DEMO_HPP}
  DEPENDS ${PROJECT_SOURCE_DIR}/tools/dsdl_codegen.py ${PROJECT_SOURCE_DIR}/tools/dsdl_signature.py
          ${FSMC_DSDL_DEMO_ROOT}/types.txt ${FSMC_DSDL_DEMO_FILES}
  COMMENT "Generating dsdl_demo_types.hpp from tests/dsdl/codegen/"
  VERBATIM)
add_custom_target(fsmc_dsdl_demo_types DEPENDS ${FSMC_DSDL_DEMO_HPP})
add_library(fsmc_dsdl_demo_check STATIC dsdl/demo_firmware_check.cpp)
add_dependencies(fsmc_dsdl_demo_check fsmc_dsdl_demo_types)
target_include_directories(fsmc_dsdl_demo_check PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(fsmc_dsdl_demo_check PUBLIC fsmc_firmware)
target_compile_options(fsmc_dsdl_demo_check PRIVATE ${FSMC_FIRMWARE_WARNINGS} ${FSMC_FIRMWARE_FLAGS})
fsmc_add_test(test_dsdl_codegen test_dsdl_codegen.cpp LIBS fsmc_dsdl_demo_check)
add_test(NAME dsdl.codegen COMMAND ${FSMC_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/dsdl/test_dsdl_codegen.py)

# SocketCAN on vcan0: built on every host build, run in the VM (see tests/vcan/).
add_executable(test_socketcan vcan/test_socketcan.cpp)
target_link_libraries(test_socketcan PRIVATE fsmc_hal_linux GTest::gtest GTest::gtest_main)
target_compile_options(test_socketcan PRIVATE -Wall -Wextra -Werror)

# AddressSanitizer owns malloc/new: the two tests that replace them to count allocations build
# without the hooks under a sanitizer (their counting tests skip).
if(CMAKE_CXX_FLAGS MATCHES "-fsanitize=[^ ]*address")
  target_compile_definitions(test_attitude_loop PRIVATE FSMC_NO_ALLOC_HOOKS)
  target_compile_definitions(test_socketcan PRIVATE FSMC_NO_ALLOC_HOOKS)
endif()
add_test(NAME cli.can_tools COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/can_tools.sh ${CMAKE_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR})
fsmc_add_test(test_nodes test_nodes.cpp LIBS fsmc_sim_core)

# SocketCAN integration over vcan0 (label vcan): on the host when it has vcan, else in a QEMU VM.
add_subdirectory(vcan)

# Processor-in-the-loop: each board's images (build/<preset>/bin; tools/boards lists the board
# presets of CMakePresets.json) in QEMU against the simulated vehicle: the Q16 hash, the float
# moments, the instructions, the DroneCAN Q16 hash where the board builds that image, and the
# -imu images' (raw samples, the FC's estimator: q16_imu, dronecan_q16_imu, float_imu). The
# STM32F405's cases (stm32f4, the reference board) are pil.<case>, another board's
# pil.<preset>_<case> (the STM32F205's: pil.stm32f2_q16 ...).
execute_process(COMMAND ${FSMC_PYTHON} ${PROJECT_SOURCE_DIR}/tools/boards OUTPUT_VARIABLE _boards
                RESULT_VARIABLE _rc ERROR_VARIABLE _err)
if(NOT _rc EQUAL 0)
  message(FATAL_ERROR "tools/boards: ${_err}")
endif()
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/CMakePresets.json)
string(REPLACE ";" "," _boards "${_boards}")  # the variants: a,b (one line, one list element)
string(REPLACE "\n" ";" _boards "${_boards}")
foreach(_line IN LISTS _boards)
  if(_line STREQUAL "")
    continue()
  endif()
  string(REPLACE " " ";" _fields "${_line}")  # PRESET BOARD CPU VARIANTS
  list(GET _fields 0 _preset)
  list(GET _fields 3 _variants)
  string(REPLACE "," ";" _variants "${_variants}")
  set(_cases q16 float instructions)
  if("dronecan-q16" IN_LIST _variants)
    list(APPEND _cases dronecan_q16)
  endif()
  # The images on raw samples (-imu, the FC's estimator): the Q16 hashes, the float moments.
  foreach(_imu q16 dronecan-q16 float)
    if("${_imu}-imu" IN_LIST _variants)
      string(REPLACE "-" "_" _case "${_imu}_imu")
      list(APPEND _cases ${_case})
    endif()
  endforeach()
  set(_prefix pil.${_preset}_)
  if(_preset STREQUAL "stm32f4")
    set(_prefix pil.)
    # The reference board's Q16 image with its MAVLink telemetry line (USART2) to a ground station.
    list(APPEND _cases mavlink)
  endif()
  foreach(pil ${_cases})
    add_test(NAME ${_prefix}${pil} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/pil/pil_case.sh ${pil}
             ${CMAKE_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR}/build/${_preset}/bin ${PROJECT_SOURCE_DIR})
    set_tests_properties(${_prefix}${pil} PROPERTIES LABELS pil TIMEOUT 900 COST 100)  # COST: early, beside the fuzzers
  endforeach()
endforeach()
# The image starts the IWDG and reloads it from its superloop (QEMU logs the unmodelled block).
add_test(NAME pil.watchdog_kicks COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/board/watchdog_kicks.sh
         ${PROJECT_SOURCE_DIR}/build/stm32f4/bin)
set_tests_properties(pil.watchdog_kicks PROPERTIES LABELS pil TIMEOUT 60)
# The PIL parts (sim_host/pil): child process, QEMU's argv, console markers, the SLCAN handshake
# against a fake firmware on a socketpair (no QEMU needed).
fsmc_add_test(test_pil_parts test_pil_parts.cpp LIBS fsmc_pil)

# STM32F4 drivers against register fakes: the board's driver sources compiled for the host.
file(GLOB FSMC_STM32F4_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/hal/stm32f4/src/*.cpp)
fsmc_add_test(test_board_drivers stm32f4/test_board_drivers.cpp ${FSMC_STM32F4_SOURCES} LIBS fsmc_hal fsmc_firmware)
target_include_directories(test_board_drivers PRIVATE ${PROJECT_SOURCE_DIR}/hal/stm32f4/include
                           ${PROJECT_SOURCE_DIR}/hal/stm32f2/include)
# The bxCAN driver against register fakes and a small register-level model of its mailboxes.
fsmc_add_test(test_bxcan stm32f4/test_bxcan.cpp ${FSMC_STM32F4_SOURCES} LIBS fsmc_hal fsmc_firmware)
target_include_directories(test_bxcan PRIVATE ${PROJECT_SOURCE_DIR}/hal/stm32f4/include
                           ${PROJECT_SOURCE_DIR}/hal/stm32f2/include)
# The driver sources themselves are held to the firmware warnings here too (the test file is not).
set_source_files_properties(${FSMC_STM32F4_SOURCES} PROPERTIES COMPILE_OPTIONS "${FSMC_FIRMWARE_WARNINGS}")
# The bxCAN register-level model (sim_host/board) by raw register writes against RM0090's numbers, and
# the board's bxCAN driver source run against it across the in-process bus.
fsmc_add_test(test_bxcan_model test_bxcan_model.cpp ${PROJECT_SOURCE_DIR}/hal/stm32f4/src/bxcan.cpp LIBS fsmc_sim_board)
fsmc_add_test(test_board_bxcan test_board_bxcan.cpp LIBS fsmc_sim_board_run fsmc_sim_formats)
# The VM case tests/vcan/cases/imu.sh's cansend vectors against the encoders of both protocols.
fsmc_add_test(test_board_raw_frames test_board_raw_frames.cpp LIBS fsmc_firmware)
add_test(NAME board.no_heap_link COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/board/no_heap_link.sh ${PROJECT_SOURCE_DIR}
         ${CMAKE_COMMAND})
set_tests_properties(board.no_heap_link PROPERTIES LABELS arm)
fsmc_add_test(test_slcan test_slcan.cpp LIBS fsmc_hal_linux)
fsmc_add_test(test_realtime test_realtime.cpp LIBS fsmc_hal_linux)
fsmc_add_test(test_batch test_batch.cpp LIBS fsmc_sim_core)
fsmc_add_test(test_batch_outputs test_batch_outputs.cpp LIBS fsmc_sim_formats)
fsmc_add_test(test_tune test_tune.cpp LIBS fsmc_sim_tune)
fsmc_add_test(test_faults test_faults.cpp LIBS fsmc_sim_formats)
fsmc_add_test(test_schedule test_schedule.cpp LIBS fsmc_sim_formats)

# libFuzzer harnesses for every decoder (built with clang++ by the script), 12 s each.
add_test(NAME fuzz.decoders COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/run_fuzzers.sh ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR} 12)
# COST: CTest starts it first (one core for ~160 s alone), so the other tests fill the other core
# meanwhile. TIMEOUT: in the full gate its clang builds share two cores with the host's tests, the
# sanitizer build and lint; two gates (0255ed7, cbc912c) ran out of 400 s with the harnesses' runs
# taking 107 s of it, the rest their build.
set_tests_properties(fuzz.decoders PROPERTIES TIMEOUT 900 LABELS fuzz COST 1000)
fsmc_add_test(test_failsafes test_failsafes.cpp LIBS fsmc_sim_core fsmc_hal_linux)
# fsmc-log's write errors (disk full via /dev/full): one error line and exit 1, on any host.
add_test(NAME cli.batch_shards COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/batch_shards.sh ${CMAKE_BINARY_DIR}/bin)
# The campaign on a real Slurm cluster (label slurm): tools/slurm-local starts munged, slurmctld and
# slurmd on this machine, the comparison's grid runs as an array job (sbatch --wait), the merged
# slices equal the unsharded run byte for byte. Skips (77) without Slurm (tools/setup --slurm) or root.
add_test(NAME slurm.campaign COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm/campaign.sh ${CMAKE_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR})
set_tests_properties(slurm.campaign PROPERTIES LABELS slurm TIMEOUT 300 SKIP_RETURN_CODE 77)
# The Slurm tools' refusals (no Slurm, not root, bad command lines), which need neither.
add_test(NAME cli.slurm_errors COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/slurm_errors.sh ${CMAKE_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR})
add_test(NAME cli.tune COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/tune.sh ${CMAKE_BINARY_DIR}/bin)
add_test(NAME cli.log_write_errors COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/log_write_errors.sh $<TARGET_FILE:fsmc-log>)
add_test(NAME cli.realtime_options COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/realtime_options.sh ${CMAKE_BINARY_DIR}/bin)
# fsmc-sil's --fault-* options: the same run as the same faults in config.json; bad values rejected.
add_test(NAME cli.fsmc_sil_fault_options COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/fault_options.sh $<TARGET_FILE:fsmc-sil>)

# The flight controller's parameter table, the quaternion input, live retuning.
fsmc_add_test(test_fc_params test_fc_params.cpp LIBS fsmc_sim_core)
fsmc_add_test(test_estimated_attitude test_estimated_attitude.cpp LIBS fsmc_firmware)
# The flight controller as a DroneCAN node on the in-process bus.
fsmc_add_test(test_dronecan_fc_node test_dronecan_fc_node.cpp LIBS fsmc_firmware fsmc_hal_host)
# Issue 25 (h-mparam): the parameter service and the ground view of both FC nodes.
fsmc_add_test(test_param_service test_param_service.cpp LIBS fsmc_firmware fsmc_hal_host)
# Dynamic node ID allocation (client and server) and the anonymous transfers it needs.
fsmc_add_test(test_dronecan_dna test_dronecan_dna.cpp LIBS fsmc_firmware fsmc_hal_host)
# Node monitoring (NodeStatus, GetNodeInfo, required nodes) and the ESC telemetry monitor.
fsmc_add_test(test_node_monitor test_node_monitor.cpp LIBS fsmc_firmware fsmc_hal_host)
# The GlobalTimeSync slave.
fsmc_add_test(test_time_sync test_time_sync.cpp LIBS fsmc_firmware)
fsmc_add_test(test_board_clock test_board_clock.cpp LIBS fsmc_firmware)
# The paper's scenario with the FC and the vehicle as DroneCAN nodes, in one process.
fsmc_add_test(test_dronecan_sil test_dronecan_sil.cpp LIBS fsmc_sim_formats)
add_test(NAME cli.dronecan_tools COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/dronecan_tools.sh ${CMAKE_BINARY_DIR}/bin)
# The protocol profile's defaults and refusals on the command line (fsmc-sil, fsmc-plant, fsmc-fc, fsmc-pil).
add_test(NAME cli.protocol_profile COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/protocol_profile.sh ${CMAKE_BINARY_DIR}/bin)
# fsmc-log --protocol dronecan on a candump file of the vectors: promiscuous reassembly, a row per field, refusals by reason.
add_test(NAME cli.dronecan_log COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/dronecan_log.sh ${CMAKE_BINARY_DIR}/bin)

# MAVLink (h-mcodec): the codec of fsmc/mavlink/ (the checksum, the generated layouts and
# CRC_EXTRAs against MAVLink's figures, example packets, truncation, v1, the parser on corrupted,
# split, truncated, foreign and garbage input), and the generator tools/mavlink_codegen.py
# (mavlink.codegen: its --print against the pinned figures, its rules, its errors).
fsmc_add_test(test_mavlink_codec test_mavlink_codec.cpp LIBS fsmc_firmware)
add_test(NAME mavlink.codegen COMMAND ${FSMC_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/mavlink/test_mavlink_codegen.py)
# ---- issue 25, the host's MAVLink (h-mhost): the UDP link, fsmc-sil/fsmc-fc --mavlink with the
# Python ground station (tests/mavlink/gcs_client.py).
fsmc_add_test(test_udp_link test_udp_link.cpp LIBS fsmc_hal_linux)
fsmc_add_test(test_sil_mavlink test_sil_mavlink.cpp LIBS fsmc_sim_core fsmc_hal_linux)
add_test(NAME cli.mavlink COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/mavlink.sh ${CMAKE_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR})

# The MAVLink ground-station endpoint on both FC nodes, with a loopback link.
fsmc_add_test(test_gcs_endpoint test_gcs_endpoint.cpp LIBS fsmc_firmware fsmc_hal_host)

# `cmake --build --preset host --target fsmc-quick` builds what the quick tier (ctest --preset
# quick, tools/test --quick) runs: every GoogleTest suite above (fsmc_add_test), the programs the
# CLI scripts call, the firmware-rules check; not test_fixed_ubsan, test_socketcan, vcan_burst,
# bench_fsmc. A suite of another kind added without its target here shows as a failed test.
get_property(FSMC_QUICK_TARGETS GLOBAL PROPERTY FSMC_QUICK_TARGETS)
add_custom_target(fsmc-quick DEPENDS ${FSMC_QUICK_TARGETS} fsmc-programs fsmc_firmware_check fsmc_gcs_check)

