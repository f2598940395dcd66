# ahead_rt: the real-time kernel (no algorithms): executive, clocks, RT setup, handoff
# primitives, fixed-capacity memory, metrics.
add_library(ahead_rt
  clock.cpp
  executive.cpp
  latency_histogram.cpp
  rt_setup.cpp)
target_link_libraries(ahead_rt PUBLIC Threads::Threads PRIVATE ahead_warnings)

# The malloc interposer behind the heap-operation counts (rt/heap_ops.hpp): an OBJECT
# library, linked only into binaries that measure (the tests, the `ahead` tool).
add_library(ahead_heap_ops OBJECT heap_ops.cpp)
target_link_libraries(ahead_heap_ops PRIVATE ahead_warnings)
