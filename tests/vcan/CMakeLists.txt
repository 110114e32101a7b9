# SocketCAN integration tests (label "vcan"). Each case is a POSIX sh script under cases/, run by
# run_case.sh: on the host if it has vcan0, else in a QEMU VM with its own kernel (tools/vcan-vm,
# about 3-4 s per case without KVM). `ctest -L vcan` runs only these; `-LE vcan` skips them.

# fsmc_add_vcan_case(name script [FILES path...]): CTest test vcan.<name> running the case script
# (relative to this directory) with the project's executables from ${CMAKE_BINARY_DIR}/bin on PATH.
# FILES: more files or directories (relative to the source root, or absolute) that the case needs
# inside the VM besides tests/vcan, e.g. test data.
function(fsmc_add_vcan_case name script)
  cmake_parse_arguments(ARG "" "" "FILES" ${ARGN})
  add_test(NAME vcan.${name}
           COMMAND bash ${CMAKE_CURRENT_FUNCTION_LIST_DIR}/run_case.sh
                   ${CMAKE_CURRENT_FUNCTION_LIST_DIR}/${script} ${CMAKE_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR})
  # RUN_SERIAL: a VM wants both cores (TCG runs a thread per virtual CPU).
  set_tests_properties(vcan.${name} PROPERTIES LABELS vcan TIMEOUT 600 RUN_SERIAL TRUE)
  if(ARG_FILES)
    list(JOIN ARG_FILES ":" files)
    set_tests_properties(vcan.${name} PROPERTIES ENVIRONMENT "FSMC_VCAN_FILES=${files}")
  endif()
endfunction()

fsmc_add_vcan_case(smoke cases/smoke.sh)
fsmc_add_vcan_case(socketcan_unit cases/socketcan_unit.sh)
fsmc_add_vcan_case(lockstep_determinism cases/lockstep_determinism.sh)
fsmc_add_vcan_case(cansend_target cases/cansend_target.sh)
fsmc_add_vcan_case(candump_canplayer cases/candump_canplayer.sh)
fsmc_add_vcan_case(realtime cases/realtime.sh)
# It measures real-time deadlines: tools/test runs it last, with nothing beside it (label alone).
set_tests_properties(vcan.realtime PROPERTIES LABELS "vcan;alone")
fsmc_add_vcan_case(dronecan cases/dronecan.sh)
fsmc_add_vcan_case(dronecan_allocation cases/dronecan_allocation.sh)
fsmc_add_vcan_case(dronecan_shared cases/dronecan_shared.sh)
# Raw sensor messages (sensors imu) on both protocols: two nodes, and cansend of the encoders'
# frames (tests/test_board_raw_frames.cpp checks the script's vectors).
fsmc_add_vcan_case(imu cases/imu.sh)

# "Nothing lost": fsmc-log under a 10 s full-rate burst (9,000 frames/s) with sequence counters,
# and SIGTERM/SIGINT mid-burst. vcan_burst is the paced sender and the log checker.
add_executable(vcan_burst vcan_burst.cpp)
target_link_libraries(vcan_burst PRIVATE fsmc_sim_formats fsmc_hal_linux)
target_compile_options(vcan_burst PRIVATE -Wall -Wextra -Werror)
fsmc_add_vcan_case(log_burst cases/log_burst.sh)
