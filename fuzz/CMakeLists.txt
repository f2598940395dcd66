# Fuzz targets, one per parser of input that crosses a trust boundary (fuzz/README.md).
# Every build makes fuzz_replay_<name> (the target with replay_main.cpp), which ctest
# runs over the committed corpus and regression inputs; with AHEAD_FUZZ (clang) also
# fuzz_<name>, the libFuzzer binary that tools/fuzz runs.
set(AHEAD_FUZZ_TARGETS
  "brain_answer ahead_llm"
  "cerebellum_answer ahead_llm"
  "chat_completion ahead_llm"
  "replay_jsonl ahead_llm"
  "config_yaml ahead_firmware"
  "run_header ahead_firmware"
  "scenario_yaml ahead_sim_hal"
  "can_frames ahead_can_base"
  "cannelloni_packet ahead_can"
  "candump_line ahead_can"
  "dds_command ahead_firmware"
  "episode_json ahead_sim_hal"
  "connectivity_json ahead_sim_hal"
  "annotations_json ahead_sim_hal"
  "pra_weights ahead_planning")
add_custom_target(ahead_fuzz_targets)
foreach(entry IN LISTS AHEAD_FUZZ_TARGETS)
  separate_arguments(parts UNIX_COMMAND "${entry}")
  list(POP_FRONT parts name)
  add_executable(fuzz_replay_${name} targets/${name}.cpp replay_main.cpp)
  target_link_libraries(fuzz_replay_${name} PRIVATE ${parts} ahead_warnings)
  set(seeds ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  if(name STREQUAL "scenario_yaml")  # the repository's own scenario files seed it too
    list(APPEND seeds ${CMAKE_SOURCE_DIR}/scenarios)
  endif()
  # The dataset's own files, read where they are at run time (never copied here).
  set(data ${CMAKE_SOURCE_DIR}/../shared/data)
  if(name STREQUAL "episode_json" AND EXISTS ${data}/HA-VLN/HA-R2R-DE)
    list(APPEND seeds ${data}/HA-VLN/HA-R2R-DE)
  elseif(name STREQUAL "connectivity_json" AND EXISTS ${data}/Matterport3DSimulator/connectivity)
    list(APPEND seeds ${data}/Matterport3DSimulator/connectivity)
  elseif(name STREQUAL "annotations_json" AND EXISTS ${data}/HA-VLN/human-annotations/human_motion_text.json)
    list(APPEND seeds ${data}/HA-VLN/human-annotations/human_motion_text.json)
  endif()
  if(name STREQUAL "pra_weights")  # the committed weights, read where they are
    list(APPEND seeds ${CMAKE_SOURCE_DIR}/planning/weights/learned_pra.bin)
  endif()
  add_test(NAME fuzz_replay.${name}
    COMMAND fuzz_replay_${name} ${seeds} ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
  set_tests_properties(fuzz_replay.${name} PROPERTIES LABELS unit TIMEOUT 120)  # a hang fails, not blocks
  if(TARGET ahead_asan_tests)
    add_dependencies(ahead_asan_tests fuzz_replay_${name})
  endif()
  if(AHEAD_FUZZ)
    add_executable(fuzz_${name} targets/${name}.cpp)
    target_link_libraries(fuzz_${name} PRIVATE ${parts})
    target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    add_dependencies(ahead_fuzz_targets fuzz_${name})
  endif()
endforeach()
