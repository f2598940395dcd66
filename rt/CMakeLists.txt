# ahead_rt: the real-time kernel (no algorithms): executive, clocks, RT setup, handoff
# primitives, fixed-capacity memory, metrics.
add_library(ahead_rt
  clock.cpp
  executive.cpp
  latency_histogram.cpp
  rt_setup.cpp)
target_link_libraries(ahead_rt PUBLIC Threads::Threads PRIVATE ahead_warnings)
