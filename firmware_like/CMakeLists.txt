# ahead_firmware: boot sequence, task/budget tables and the composition roots that wire
# a HAL to the loop. The one place where components are wired together.
add_library(ahead_firmware
  executive_bench.cpp)
target_link_libraries(ahead_firmware PUBLIC ahead_rt ahead_hal PRIVATE ahead_warnings)
