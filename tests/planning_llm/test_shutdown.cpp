// Bounded shutdown, as a user meets it: `ahead episode --real-time` with the openai
// backend against a server that never answers in time, then SIGTERM (or SIGINT) while a
// request is in flight. The binary must end within 1 s, having sent zero and disabled
// the base, and still write its outputs.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "tests/planning_llm/fake_chat_server.hpp"

namespace ahead::planning {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

// Starts the binary with args, stdout and stderr to log_path; returns its pid.
pid_t spawn(const std::vector<std::string>& args, const std::string& log_path) {
  const pid_t pid = fork();
  if (pid == 0) {
    const int fd = open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(fd, 1);
    dup2(fd, 2);
    std::vector<char*> argv;
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

std::string read_file(const std::filesystem::path& path) {
  std::ifstream in(path);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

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
  const pid_t pid = spawn({AHEAD_CLI, "episode", "--scenario", "empty_corridor", "--agent", "ahead", "--real-time",
                           "--backend", "openai", "--llm-url", server.base_url(), "--json", json},
                          log);
  ASSERT_GT(pid, 0);
  // Wait until a Brain request is in flight (the server holds it), then a little more.
  const auto give_up = Clock::now() + 20s;
  while (server.calls().empty() && Clock::now() < give_up) std::this_thread::sleep_for(5ms);
  ASSERT_FALSE(server.calls().empty()) << read_file(log);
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
  EXPECT_LT(shutdown_s, 1.0) << read_file(log);
  ASSERT_TRUE(WIFEXITED(status)) << read_file(log);
  EXPECT_EQ(WEXITSTATUS(status), 128 + signo) << read_file(log);
  const nlohmann::json j = nlohmann::json::parse(read_file(json), nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << read_file(log);
  EXPECT_EQ(j.value("interrupted", ""), name);
  EXPECT_EQ(j["final_command"]["linear_mps"], 0.0);
  EXPECT_EQ(j["final_command"]["angular_radps"], 0.0);
  EXPECT_TRUE(j.value("base_disabled", false));
  EXPECT_NE(read_file(log).find("zero sent, base disabled"), std::string::npos) << read_file(log);
  std::filesystem::remove_all(dir);
}

TEST(Shutdown, SigtermWithAnLlmRequestInFlightEndsWithinASecond) { stops_within_a_second(SIGTERM, "SIGTERM"); }
TEST(Shutdown, SigintToo) { stops_within_a_second(SIGINT, "SIGINT"); }

}  // namespace
}  // namespace ahead::planning
