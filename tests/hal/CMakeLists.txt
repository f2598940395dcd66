ahead_add_test(hal_can_tests
  SOURCES test_socketcan.cpp test_can_udp.cpp test_can_loopback.cpp test_can_open.cpp
  LIBS ahead_can
  LABELS unit)
# The candump recorder hands frames to its writer thread: TSan reruns it.
ahead_add_test(hal_candump_tests
  SOURCES test_candump_log.cpp
  LIBS ahead_can
  LABELS tsan)
ahead_add_test(hal_can_rt_tests
  SOURCES test_can_rt.cpp $<TARGET_OBJECTS:ahead_test_support>
  LIBS ahead_can ahead_sim_hal
  LABELS rt)
