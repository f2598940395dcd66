# ahead_firmware: boot sequence, task/budget tables, the parameter table and its YAML
# configuration, the log drain, and the composition roots that wire a HAL to the loop.
# The one place where components are wired together.
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)

add_library(ahead_firmware
  config.cpp
  executive_bench.cpp
  failsafe.cpp
  log_drain.cpp
  parameters.cpp
  sim_episode.cpp)
target_link_libraries(ahead_firmware
  PUBLIC ahead_rt ahead_hal ahead_can_base ahead_sim_hal ahead_perception ahead_planning ahead_llm
  PRIVATE yaml-cpp spdlog::spdlog ahead_warnings)
