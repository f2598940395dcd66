ahead_add_test(sim_unit_tests
  SOURCES test_world_map.cpp test_renderer.cpp test_base_plant.cpp test_metrics.cpp test_people.cpp
          test_sim_world.cpp test_scenarios.cpp test_scenario_file.cpp reference_scenarios.cpp test_mp3d_parsers.cpp
  LIBS ahead_sim_hal ahead_planning ahead_firmware
  LABELS unit)
# The LLM Brain's views: the loop's capture and a planner's render at once (tsan: also
# under ThreadSanitizer).
ahead_add_test(sim_view_camera_tests
  SOURCES test_view_camera.cpp
  LIBS ahead_sim_hal Threads::Threads
  LABELS tsan)
ahead_add_test(sim_data_tests
  SOURCES test_mp3d.cpp
  LIBS ahead_sim_hal
  LABELS data)
ahead_add_test(sim_lossy_can_tests
  SOURCES test_lossy_can_bus.cpp
  LIBS ahead_sim_hal ahead_can
  LABELS unit)
