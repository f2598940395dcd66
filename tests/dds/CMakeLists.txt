# The controller on DDS (firmware_like/dds/): the bridge and client in one process, and
# `ahead episode --dds` / `monitor` / `command` across processes. Loopback only, a DDS
# domain per test (tests may run in parallel).
find_package(nlohmann_json 3 REQUIRED)
ahead_add_test(dds_tests
  SOURCES test_dds.cpp $<TARGET_OBJECTS:ahead_test_support>
  LIBS ahead_dds ahead_firmware ahead_sim_hal nlohmann_json::nlohmann_json
  LABELS integration)
target_compile_definitions(dds_tests PRIVATE AHEAD_CLI="$<TARGET_FILE:ahead>")
add_dependencies(dds_tests ahead)

# The ROS 2 interface package (firmware_like/dds/ros2/ahead) matches the IDL.
add_test(NAME DdsRos2MessagesMatchTheIdl COMMAND ${CMAKE_SOURCE_DIR}/tools/dds-ros2-msgs --check)
set_tests_properties(DdsRos2MessagesMatchTheIdl PROPERTIES LABELS unit)
