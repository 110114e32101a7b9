# The control law and the attitude loop: header-only templates on the scalar type.
add_library(fsmc_firmware INTERFACE)
target_include_directories(fsmc_firmware INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(fsmc_firmware INTERFACE fsmc_hal Eigen3::Eigen)
target_compile_features(fsmc_firmware INTERFACE cxx_std_20)

# The version a node reports (fsmc/version.hpp): the project's version and the commit at configure time.
find_package(Git QUIET)
set(FSMC_VCS_COMMIT 00000000)
set(FSMC_VCS_DIRTY false)
if(GIT_FOUND)
  execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse --short=8 HEAD WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                  OUTPUT_VARIABLE _commit OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE _rc ERROR_QUIET)
  if(_rc EQUAL 0 AND _commit MATCHES "^[0-9a-f]+$")
    set(FSMC_VCS_COMMIT ${_commit})
    execute_process(COMMAND ${GIT_EXECUTABLE} status --porcelain --untracked-files=no
                    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} OUTPUT_VARIABLE _status ERROR_QUIET)
    if(NOT _status STREQUAL "")
      set(FSMC_VCS_DIRTY true)
    endif()
  endif()
endif()
configure_file(src/version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/fsmc/version.hpp @ONLY)
configure_file(src/version.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/version.cpp @ONLY)
target_include_directories(fsmc_firmware INTERFACE ${CMAKE_CURRENT_BINARY_DIR}/generated)
# The commit in one translation unit: a new commit (or a tree turning dirty) recompiles it alone.
add_library(fsmc_version STATIC ${CMAKE_CURRENT_BINARY_DIR}/generated/version.cpp)
target_include_directories(fsmc_version PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_compile_options(fsmc_version PRIVATE ${FSMC_FIRMWARE_WARNINGS} ${FSMC_FIRMWARE_FLAGS})
target_link_libraries(fsmc_firmware INTERFACE fsmc_version)

# The DroneCAN data types (fsmc/dronecan/types.hpp): structs and codecs generated at build time
# from the DSDL definitions in dsdl/ for the types dsdl/types.txt names (tools/dsdl_codegen.py,
# Debian's Python 3, standard library only). Every target that links fsmc_firmware (the host
# libraries and tests, the board images) builds it first.
set(FSMC_PYTHON /usr/bin/python3 CACHE FILEPATH "Python 3 for the build's generators (Debian's; standard library only)")
set(FSMC_DSDL_ROOT ${PROJECT_SOURCE_DIR}/dsdl)
set(FSMC_DSDL_TYPES_HPP ${CMAKE_CURRENT_BINARY_DIR}/generated/fsmc/dronecan/types.hpp)
file(GLOB_RECURSE FSMC_DSDL_FILES CONFIGURE_DEPENDS ${FSMC_DSDL_ROOT}/*.uavcan)
add_custom_command(
  OUTPUT ${FSMC_DSDL_TYPES_HPP}
  COMMAND ${FSMC_PYTHON} ${PROJECT_SOURCE_DIR}/tools/dsdl_codegen.py --root ${FSMC_DSDL_ROOT}
          --list ${FSMC_DSDL_ROOT}/types.txt --out ${FSMC_DSDL_TYPES_HPP}
  DEPENDS ${PROJECT_SOURCE_DIR}/tools/dsdl_codegen.py ${PROJECT_SOURCE_DIR}/tools/dsdl_signature.py
          ${FSMC_DSDL_ROOT}/types.txt ${FSMC_DSDL_FILES}
  COMMENT "Generating fsmc/dronecan/types.hpp from dsdl/"
  VERBATIM)
add_custom_target(fsmc_dsdl_types DEPENDS ${FSMC_DSDL_TYPES_HPP})
add_dependencies(fsmc_firmware fsmc_dsdl_types)

# MAVLink (fsmc/mavlink/messages.hpp): the message structs, their codecs, the enums and the
# CRC_EXTRA table, generated at build time from the MAVLink XML definitions in mavlink/
# (tools/mavlink_codegen.py, standard library only). Every target that links fsmc_firmware builds
# it first, as the DSDL types above.
set(FSMC_MAVLINK_XML ${PROJECT_SOURCE_DIR}/mavlink/common.xml)
set(FSMC_MAVLINK_HPP ${CMAKE_CURRENT_BINARY_DIR}/generated/fsmc/mavlink/messages.hpp)
file(GLOB FSMC_MAVLINK_XML_FILES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/mavlink/*.xml)
add_custom_command(
  OUTPUT ${FSMC_MAVLINK_HPP}
  COMMAND ${FSMC_PYTHON} ${PROJECT_SOURCE_DIR}/tools/mavlink_codegen.py --xml ${FSMC_MAVLINK_XML} --out ${FSMC_MAVLINK_HPP}
  DEPENDS ${PROJECT_SOURCE_DIR}/tools/mavlink_codegen.py ${FSMC_MAVLINK_XML_FILES}
  COMMENT "Generating fsmc/mavlink/messages.hpp from mavlink/"
  VERBATIM)
add_custom_target(fsmc_mavlink_messages DEPENDS ${FSMC_MAVLINK_HPP})
add_dependencies(fsmc_firmware fsmc_mavlink_messages)

# Explicit instantiations compiled exactly as on the board: no exceptions, no RTTI, no heap in Eigen,
# every warning an error. A template that breaks a firmware rule fails here, on every host build.
add_library(fsmc_firmware_check STATIC src/instantiate.cpp)
target_link_libraries(fsmc_firmware_check PUBLIC fsmc_firmware)
target_compile_definitions(fsmc_firmware_check PRIVATE EIGEN_NO_MALLOC)
target_compile_options(fsmc_firmware_check PRIVATE ${FSMC_FIRMWARE_WARNINGS} ${FSMC_FIRMWARE_FLAGS})
# The MAVLink codec (fsmc/mavlink/), compiled under the same rules.
target_sources(fsmc_firmware_check PRIVATE src/mavlink_check.cpp)

# The board images: the float loop and the Q16 loop, .elf + .bin + .hex, with a size report. The
# preset chooses the board (FSMC_BOARD): its linker script linker/<board>.ld and its HAL library.
if(CMAKE_SYSTEM_NAME STREQUAL "Generic")
  set(FSMC_BOARD "stm32f405" CACHE STRING "The board the images are for: linker/<FSMC_BOARD>.ld")
  set(FSMC_BOARD_HAL "fsmc_hal_stm32f4" CACHE STRING "The HAL library of the board's drivers")
  set(FSMC_LINKER_SCRIPT ${PROJECT_SOURCE_DIR}/linker/${FSMC_BOARD}.ld)
  if(NOT EXISTS ${FSMC_LINKER_SCRIPT})
    message(FATAL_ERROR "FSMC_BOARD=${FSMC_BOARD}: no linker script ${FSMC_LINKER_SCRIPT}")
  endif()
  option(FSMC_SEMIHOSTING "Print FSMC-READY/FSMC-STATS through semihosting (QEMU, a debugger); OFF for flight" ON)
  # An image variant is [bxcan-][dronecan-]<numeric>[-imu]: fsmc-fw-<numeric> is the fsmc protocol on
  # the SLCAN line (USART1, what QEMU runs), fsmc-fw-dronecan-<numeric> the DroneCAN node on it, and
  # fsmc-fw-bxcan-... the same on the bxCAN controllers (a real bus; flight images, no console).
  # The sensor source is compiled in (board::kFcConfig's `sensors`): an image flies on a ready
  # attitude (ATTITUDE + RATES, ahrs.Solution: `sensors` "state"), or, with -imu, on its own
  # estimate from raw samples (IMU_GYRO + IMU_ACCEL + MAG, ahrs.RawIMU + MagneticFieldStrength2:
  # `sensors` "imu"; FSMC_FW_SENSORS_IMU=1).
  # Each choice is one header: board/protocols/<protocol>.hpp (FSMC_BOARD_PROTOCOL),
  # board/links/<link>.hpp (FSMC_BOARD_LINK), as the board is boards/<board>.hpp: main.cpp names none.
  option(FSMC_BOARD_UID "DroneCAN images: read the STM32's 96-bit UID for GetNodeInfo (a real board; QEMU faults on it)" OFF)
  set(FSMC_BOARD_TRAITS ${CMAKE_CURRENT_SOURCE_DIR}/board/boards/${FSMC_BOARD}.hpp)
  if(NOT EXISTS ${FSMC_BOARD_TRAITS})
    message(FATAL_ERROR "FSMC_BOARD=${FSMC_BOARD}: no ${FSMC_BOARD_TRAITS}")
  endif()
  # The images the preset asks for (CMakePresets.json: the STM32F205 has no SLCAN DroneCAN images).
  set(FSMC_FW_VARIANTS "float;q16;dronecan-float;dronecan-q16" CACHE STRING "Firmware images to build")
  # fsmc_board_header(VARIANT PATTERN DIR MATCHED OTHER OUT): one choice of an image variant as its
  # header, board/DIR/MATCHED.hpp when the variant matches PATTERN, else board/DIR/OTHER.hpp.
  function(fsmc_board_header variant pattern dir matched other out)
    set(name ${other})
    if(variant MATCHES "${pattern}")
      set(name ${matched})
    endif()
    set(${out} ${CMAKE_CURRENT_SOURCE_DIR}/board/${dir}/${name}.hpp PARENT_SCOPE)
  endfunction()
  # The protocol ("dronecan-q16", "bxcan-dronecan-q16": dronecan; otherwise fsmc) and the link
  # ("bxcan-q16": bxcan; otherwise slcan) of an image variant.
  macro(fsmc_board_protocol variant out)
    fsmc_board_header(${variant} "^(bxcan-)?dronecan-" protocols dronecan fsmc ${out})
  endmacro()
  macro(fsmc_board_link variant out)
    fsmc_board_header(${variant} "^bxcan-" links bxcan slcan ${out})
  endmacro()
  foreach(variant ${FSMC_FW_VARIANTS})
    string(REGEX REPLACE "^bxcan-" "" numeric ${variant})
    string(REGEX REPLACE "^dronecan-" "" numeric ${numeric})
    set(sensors_imu 0)
    if(numeric MATCHES "-imu$")
      set(sensors_imu 1)
      string(REGEX REPLACE "-imu$" "" numeric ${numeric})
    endif()
    if(NOT numeric MATCHES "^(float|q16)$")
      message(FATAL_ERROR "FSMC_FW_VARIANTS: '${variant}' is not [bxcan-][dronecan-]float|q16[-imu]")
    endif()
    fsmc_board_protocol(${variant} protocol_header)
    fsmc_board_link(${variant} link_header)
    # The bxCAN images are flight images: no semihosting (a semihosting call without a debugger
    # stops the core), so no FSMC-READY/FSMC-STATS and no node probe.
    set(semihosting $<BOOL:${FSMC_SEMIHOSTING}>)
    if(variant MATCHES "^bxcan-")
      set(semihosting 0)
    endif()
    set(image fsmc-fw-${variant})
    add_executable(${image} board/startup.cpp board/main.cpp)
    set_target_properties(${image} PROPERTIES SUFFIX ".elf")
    target_link_libraries(${image} PRIVATE fsmc_firmware ${FSMC_BOARD_HAL})
    target_compile_definitions(${image} PRIVATE EIGEN_NO_MALLOC FSMC_SEMIHOSTING=${semihosting}
                               FSMC_FW_Q16=$<STREQUAL:${numeric},q16> FSMC_BOARD_PROTOCOL="${protocol_header}"
                               FSMC_BOARD_LINK="${link_header}" FSMC_FW_SENSORS_IMU=${sensors_imu}
                               FSMC_BOARD_UID=$<BOOL:${FSMC_BOARD_UID}> FSMC_BOARD_TRAITS="${FSMC_BOARD_TRAITS}")
    target_compile_options(${image} PRIVATE ${FSMC_FIRMWARE_WARNINGS} ${FSMC_FIRMWARE_FLAGS}
                           -Wno-psabi -fstack-usage -O2)
    target_link_options(${image} PRIVATE -T${FSMC_LINKER_SCRIPT}
                        -Wl,-Map=${CMAKE_BINARY_DIR}/${image}.map -Wl,--print-memory-usage)
    add_custom_command(TARGET ${image} POST_BUILD
      COMMAND ${CMAKE_OBJCOPY} -O binary $<TARGET_FILE:${image}> $<TARGET_FILE_DIR:${image}>/${image}.bin
      COMMAND ${CMAKE_OBJCOPY} -O ihex $<TARGET_FILE:${image}> $<TARGET_FILE_DIR:${image}>/${image}.hex
      COMMAND bash ${PROJECT_SOURCE_DIR}/tools/size-report --su ${CMAKE_CURRENT_BINARY_DIR}/CMakeFiles/${image}.dir/board $<TARGET_FILE:${image}>
      VERBATIM)
  endforeach()
  # The flight builds compile too: main.cpp with the other FSMC_SEMIHOSTING (no console, no
  # FSMC-STATS, no node probe), for the fsmc and the DroneCAN node, compiled but not linked.
  if("dronecan-q16" IN_LIST FSMC_FW_VARIANTS)
    foreach(check dronecan-q16 float)  # the DroneCAN node (Q16) and the fsmc node (float)
      set(target fsmc-fw-other-console-check-${check})
      fsmc_board_protocol(${check} protocol_header)
      fsmc_board_link(${check} link_header)
      add_library(${target} OBJECT board/main.cpp)
      target_link_libraries(${target} PRIVATE fsmc_firmware ${FSMC_BOARD_HAL})
      target_compile_definitions(${target} PRIVATE EIGEN_NO_MALLOC FSMC_SEMIHOSTING=$<NOT:$<BOOL:${FSMC_SEMIHOSTING}>>
                                 FSMC_FW_Q16=$<STREQUAL:${check},dronecan-q16> FSMC_BOARD_PROTOCOL="${protocol_header}"
                                 FSMC_BOARD_LINK="${link_header}"
                                 FSMC_BOARD_UID=0 FSMC_BOARD_TRAITS="${FSMC_BOARD_TRAITS}")
      target_compile_options(${target} PRIVATE ${FSMC_FIRMWARE_WARNINGS} ${FSMC_FIRMWARE_FLAGS} -Wno-psabi -O2)
    endforeach()
  endif()
  # The MAVLink telemetry line's baud rate (USART2, a telemetry radio's; board/board_config.hpp's
  # FSMC_TELEMETRY_BAUD): 57600, the SiK radios' default, or 115200. Every image takes it.
  set(FSMC_TELEMETRY_BAUD 57600 CACHE STRING "The MAVLink telemetry line's baud rate on USART2: 57600 or 115200")
  set_property(CACHE FSMC_TELEMETRY_BAUD PROPERTY STRINGS 57600 115200)
  if(NOT FSMC_TELEMETRY_BAUD MATCHES "^(57600|115200)$")
    message(FATAL_ERROR "FSMC_TELEMETRY_BAUD=${FSMC_TELEMETRY_BAUD}: a telemetry radio's 57600 or 115200")
  endif()
  foreach(variant ${FSMC_FW_VARIANTS})
    target_compile_definitions(fsmc-fw-${variant} PRIVATE FSMC_TELEMETRY_BAUD=${FSMC_TELEMETRY_BAUD})
  endforeach()
  if("dronecan-q16" IN_LIST FSMC_FW_VARIANTS)
    foreach(check dronecan-q16 float)
      target_compile_definitions(fsmc-fw-other-console-check-${check} PRIVATE FSMC_TELEMETRY_BAUD=${FSMC_TELEMETRY_BAUD})
    endforeach()
  endif()
endif()

# h-mgcs: the ground-station endpoint compiled as the board compiles it, for both nodes.
add_library(fsmc_gcs_check STATIC src/gcs_check.cpp)
target_link_libraries(fsmc_gcs_check PUBLIC fsmc_firmware)
target_compile_definitions(fsmc_gcs_check PRIVATE EIGEN_NO_MALLOC)
target_compile_options(fsmc_gcs_check PRIVATE ${FSMC_FIRMWARE_WARNINGS} ${FSMC_FIRMWARE_FLAGS})
