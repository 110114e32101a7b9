# The host side, in libraries by role. Each depends only on the ones above it:
#
#   fsmc_sim_plant    core/    the simulated mini-UAV's physics: rigid-body plant (RK4), the
#                              reproducible disturbance                              (Eigen)
#   fsmc_sim_core     core/    the simulation: configuration and its field table, the protocol
#                              profiles, the vehicle node, fault injection, the lock-step
#                              routine, the in-process runners, metrics, the Monte Carlo batch
#                                                                          (+ firmware, host HAL)
#   fsmc_sim_formats  formats/ file and text formats: config.json (and its layers), trajectory.csv/
#                              summary.json, candump logs, the frame decoders and fsmc-log's
#                              decoder per protocol, setpoint schedules, the number
#                              parser, the command-stream digest, fsmc-batch's files and the merge
#                              of its slices                               (+ nlohmann_json, OpenSSL)
#   fsmc_sim_cli      cli/     the command-line layer: the one error line, option checks, the
#                              progress line, stop signals, a node's SocketCAN interface, --bus
#                              runs                                        (+ CLI11, Linux HAL)
#   fsmc_sim_board    board/   register-level models of the board's peripherals for the host: the
#                              bxCAN model behind the drivers' CanRegs (RM0090 §32)
#                                                  (host HAL, hal/stm32f4's registers)
#   fsmc_pil          pil/     processor-in-the-loop: child process, QEMU, console, SLCAN link
#   fsmc_sim_tune     tune/    fsmc-tune's optimiser over the batch        (+ NLopt, Boost.Random's Sobol points)
#   app/                       the eight programs, thin mains over the above
#
# No library above the command-line layer links CLI11, OpenSSL's SSL parts or the Linux HAL.

set(FSMC_HOST_WARNINGS -Wall -Wextra -Wshadow -Werror)

add_library(fsmc_sim_plant STATIC core/src/plant.cpp core/src/noise.cpp)
target_include_directories(fsmc_sim_plant PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/core/include)
target_link_libraries(fsmc_sim_plant PUBLIC Eigen3::Eigen)
# The noise must be bit-identical on every compiler and CPU: no FMA contraction, no fast-math.
target_compile_options(fsmc_sim_plant PRIVATE ${FSMC_HOST_WARNINGS} -Wconversion -ffp-contract=off)

add_library(fsmc_sim_core STATIC
    core/src/sil_config.cpp
    core/src/fault_injection.cpp
    core/src/vehicle_node.cpp
    core/src/motor_model.cpp
    core/src/sensor_models.cpp
    core/src/bus_load.cpp
    core/src/dronecan_load.cpp
    core/src/fsmc_profile.cpp
    core/src/dronecan_profile.cpp
    core/src/sil_runner.cpp
    core/src/metrics.cpp
    core/src/batch.cpp)
target_include_directories(fsmc_sim_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/core/include)
target_link_libraries(fsmc_sim_core PUBLIC fsmc_sim_plant fsmc_firmware fsmc_hal_host)
target_compile_options(fsmc_sim_core PRIVATE ${FSMC_HOST_WARNINGS})

find_package(OpenSSL REQUIRED)  # SHA-256 of the command stream (libcrypto's EVP)
add_library(fsmc_sim_formats STATIC
    formats/src/number_parse.cpp
    formats/src/config_json.cpp
    formats/src/run_outputs.cpp
    formats/src/run_record.cpp
    formats/src/sha256.cpp
    formats/src/candump_log.cpp
    formats/src/frame_decoder.cpp
    formats/src/dronecan_decoder.cpp
    formats/src/log_decoders.cpp
    formats/src/schedule.cpp
    formats/src/batch_outputs.cpp
    formats/src/node_table_file.cpp)
target_include_directories(fsmc_sim_formats PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/formats/include)
target_link_libraries(fsmc_sim_formats PUBLIC fsmc_sim_core nlohmann_json::nlohmann_json PRIVATE OpenSSL::Crypto)
target_compile_options(fsmc_sim_formats PRIVATE ${FSMC_HOST_WARNINGS})

add_library(fsmc_sim_cli STATIC cli/src/cli_common.cpp cli/src/bus_runner.cpp cli/src/dronecan_tool.cpp
    cli/src/send_tools.cpp cli/src/node_link.cpp)
target_include_directories(fsmc_sim_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/cli/include)
target_link_libraries(fsmc_sim_cli PUBLIC fsmc_sim_formats fsmc_hal_linux CLI11::CLI11)
target_compile_options(fsmc_sim_cli PRIVATE ${FSMC_HOST_WARNINGS})
# Issue 25 (h-mhost): a ground station's UDP link on the command line (--mavlink), --speed's pacing.
target_sources(fsmc_sim_cli PRIVATE cli/src/mavlink_link.cpp)

# The board's peripherals as register-level models (the bxCAN model the board's CAN driver runs
# against on the host): hal/stm32f4's register structs, the host HAL's virtual bus.
add_library(fsmc_sim_board STATIC board/src/bxcan_model.cpp)
target_include_directories(fsmc_sim_board PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/board/include
                           ${PROJECT_SOURCE_DIR}/hal/stm32f4/include ${PROJECT_SOURCE_DIR}/hal/stm32f2/include)
target_link_libraries(fsmc_sim_board PUBLIC fsmc_hal fsmc_hal_host)
target_compile_options(fsmc_sim_board PRIVATE ${FSMC_HOST_WARNINGS})

