# The `ahead` command line (build/bin/ahead).
find_package(CLI11 2 CONFIG REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

get_filename_component(AHEAD_DEFAULT_DATA_DIR ${CMAKE_SOURCE_DIR}/../shared/data ABSOLUTE)
configure_file(ahead/version.hpp.in ${CMAKE_BINARY_DIR}/generated/ahead/version.hpp @ONLY)

add_library(ahead_cli_support STATIC ahead/output.cpp ahead/report.cpp ahead/episode_source.cpp ahead/bench_common.cpp
  ahead/config_options.cpp ahead/eval_report.cpp ahead/eval_stats.cpp ahead/episode_report.cpp)
target_include_directories(ahead_cli_support PRIVATE ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(ahead_cli_support PUBLIC CLI11::CLI11 nlohmann_json::nlohmann_json ahead_sim_hal ahead_firmware opencv_imgcodecs spdlog::spdlog PRIVATE ahead_warnings)

add_executable(ahead
  ahead/main.cpp
  ahead/cmd_bench.cpp
  ahead/cmd_bench_latency.cpp
  ahead/cmd_bench_perception.cpp
  ahead/cmd_bench_planning.cpp
  ahead/cmd_config.cpp
  ahead/cmd_dds.cpp
  ahead/cmd_dds_keys.cpp
  ahead/dds_options.cpp
  ahead/cmd_episode.cpp
  ahead/cmd_replay.cpp
  ahead/cmd_robot.cpp
  ahead/cmd_scenario.cpp
  ahead/cmd_eval.cpp
  $<TARGET_OBJECTS:ahead_heap_ops>)  # the loop thread's heap operations, counted by `ahead bench latency`
target_include_directories(ahead PRIVATE ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(ahead PRIVATE CLI11::CLI11 ahead_firmware ahead_dds ahead_can ahead_cli_support spdlog::spdlog ahead_warnings)

if(AHEAD_WITH_TORCH)
  add_subdirectory(pra_train)
  # `ahead bench pra --vs-libtorch`: the same weights in LibTorch.
  target_link_libraries(ahead PRIVATE ahead_pra_torch)
  target_compile_definitions(ahead PRIVATE AHEAD_WITH_TORCH=1)
endif()
