ahead_add_test(rt_unit_tests
  SOURCES test_executive.cpp test_histogram.cpp test_containers.cpp test_handoff.cpp test_log_ring.cpp test_rt_setup.cpp
  LIBS ahead_rt
  LABELS unit)
ahead_add_test(rt_handoff_stress_tests
  SOURCES test_handoff_stress.cpp
  LIBS ahead_rt
  LABELS tsan)
ahead_add_test(rt_rules_tests
  SOURCES test_rt_rules.cpp $<TARGET_OBJECTS:ahead_test_support>
  LIBS ahead_rt
  LABELS rt)
