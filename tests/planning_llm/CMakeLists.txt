find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(nlohmann_json 3 REQUIRED)
ahead_add_test(llm_backend_tests
  SOURCES fake_chat_server.cpp test_openai_backend.cpp test_replay_backend.cpp
  LIBS ahead_llm PkgConfig::HTTPLIB nlohmann_json::nlohmann_json Threads::Threads
  LABELS integration)
# The openai backend in the closed loop (paced real time, the built-in corridor).
ahead_add_test(llm_loop_tests
  SOURCES fake_chat_server.cpp test_openai_loop.cpp $<TARGET_OBJECTS:ahead_test_support>
  LIBS ahead_firmware opencv_imgcodecs PkgConfig::HTTPLIB nlohmann_json::nlohmann_json spdlog::spdlog Threads::Threads
  LABELS integration)
# Bounded shutdown of the binary (SIGTERM / SIGINT with an LLM request in flight).
ahead_add_test(shutdown_tests
  SOURCES fake_chat_server.cpp test_shutdown.cpp
  LIBS PkgConfig::HTTPLIB nlohmann_json::nlohmann_json Threads::Threads
  LABELS integration)
target_compile_definitions(shutdown_tests PRIVATE AHEAD_CLI="$<TARGET_FILE:ahead>")
add_dependencies(shutdown_tests ahead)
