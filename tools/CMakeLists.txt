# The `ahead` command line (build/bin/ahead).
find_package(CLI11 CONFIG QUIET)
find_package(nlohmann_json 3 REQUIRED)

configure_file(ahead/version.hpp.in ${CMAKE_BINARY_DIR}/generated/ahead/version.hpp @ONLY)

add_library(ahead_cli_support STATIC ahead/output.cpp)
target_link_libraries(ahead_cli_support PUBLIC nlohmann_json::nlohmann_json PRIVATE ahead_warnings)

add_executable(ahead
  ahead/main.cpp
  ahead/cmd_bench.cpp)
target_include_directories(ahead PRIVATE ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(ahead PRIVATE ahead_firmware ahead_cli_support ahead_warnings)
