find_package(nlohmann_json 3 REQUIRED)
ahead_add_test(cli_tests
  SOURCES test_cli.cpp test_cli_eval.cpp test_cli_config.cpp test_cli_scenario.cpp test_cli_pra.cpp
  LIBS nlohmann_json::nlohmann_json ahead_planning
  LABELS cli)
target_compile_definitions(cli_tests PRIVATE AHEAD_CLI="$<TARGET_FILE:ahead>" AHEAD_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(cli_tests ahead)

# The eval's bootstrap intervals and paired comparison (tools/ahead/eval_stats.hpp).
ahead_add_test(eval_stats_tests
  SOURCES test_eval_stats.cpp
  LIBS ahead_cli_support nlohmann_json::nlohmann_json
  LABELS unit)
if(AHEAD_WITH_TORCH)  # `ahead bench pra --vs-libtorch` works in that build
  target_compile_definitions(cli_tests PRIVATE AHEAD_WITH_TORCH=1)
endif()
