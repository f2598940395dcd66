# ahead_firmware: boot sequence, task/budget tables and the composition roots that wire
# a HAL to the loop. The one place where components are wired together.
add_library(ahead_firmware
  executive_bench.cpp
  log_drain.cpp
  sim_episode.cpp)
target_link_libraries(ahead_firmware
  PUBLIC ahead_rt ahead_hal ahead_sim_hal ahead_perception ahead_planning ahead_llm
  PRIVATE spdlog::spdlog ahead_warnings)
