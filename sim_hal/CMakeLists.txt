# ahead_sim_hal: the simulated HAL: worlds (built-in scenarios, Matterport3D), people,
# RGB-D panorama renderer, base plant, HA-VLN metrics, top-down pictures, fault injection,
# and the emulated robot base (its CAN firmware and the loop of its process).
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio)
find_package(nlohmann_json 3 REQUIRED)
find_package(yaml-cpp REQUIRED)
add_library(ahead_sim_hal
  base_emulator.cpp
  base_firmware.cpp
  base_plant.cpp
  faults.cpp
  metrics.cpp
  mp3d.cpp
  people.cpp
  renderer.cpp
  scenario_file.cpp
  scenarios.cpp
  sim_world.cpp
  topdown.cpp
  view_camera.cpp
  world_map.cpp)
target_link_libraries(ahead_sim_hal
  PUBLIC ahead_hal ahead_can_base opencv_core opencv_imgproc
  PRIVATE opencv_imgcodecs opencv_videoio nlohmann_json::nlohmann_json yaml-cpp ahead_warnings)

# The built-in suite, in its order (an episode's index seeds its crowd): the files are
# compiled in (scenarios.cpp), so no command needs them at run time.
set(AHEAD_BUILTIN_SCENARIOS corridor_oncoming doorway crossing_flow overtaking standing_group circle_crossing
  dense_lobby empty_corridor)
list(TRANSFORM AHEAD_BUILTIN_SCENARIOS PREPEND ${CMAKE_SOURCE_DIR}/scenarios/builtin/ OUTPUT_VARIABLE builtin_files)
list(TRANSFORM builtin_files APPEND .yaml)
list(JOIN builtin_files "|" builtin_file_list)  # a ';' would split the argument
set(builtin_inc ${CMAKE_CURRENT_BINARY_DIR}/generated/builtin_scenarios.inc)
add_custom_command(OUTPUT ${builtin_inc}
  COMMAND ${CMAKE_COMMAND} "-DFILES=${builtin_file_list}" -DOUT=${builtin_inc} -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_scenarios.cmake
  DEPENDS ${builtin_files} ${CMAKE_CURRENT_SOURCE_DIR}/embed_scenarios.cmake
  COMMENT "Embedding the built-in scenario files" VERBATIM)
target_sources(ahead_sim_hal PRIVATE ${builtin_inc})
target_include_directories(ahead_sim_hal PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
