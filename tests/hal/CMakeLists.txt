ahead_add_test(hal_can_tests
  SOURCES test_socketcan.cpp test_can_udp.cpp test_can_loopback.cpp test_can_open.cpp test_candump_log.cpp
  LIBS ahead_can
  LABELS unit)
ahead_add_test(hal_can_rt_tests
  SOURCES test_can_rt.cpp $<TARGET_OBJECTS:ahead_test_support>
  LIBS ahead_can
  LABELS rt)
