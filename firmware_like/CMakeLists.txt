# ahead_firmware: boot sequence, task/budget tables, the parameter table and its YAML
# configuration, the log drain, and the composition roots that wire a HAL to the loop.
# The one place where components are wired together.
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)
find_package(ZLIB REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
find_package(nlohmann_json 3 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core)

add_library(ahead_firmware
  config.cpp
  executive_bench.cpp
  failsafe.cpp
  log_drain.cpp
  mcap.cpp
  operator_commands.cpp
  parameters.cpp
  run_hal.cpp
  run_record.cpp
  run_replay.cpp
  run_view.cpp
  sim_episode.cpp
  tick_digest.cpp)
target_link_libraries(ahead_firmware
  PUBLIC ahead_rt ahead_hal ahead_can_base ahead_sim_hal ahead_perception ahead_planning ahead_llm
  PRIVATE yaml-cpp spdlog::spdlog ZLIB::ZLIB PkgConfig::ZSTD nlohmann_json::nlohmann_json ${OpenCV_LIBS} ahead_warnings)

# ahead_dds: the controller on DDS (CycloneDDS's C API): the IDL's C types from idlc, the
# controller's bridge thread and the monitor/command client (dds/dds_bridge.hpp).
pkg_check_modules(CYCLONEDDS REQUIRED IMPORTED_TARGET CycloneDDS)
find_program(AHEAD_IDLC idlc REQUIRED)
# Debian keeps the DDS Security plugins in a folder of their own; the participant's QoS
# names them by full path.
find_path(AHEAD_DDS_SECURITY_DIR libdds_security_auth.so
  PATHS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/libddsc0debian /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE} /usr/local/lib
  NO_DEFAULT_PATH REQUIRED)
set(AHEAD_DDS_GENERATED ${CMAKE_BINARY_DIR}/generated/ahead_dds)
add_custom_command(
  OUTPUT ${AHEAD_DDS_GENERATED}/ahead_msgs.c ${AHEAD_DDS_GENERATED}/ahead_msgs.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${AHEAD_DDS_GENERATED}
  COMMAND ${AHEAD_IDLC} -x final -o ${AHEAD_DDS_GENERATED} ${CMAKE_CURRENT_SOURCE_DIR}/dds/ahead_msgs.idl
  DEPENDS dds/ahead_msgs.idl
  COMMENT "idlc: firmware_like/dds/ahead_msgs.idl")
add_library(ahead_dds_types STATIC ${AHEAD_DDS_GENERATED}/ahead_msgs.c)  # generated: no project warnings
target_include_directories(ahead_dds_types PUBLIC ${AHEAD_DDS_GENERATED})
target_link_libraries(ahead_dds_types PUBLIC PkgConfig::CYCLONEDDS)
add_library(ahead_dds dds/dds_bridge.cpp)
target_compile_definitions(ahead_dds PRIVATE AHEAD_DDS_SECURITY_DIR="${AHEAD_DDS_SECURITY_DIR}")
target_link_libraries(ahead_dds
  PUBLIC ahead_firmware nlohmann_json::nlohmann_json
  PRIVATE ahead_dds_types spdlog::spdlog ahead_warnings)
