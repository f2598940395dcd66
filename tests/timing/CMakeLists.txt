# Timing regressions per RT stage (docs/timing.md): callgrind instruction counts against
# baseline.txt (ctest label "timing"), and Google Benchmark micro-benchmarks of the same
# calls (tools/microbench; advisory, not a test).

# The recorded workload and the stages' calls, shared by the probe and the benchmarks.
add_library(ahead_stage_workload STATIC stage_workload.cpp)
target_link_libraries(ahead_stage_workload PUBLIC ahead_firmware ahead_sim_hal PRIVATE ahead_warnings)

add_executable(ahead_timing_probe timing_probe.cpp)
target_link_libraries(ahead_timing_probe PRIVATE ahead_stage_workload ahead_warnings)

# The gate: runs the probe under callgrind and compares with baseline.txt.
add_library(ahead_timing_gate_core STATIC timing_gate.cpp)
target_link_libraries(ahead_timing_gate_core PRIVATE ahead_warnings)
add_executable(ahead_timing_gate timing_gate_main.cpp)
target_link_libraries(ahead_timing_gate PRIVATE ahead_timing_gate_core ahead_warnings)
target_compile_definitions(ahead_timing_gate PRIVATE
  AHEAD_TIMING_COMPILER="${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION} ${CMAKE_BUILD_TYPE}")
add_dependencies(ahead_timing_gate ahead_timing_probe)  # building the gate builds what it runs

ahead_add_test(timing_gate_unit_tests
  SOURCES test_timing_gate.cpp
  LIBS ahead_timing_gate_core
  LABELS unit)

# One gate per stage. The baseline holds for the build CI makes (tools/lib.sh: RelWithDebInfo,
# no sanitizer); other builds count differently (and valgrind cannot run sanitized code).
set(AHEAD_TIMING_STAGES perception forecast pra controller supervisor)  # timing_window.hpp's
if(CMAKE_BUILD_TYPE STREQUAL "RelWithDebInfo" AND NOT AHEAD_SANITIZE)
  foreach(stage IN LISTS AHEAD_TIMING_STAGES)
    add_test(NAME timing.${stage}
      COMMAND ahead_timing_gate --stage ${stage} --probe $<TARGET_FILE:ahead_timing_probe>
              --baseline ${CMAKE_CURRENT_SOURCE_DIR}/baseline.txt --work-dir ${CMAKE_CURRENT_BINARY_DIR})
    set_tests_properties(timing.${stage} PROPERTIES LABELS timing TIMEOUT 300)
  endforeach()
else()
  message(STATUS "timing gates (ctest -L timing) off: they need a RelWithDebInfo build without sanitizers")
endif()

# Wall-clock micro-benchmarks of the same calls (advisory): tools/microbench runs them.
find_package(benchmark REQUIRED)
add_executable(ahead_stage_microbench stage_microbench.cpp)
target_link_libraries(ahead_stage_microbench PRIVATE ahead_stage_workload benchmark::benchmark ahead_warnings)
