# ahead_perception: depth scan, waypoint predictor and local paths, people detection and
# tracking, SOGM forecasting (pure cores), the OctoMap static map and its mapping
# thread, and the RT stage shells.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(octomap REQUIRED)
add_library(ahead_perception
  depth_scan.cpp
  detector.cpp
  local_grid.cpp
  local_path.cpp
  mapping_worker.cpp
  pipeline.cpp
  sogm.cpp
  stages.cpp
  static_map.cpp
  tracker.cpp
  waypoint_predictor.cpp)
target_include_directories(ahead_perception SYSTEM PUBLIC ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(ahead_perception
  PUBLIC ahead_rt ahead_hal Eigen3::Eigen ${OCTOMAP_LIBRARIES}
  PRIVATE ahead_warnings)
