ahead_add_test(perception_unit_tests
  SOURCES test_depth_scan.cpp test_waypoints.cpp test_local_path.cpp test_detector_tracker.cpp test_sogm.cpp
          test_static_map.cpp
  LIBS ahead_perception ahead_sim_hal
  LABELS unit)
ahead_add_test(perception_integration_tests
  SOURCES test_perception_loop.cpp $<TARGET_OBJECTS:ahead_test_support>
  LIBS ahead_firmware ahead_perception ahead_sim_hal
  LABELS integration)
