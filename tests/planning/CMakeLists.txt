ahead_add_test(planning_unit_tests
  SOURCES test_pra.cpp
  LIBS ahead_planning ahead_perception
  LABELS unit)
