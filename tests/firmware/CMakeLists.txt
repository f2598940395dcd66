ahead_add_test(closed_loop_tests
  SOURCES test_closed_loop.cpp $<TARGET_OBJECTS:ahead_test_support>
  LIBS ahead_firmware ahead_sim_hal
  LABELS integration)

ahead_add_test(config_tests
  SOURCES test_config.cpp
  LIBS ahead_firmware
  LABELS unit)

ahead_add_test(log_drain_tests
  SOURCES test_log_drain.cpp
  LIBS ahead_firmware spdlog::spdlog
  LABELS unit)

# Every fault kind in the closed loop: threads die and hang here, so TSan reruns it.
ahead_add_test(failsafe_tests
  SOURCES test_failsafe.cpp $<TARGET_OBJECTS:ahead_test_support>
  LIBS ahead_firmware ahead_sim_hal
  LABELS tsan)

# Run recordings and their bit-exact replay (--record-run, ahead replay).
find_package(ZLIB REQUIRED)
ahead_add_test(run_record_tests
  SOURCES test_run_record.cpp $<TARGET_OBJECTS:ahead_test_support>
  LIBS ahead_firmware ahead_sim_hal ZLIB::ZLIB
  LABELS integration)

# MCAP run recordings (--record-run FILE.mcap): the file format, replay from it, viewing channels.
ahead_add_test(mcap_tests
  SOURCES test_mcap.cpp
  LIBS ahead_firmware ZLIB::ZLIB
  LABELS unit)
find_package(nlohmann_json 3 REQUIRED)
# The recorder's writer thread and its slot hand-offs: TSan reruns it.
ahead_add_test(mcap_recording_tests
  SOURCES test_mcap_recording.cpp $<TARGET_OBJECTS:ahead_test_support>
  LIBS ahead_firmware ahead_sim_hal nlohmann_json::nlohmann_json ZLIB::ZLIB
  LABELS tsan)

# Operator commands and telemetry stages without DDS (firmware_like/telemetry.hpp).
ahead_add_test(operator_tests
  SOURCES test_operator.cpp $<TARGET_OBJECTS:ahead_test_support>
  LIBS ahead_firmware ahead_sim_hal
  LABELS integration)
