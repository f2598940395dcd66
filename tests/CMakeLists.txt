# Tests: GoogleTest per module, RT rule tests, integration and CLI tests. Labels:
#   unit, rt (rules of the real-time path), tsan (run again in the ThreadSanitizer
#   build by tools/test), cli, integration, data (needs ../shared/data), timing
#   (callgrind instruction counts per RT stage against tests/timing/baseline.txt).
find_package(GTest REQUIRED)
include(GoogleTest)

add_custom_target(ahead_tsan_tests)
# The unit and rt tests and the fuzz replays: what CI runs again under ASan + UBSan (tools/test).
add_custom_target(ahead_asan_tests)
get_filename_component(AHEAD_TEST_DATA_DIR ${CMAKE_SOURCE_DIR}/../shared/data ABSOLUTE)

# ahead_add_test(NAME [SERIAL] SOURCES ... LIBS ... LABELS ...); SERIAL: its tests run
# alone (real-time processes whose timing other tests' load would disturb).
function(ahead_add_test name)
  cmake_parse_arguments(T "SERIAL" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main ahead_warnings)
  target_compile_definitions(${name} PRIVATE AHEAD_TEST_DATA_DIR="${AHEAD_TEST_DATA_DIR}")
  # One label per target: gtest_discover_tests (CMake 3.25) would keep only the first of a list.
  list(LENGTH T_LABELS label_count)
  if(NOT label_count EQUAL 1)
    message(FATAL_ERROR "ahead_add_test(${name}): exactly one label, got '${T_LABELS}'")
  endif()
  set(serial FALSE)
  if(T_SERIAL)
    set(serial TRUE)
  endif()
  gtest_discover_tests(${name} PROPERTIES LABELS "${T_LABELS}" TIMEOUT 600 RUN_SERIAL ${serial} DISCOVERY_TIMEOUT 60)
  if("tsan" IN_LIST T_LABELS)
    add_dependencies(ahead_tsan_tests ${name})
  endif()
  if("unit" IN_LIST T_LABELS OR "rt" IN_LIST T_LABELS)
    add_dependencies(ahead_asan_tests ${name})
  endif()
endfunction()

add_subdirectory(support)
add_subdirectory(rt)
add_subdirectory(sim)
add_subdirectory(hal)
add_subdirectory(perception)
add_subdirectory(planning)
add_subdirectory(cli)
add_subdirectory(planning_llm)
add_subdirectory(firmware)
add_subdirectory(robot)
add_subdirectory(dds)
add_subdirectory(timing)

# An MCAP recording read back by an independent reader (npm's @mcap/core) and validated
# against npm's @foxglove/schemas (tests/mcap_check); tools/test installs node and the
# packages into build/mcap_check (tools/lib.sh), else the test is skipped with the reason.
add_test(NAME McapIndependentReader
  COMMAND bash ${CMAKE_SOURCE_DIR}/tests/mcap_check/record_and_check.sh $<TARGET_FILE:ahead> ${CMAKE_BINARY_DIR}/mcap_check)
set_tests_properties(McapIndependentReader PROPERTIES LABELS cli SKIP_RETURN_CODE 77 TIMEOUT 600)

# `ahead eval` on a cluster (docs/cluster.md): tools/cluster/eval.sbatch on a real
# single-node Slurm (installed and started by the test as root, else skipped with the
# reason) and tools/cluster/eval-parallel on this machine; byte-identical to one process.
add_test(NAME SlurmEval COMMAND bash ${CMAKE_SOURCE_DIR}/tests/cluster/slurm_eval.sh $<TARGET_FILE:ahead> ${CMAKE_SOURCE_DIR})
add_test(NAME ParallelEval COMMAND bash ${CMAKE_SOURCE_DIR}/tests/cluster/parallel_eval.sh $<TARGET_FILE:ahead> ${CMAKE_SOURCE_DIR})
set_tests_properties(SlurmEval ParallelEval PROPERTIES LABELS cluster SKIP_RETURN_CODE 77 TIMEOUT 900 RUN_SERIAL TRUE)