# The bxCAN images' composition on the host (board_run.hpp): the board's link and protocol
# headers, the bxCAN driver's own sources and the node, compiled once per image with the image's
# defines and the host board (host_board.hpp) as its board, flown against the model.
file(GLOB FSMC_STM32F4_DRIVER_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/hal/stm32f4/src/*.cpp)
add_library(fsmc_sim_board_run STATIC board/src/board_run.cpp ${FSMC_STM32F4_DRIVER_SOURCES})
# The STM32F405's four, the STM32F205's two Q16 compositions (the same sources, its clock plan:
# FSMC_HOST_BOARD_STM32F205), and the STM32F405's DroneCAN Q16 image on raw samples
# (fsmc-fw-bxcan-dronecan-q16-imu: FSMC_FW_SENSORS_IMU, its estimator in the node).
set(fn_fsmc_float runBoardFsmcFloat)
set(fn_fsmc_q16 runBoardFsmcQ16)
set(fn_dronecan_float runBoardDronecanFloat)
set(fn_dronecan_q16 runBoardDronecanQ16)
set(fn_f205_fsmc_q16 runBoardFsmcQ16F205)
set(fn_f205_dronecan_q16 runBoardDronecanQ16F205)
set(fn_dronecan_q16_imu runBoardDronecanQ16Imu)
foreach(image fsmc-float fsmc-q16 dronecan-float dronecan-q16 f205-fsmc-q16 f205-dronecan-q16 dronecan-q16-imu)
  set(f205 0)
  string(REGEX REPLACE "^f205-" "" name ${image})
  if(NOT name STREQUAL image)
    set(f205 1)
  endif()
  set(sensors_imu 0)
  if(name MATCHES "-imu$")
    set(sensors_imu 1)
    string(REGEX REPLACE "-imu$" "" name ${name})
  endif()
  string(REGEX MATCH "^[a-z]+" protocol ${name})
  string(REGEX REPLACE "^[a-z]+-" "" numeric ${name})
  string(REPLACE "-" "_" tag ${image})
  add_library(fsmc_board_composition_${tag} OBJECT board/src/board_composition.cpp)
  target_link_libraries(fsmc_board_composition_${tag} PRIVATE fsmc_sim_board fsmc_sim_core)
  target_include_directories(fsmc_board_composition_${tag} PRIVATE ${PROJECT_SOURCE_DIR}/firmware/board)
  target_compile_definitions(fsmc_board_composition_${tag} PRIVATE EIGEN_NO_MALLOC FSMC_SEMIHOSTING=0 FSMC_BOARD_UID=0
      FSMC_HOST_BOARD_STM32F205=${f205}
      FSMC_FW_Q16=$<STREQUAL:${numeric},q16> FSMC_FW_SENSORS_IMU=${sensors_imu} FSMC_BOARD_RUN_FN=${fn_${tag}}
      FSMC_BOARD_PROTOCOL="${PROJECT_SOURCE_DIR}/firmware/board/protocols/${protocol}.hpp"
      FSMC_BOARD_LINK="${PROJECT_SOURCE_DIR}/firmware/board/links/bxcan.hpp"
      FSMC_BOARD_TRAITS="${CMAKE_CURRENT_SOURCE_DIR}/board/include/fsmc/sim/host_board.hpp")
  target_compile_options(fsmc_board_composition_${tag} PRIVATE ${FSMC_HOST_WARNINGS})
  target_sources(fsmc_sim_board_run PRIVATE $<TARGET_OBJECTS:fsmc_board_composition_${tag}>)
endforeach()
target_link_libraries(fsmc_sim_board_run PUBLIC fsmc_sim_board fsmc_sim_core)
target_compile_options(fsmc_sim_board_run PRIVATE ${FSMC_HOST_WARNINGS})

# Processor-in-the-loop parts (QEMU child process, console markers, SLCAN link set-up): fsmc-pil.
add_subdirectory(pil)

# fsmc-tune's optimiser over the batch (NLopt, Debian's libnlopt-cxx-dev).
# The multi-start's Sobol points: Boost.Random (header-only, Debian's libboost-dev).
find_package(NLopt CONFIG REQUIRED)
find_package(Boost 1.71 REQUIRED)
add_library(fsmc_sim_tune STATIC tune/src/tune.cpp)
target_include_directories(fsmc_sim_tune PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/tune/include)
target_link_libraries(fsmc_sim_tune PUBLIC fsmc_sim_core PRIVATE ${NLOPT_LIBRARIES} Boost::headers)
target_compile_options(fsmc_sim_tune PRIVATE ${FSMC_HOST_WARNINGS})

# The programs: the single-process simulator and the CAN nodes and tools.
set(FSMC_PROGRAMS fsmc-sil fsmc-fc fsmc-plant fsmc-send fsmc-log fsmc-pil fsmc-batch fsmc-tune)
foreach(tool ${FSMC_PROGRAMS})
  string(REPLACE "-" "_" src ${tool})
  add_executable(${tool} app/${src}_main.cpp)
  target_link_libraries(${tool} PRIVATE fsmc_sim_cli)
  target_compile_options(${tool} PRIVATE -Wall -Wextra -Werror)
endforeach()
target_link_libraries(fsmc-pil PRIVATE fsmc_pil)
target_link_libraries(fsmc-tune PRIVATE fsmc_sim_tune)
# `cmake --build --preset host --target fsmc-programs` builds the eight programs and nothing else.
add_custom_target(fsmc-programs DEPENDS ${FSMC_PROGRAMS})

