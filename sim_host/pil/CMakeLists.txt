# Processor-in-the-loop: a child process and a private temporary folder, QEMU's command line, the
# firmware's console markers, the SLCAN link's set-up and tear-down, and the run itself (runPil).
add_library(fsmc_pil STATIC
    src/error.cpp
    src/process.cpp
    src/qemu.cpp
    src/console.cpp
    src/slcan_link.cpp
    src/pil_run.cpp)
target_include_directories(fsmc_pil PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# The command-line layer for gStopRequested, the formats for the number parser and the run's files,
# the core for the vehicle and the lock-step routine.
target_link_libraries(fsmc_pil PUBLIC fsmc_hal_linux fsmc_sim_formats PRIVATE fsmc_sim_cli)
target_compile_options(fsmc_pil PRIVATE ${FSMC_HOST_WARNINGS})
