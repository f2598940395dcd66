# ahead_firmware: boot sequence, task/budget tables, the parameter table and its YAML
# configuration, the log drain, and the composition roots that wire a HAL to the loop.
# The one place where components are wired together.
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)
find_package(ZLIB REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
find_package(nlohmann_json 3 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core)

add_library(ahead_firmware
  config.cpp
  executive_bench.cpp
  failsafe.cpp
  log_drain.cpp
  mcap.cpp
  parameters.cpp
  run_hal.cpp
  run_record.cpp
  run_replay.cpp
  run_view.cpp
  sim_episode.cpp
  tick_digest.cpp)
target_link_libraries(ahead_firmware
  PUBLIC ahead_rt ahead_hal ahead_can_base ahead_sim_hal ahead_perception ahead_planning ahead_llm
  PRIVATE yaml-cpp spdlog::spdlog ZLIB::ZLIB PkgConfig::ZSTD nlohmann_json::nlohmann_json ${OpenCV_LIBS} ahead_warnings)
