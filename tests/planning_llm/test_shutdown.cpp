// Bounded shutdown, as a user meets it: `ahead episode --real-time` with the openai
// backend against a server that never answers in time, then SIGTERM (or SIGINT) while a
// request is in flight. The binary must end within 1 s, having sent zero and disabled
// the base, and still write its outputs.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "tests/planning_llm/fake_chat_server.hpp"
#include "tests/support/process.hpp"

namespace ahead::planning {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

void stops_within_a_second(int signo, const char* name) {
  test::FakeChatServer server;
  server.on_chat([&server](const test::ChatCall&, httplib::Response& res) {
    server.hold(60s);  // an LLM that hangs (released when the server stops)
    res.status = 500;
  });
  const auto dir =
      std::filesystem::temp_directory_path() / ("ahead_shutdown_" + std::string(name) + "_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const std::string json = (dir / "episode.json").string(), log = (dir / "log.txt").string();
  const pid_t pid =
      ahead::test::spawn({AHEAD_CLI, "episode", "--scenario", "empty_corridor", "--agent", "ahead", "--real-time",
                          "--backend", "openai", "--llm-url", server.base_url(), "--json", json},
                         log);
  ASSERT_GT(pid, 0);
  // Wait until a Brain request is in flight (the server holds it), then a little more.
  const auto give_up = Clock::now() + 20s;
  while (server.calls().empty() && Clock::now() < give_up) std::this_thread::sleep_for(5ms);
  ASSERT_FALSE(server.calls().empty()) << ahead::test::read_text(log);
  std::this_thread::sleep_for(300ms);
  const auto signalled = Clock::now();
  ASSERT_EQ(kill(pid, signo), 0);
  int status = 0;
  while (waitpid(pid, &status, WNOHANG) == 0 && Clock::now() - signalled < 10s) std::this_thread::sleep_for(1ms);
  const double shutdown_s = std::chrono::duration<double>(Clock::now() - signalled).count();
  if (!WIFEXITED(status) && !WIFSIGNALED(status)) {
    kill(pid, SIGKILL);
    waitpid(pid, &status, 0);
  }
  std::printf("%s: the binary ended %.3f s after the signal\n", name, shutdown_s);
  EXPECT_LT(shutdown_s, 1.0) << ahead::test::read_text(log);
  ASSERT_TRUE(WIFEXITED(status)) << ahead::test::read_text(log);
  EXPECT_EQ(WEXITSTATUS(status), 128 + signo) << ahead::test::read_text(log);
  const nlohmann::json j = nlohmann::json::parse(ahead::test::read_text(json), nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << ahead::test::read_text(log);
  EXPECT_EQ(j.value("interrupted", ""), name);
  EXPECT_EQ(j["final_command"]["linear_mps"], 0.0);
  EXPECT_EQ(j["final_command"]["angular_radps"], 0.0);
  EXPECT_TRUE(j.value("base_disabled", false));
  EXPECT_NE(ahead::test::read_text(log).find("zero sent, base disabled"), std::string::npos)
      << ahead::test::read_text(log);
  std::filesystem::remove_all(dir);
}

TEST(Shutdown, SigtermWithAnLlmRequestInFlightEndsWithinASecond) { stops_within_a_second(SIGTERM, "SIGTERM"); }
TEST(Shutdown, SigintToo) { stops_within_a_second(SIGINT, "SIGINT"); }

}  // namespace
}  // namespace ahead::planning
