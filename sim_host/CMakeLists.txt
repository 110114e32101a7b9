# The simulated mini-UAV: rigid-body plant, RK4, reproducible disturbance.
add_library(fsmc_plant STATIC
    src/plant.cpp
    src/noise.cpp)
target_include_directories(fsmc_plant PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(fsmc_plant PUBLIC Eigen3::Eigen)
# The noise must be bit-identical on every compiler and CPU: no FMA contraction, no fast-math.
target_compile_options(fsmc_plant PRIVATE -Wall -Wextra -Wconversion -Wshadow -Werror -ffp-contract=off)

# Software-in-the-loop: the firmware loop against the plant, over the host HAL.
add_library(fsmc_sil STATIC
    src/sil_config.cpp
    src/config_json.cpp
    src/run_outputs.cpp
    src/run_record.cpp
    src/bus_runner.cpp
    src/sil_runner.cpp
    src/metrics.cpp
    src/sha256.cpp
    src/vehicle_node.cpp
    src/frame_decoder.cpp
    src/candump_log.cpp
    src/rt_pacer.cpp
    src/cli_common.cpp
    src/batch.cpp
    src/fault_injection.cpp
    src/number_parse.cpp)
# fsmc-send's setpoint schedule parser (fuzzed by tests/fuzz/fuzz_schedule).
target_sources(fsmc_sil PRIVATE src/schedule.cpp)
target_include_directories(fsmc_sil PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
find_package(OpenSSL REQUIRED)  # SHA-256 of the command stream
target_link_libraries(fsmc_sil PUBLIC fsmc_plant fsmc_firmware fsmc_hal_host nlohmann_json::nlohmann_json
                      PRIVATE OpenSSL::Crypto)
target_compile_options(fsmc_sil PRIVATE -Wall -Wextra -Wshadow -Werror)

target_link_libraries(fsmc_sil PUBLIC fsmc_hal_linux CLI11::CLI11)

# The programs: the single-process simulator and the CAN nodes and tools.
foreach(tool fsmc-sil fsmc-fc fsmc-plant fsmc-send fsmc-log fsmc-pil fsmc-batch)
  string(REPLACE "-" "_" src ${tool})
  add_executable(${tool} app/${src}_main.cpp)
  target_link_libraries(${tool} PRIVATE fsmc_sil CLI11::CLI11)
  target_compile_options(${tool} PRIVATE -Wall -Wextra -Werror)
endforeach()

# Processor-in-the-loop parts (QEMU child process, console markers, SLCAN link set-up): fsmc-pil.
add_subdirectory(pil)
target_link_libraries(fsmc-pil PRIVATE fsmc_pil)
