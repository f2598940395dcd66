# ahead_sim_hal: the simulated HAL: worlds (built-in scenarios, Matterport3D), people,
# RGB-D panorama renderer, base plant, HA-VLN metrics, top-down pictures, fault injection,
# and the emulated robot base (its CAN firmware and the loop of its process).
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio)
find_package(nlohmann_json 3 REQUIRED)
add_library(ahead_sim_hal
  base_emulator.cpp
  base_firmware.cpp
  base_plant.cpp
  faults.cpp
  metrics.cpp
  mp3d.cpp
  people.cpp
  renderer.cpp
  scenarios.cpp
  sim_world.cpp
  topdown.cpp
  world_map.cpp)
target_link_libraries(ahead_sim_hal
  PUBLIC ahead_hal ahead_can_base opencv_core opencv_imgproc
  PRIVATE opencv_imgcodecs opencv_videoio nlohmann_json::nlohmann_json ahead_warnings)
