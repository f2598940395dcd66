# The robot base over CAN: the protocol and its DBC file, the emulated firmware, the
# driver against the firmware, and `ahead robot` driving `ahead base-emulator` over UDP.
ahead_add_test(agilex_protocol_tests
  SOURCES test_agilex_protocol.cpp
  LIBS ahead_can_base
  LABELS unit)
target_compile_definitions(agilex_protocol_tests PRIVATE AHEAD_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

ahead_add_test(base_firmware_tests
  SOURCES test_base_firmware.cpp
  LIBS ahead_sim_hal
  LABELS unit)

ahead_add_test(can_base_tests
  SOURCES test_can_base.cpp
  LIBS ahead_can_base ahead_can ahead_sim_hal
  LABELS unit)

# Two processes in real time: serial, so other tests' load does not move their timing.
find_package(nlohmann_json 3 REQUIRED)
ahead_add_test(robot_process_tests SERIAL
  SOURCES test_robot_processes.cpp
  LIBS ahead_can ahead_can_base nlohmann_json::nlohmann_json
  LABELS integration)
target_compile_definitions(robot_process_tests PRIVATE AHEAD_CLI="$<TARGET_FILE:ahead>")
add_dependencies(robot_process_tests ahead)
