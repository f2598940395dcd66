// The command line as a user runs it: help, version, bad input, bench executive JSON.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include <nlohmann/json.hpp>

#include "tests/support/cli_runner.hpp"
#include "tests/support/host_timing.hpp"

namespace {

using ahead::test::CliRun;
using ahead::test::fresh_test_dir;
using ahead::test::run_cli;
using ahead::test::run_content;

TEST(Cli, HelpOnEverySubcommand) {
  for (const char* args : {"--help", "version --help", "bench --help", "bench executive --help", "bench sim --help",
                           "episode --help", "eval --help", "config --help"}) {
    const CliRun r = run_cli(args);
    EXPECT_EQ(r.exit_code, 0) << args << "\n" << r.output;
    EXPECT_NE(r.output.find("Usage"), std::string::npos) << args;
  }
}

TEST(Cli, VersionNamesTheCommit) {
  const CliRun r = run_cli("version");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.output.find("ahead 0."), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("commit"), std::string::npos);
}

TEST(Cli, BadInputExitsTwo) {
  EXPECT_EQ(run_cli("").exit_code, 2);
  EXPECT_EQ(run_cli("no-such-command").exit_code, 2);
  EXPECT_EQ(run_cli("bench executive --no-such-option").exit_code, 2);
  EXPECT_EQ(run_cli("bench executive --ticks 0").exit_code, 2);
  EXPECT_EQ(run_cli("bench executive --priority 120").exit_code, 2);
}

// stdout and stderr apart (run_cli joins them).
struct SplitRun {
  int exit_code = -1;
  std::string out, err;
};
SplitRun run_cli_split(const std::string& args) {
  const auto dir = fresh_test_dir();
  const std::string out = (dir / "out").string(), err = (dir / "err").string();
  const int status = std::system((std::string(AHEAD_CLI) + " " + args + " >" + out + " 2>" + err).c_str());
  auto read = [](const std::string& path) {
    std::ifstream in(path);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  SplitRun r{WIFEXITED(status) ? WEXITSTATUS(status) : -1, read(out), read(err)};
  std::filesystem::remove_all(dir);
  return r;
}

TEST(Cli, LogLevelIsGlobalAndLogsGoToStderrOnly) {
  EXPECT_EQ(run_cli("--log-level loud version").exit_code, 2);
  EXPECT_EQ(run_cli("version --log-level").exit_code, 2);
  // Before or after the subcommand; debug shows the episode's set-up, on stderr only.
  for (const char* args :
       {"--log-level debug episode --scenario empty_corridor", "episode --scenario empty_corridor --log-level debug"}) {
    const SplitRun r = run_cli_split(args);
    EXPECT_EQ(r.exit_code, 0) << args << "\n" << r.err;
    EXPECT_NE(r.out.find("episode builtin:empty_corridor"), std::string::npos) << args << "\n" << r.out;
    EXPECT_EQ(r.out.find("[debug]"), std::string::npos) << args << "\n" << r.out;
    EXPECT_NE(r.err.find("[debug] route-follower builtin:empty_corridor: set up"), std::string::npos) << args << "\n"
                                                                                                      << r.err;
  }
  const SplitRun quiet = run_cli_split("episode --scenario empty_corridor");  // default: info
  EXPECT_EQ(quiet.exit_code, 0);
  EXPECT_EQ(quiet.err.find("[debug]"), std::string::npos) << quiet.err;
  const SplitRun off =
      run_cli_split("--log-level off bench executive --period-ms 1 --ticks 20 --load-us 10 --priority 0");
  EXPECT_EQ(off.exit_code, 0) << off.err;
  EXPECT_EQ(off.err, "");
  EXPECT_NE(off.out.find("wake-up latency"), std::string::npos) << off.out;
}

TEST(Cli, BenchExecutiveWritesTheDocumentedJson) {
  const auto dir = fresh_test_dir();
  const auto json_path = dir / "out.json";
  const CliRun r =
      run_cli("bench executive --period-ms 2 --ticks 100 --load-us 50 --priority 0 --json " + json_path.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("wake-up latency"), std::string::npos) << r.output;
  std::ifstream in(json_path);
  ASSERT_TRUE(in.good());
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j.at("ticks").get<int>(), 100);
  EXPECT_GE(j.at("misses").get<int>(), 0);
  for (const char* key : {"wakeup_latency_us", "stage_time_us"}) {
    for (const char* p : {"p50", "p99", "p999", "max"}) EXPECT_TRUE(j.at(key).contains(p)) << key << "." << p;
    EXPECT_LE(j[key]["p50"].get<double>(), j[key]["max"].get<double>());
  }
  // The synthetic stage busy-works 50 us, so its measured time cannot be below that.
  EXPECT_GE(j["stage_time_us"]["p50"].get<double>(), 49.0);
  EXPECT_TRUE(j.at("rt_setup").contains("memory_lock"));
  EXPECT_TRUE(j["rt_setup"]["fifo_scheduling"].contains("took_effect"));
  EXPECT_FALSE(std::filesystem::exists(dir / "out.json.tmp"));
  std::filesystem::remove_all(dir);
}

TEST(Cli, UnwritableJsonPathFailsCleanly) {
  const CliRun r = run_cli("bench executive --period-ms 1 --ticks 5 --priority 0 --json /nonexistent-dir/x.json");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("/nonexistent-dir/x.json"), std::string::npos) << r.output;
}

std::string read_file(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(CliEpisode, RunsAScenarioAndWritesMetricsAndPicture) {
  const auto dir = fresh_test_dir();
  const auto json_path = dir / "m.json", png_path = dir / "m.png";
  const CliRun r = run_cli("episode --scenario empty_corridor --seed 3 --json " + json_path.string() + " --render " +
                           png_path.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json j = nlohmann::json::parse(read_file(json_path));
  for (const char* key : {"NE", "collisions", "collisions_human", "collisions_wall", "success", "success_h", "steps",
                          "time_s", "path_length_m", "SPL", "min_human_dist_m", "intimate_frac", "personal_frac",
                          "wait_time_s", "episode", "agent", "seed"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["episode"], "builtin:empty_corridor");
  EXPECT_TRUE(j["success"].get<bool>());
  EXPECT_TRUE(j["min_human_dist_m"].is_null());  // nobody in the empty corridor
  EXPECT_EQ(read_file(png_path).substr(1, 3), "PNG");
  std::filesystem::remove_all(dir);
}

TEST(CliEpisode, SameSeedSameJson) {
  const auto dir = fresh_test_dir();
  ASSERT_EQ(run_cli("episode --scenario dense_lobby --seed 5 --json " + (dir / "a.json").string()).exit_code, 0);
  ASSERT_EQ(run_cli("episode --scenario dense_lobby --seed 5 --json " + (dir / "b.json").string()).exit_code, 0);
  ASSERT_EQ(run_cli("episode --scenario dense_lobby --seed 6 --json " + (dir / "c.json").string()).exit_code, 0);
  // Bit-identical but for the host's compute-time figures.
  EXPECT_EQ(run_content((dir / "a.json").string()), run_content((dir / "b.json").string()));
  EXPECT_NE(run_content((dir / "a.json").string()), run_content((dir / "c.json").string()));
  std::filesystem::remove_all(dir);
}

TEST(CliEpisode, ListsScenarios) {
  const CliRun r = run_cli("episode --list-scenarios");
  EXPECT_EQ(r.exit_code, 0);
  for (const char* name : {"corridor_oncoming", "doorway", "dense_lobby", "empty_corridor"}) {
    EXPECT_NE(r.output.find(name), std::string::npos) << name;
  }
}

TEST(CliEpisode, BadInputIsAOneLineErrorWithExitTwoAndWritesNothing) {
  const auto dir = fresh_test_dir();
  const std::string out = " --json " + (dir / "x.json").string() + " --render " + (dir / "x.png").string();
  const auto bad_file = dir / "bad.json";
  std::ofstream(bad_file) << "[{\"scan\": ";
  struct Case {
    std::string args, expect;
  };
  const Case cases[] = {
      {"episode --scenario nope", "unknown scenario 'nope'"},
      {"episode", "exactly one of"},
      {"episode --scenario doorway --episodes r2r:x.json", "exactly one of"},
      {"episode --episodes ha-r2r-de:HA_val_seen.json", "needs --index"},
      {"episode --episodes ha-r2r-de:HA_val_seen.json --index 0 --data /nonexistent", "/nonexistent"},
      {"episode --episodes ha-r2r-de:" + bad_file.string() + " --index 0", bad_file.string()},
      {"episode --episodes nonsense:file --index 0", "expected builtin"},
      {"episode --scenario doorway --agent teleporter", "teleporter"},
      {"episode --scenario doorway --video /nonexistent-dir/m.mp4", "/nonexistent-dir"},
  };
  for (const Case& c : cases) {
    const CliRun r = run_cli(c.args + out);
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.expect), std::string::npos) << c.args << "\n" << r.output;
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "x.json"));
  EXPECT_FALSE(std::filesystem::exists(dir / "x.png"));
  std::filesystem::remove_all(dir);
}

TEST(CliBench, SimBenchReportsRenderAndSpeed) {
  const auto dir = fresh_test_dir();
  const CliRun r = run_cli("bench sim --renders 20 --sim-seconds 5 --json " + (dir / "s.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json j = nlohmann::json::parse(read_file(dir / "s.json"));
  EXPECT_GT(j["panorama_render_us"]["p50"].get<double>(), 0.0);
  EXPECT_GT(j["sim_s_per_wall_s"].get<double>(), 1.0);
  EXPECT_EQ(j["loaded"].get<int>(), 8);
  std::filesystem::remove_all(dir);
}

// Replay is bit-exact or an error: a run that asks what its recording does not hold ends
// at once with a non-zero exit code and the file and line that differ, not a counter.
TEST(CliEpisode, AReplayThatLeavesItsRecordingEndsWithTheFileAndLine) {
  const auto dir = fresh_test_dir();
  const std::string recording = (dir / "rec.jsonl").string();
  std::ofstream(recording) << R"({"planner_role":"brain","messages":[{"role":"user","content":"another prompt"}],)"
                           << R"("schema_name":"","response":{"ok":true,"content":"{}","error":"none","detail":""}})"
                           << "\n";
  const CliRun r = run_cli("episode --scenario corridor_oncoming --agent ahead --backend replay:" + recording +
                           " --json " + (dir / "out.json").string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("does not match the recording"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find(recording + ":1: replay mismatch for role brain"), std::string::npos) << r.output;
  std::ifstream in(dir / "out.json");
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  ASSERT_FALSE(j.is_discarded());
  EXPECT_LT(j.at("time_s").get<double>(), 10.0);  // ended at the mismatch, not at the time limit
  std::filesystem::remove_all(dir);
}

// --record-run and `ahead replay` as a user runs them: bit-identical, the verdict as
// JSON; a file cut short is exit 2 naming the last good byte, and --allow-truncated
// replays the ticks before it.
TEST(CliReplay, ARecordedEpisodeReplaysBitIdenticalAndACutShortFileIsNamed) {
  const auto dir = fresh_test_dir();
  const std::string rec = (dir / "run.rec").string(), json = (dir / "replay.json").string();
  const CliRun recorded =
      run_cli("episode --scenario corridor_oncoming --agent ahead --set sim.episode_limit_s=12 --record-run " + rec);
  ASSERT_EQ(recorded.exit_code, 0) << recorded.output;
  EXPECT_NE(recorded.output.find("--record-run " + rec + ": 240 ticks"), std::string::npos) << recorded.output;
  const CliRun replayed = run_cli("replay " + rec + " --json " + json);
  EXPECT_EQ(replayed.exit_code, 0) << replayed.output;
  EXPECT_NE(replayed.output.find("bit-identical: 240 of 240 ticks"), std::string::npos) << replayed.output;
  std::ifstream in(json);
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << replayed.output;
  EXPECT_TRUE(j.at("identical").get<bool>());
  EXPECT_EQ(j.at("agent"), "ahead");

  const auto size = std::filesystem::file_size(rec);
  std::filesystem::resize_file(rec, size / 2);
  const CliRun cut = run_cli("replay " + rec);
  EXPECT_EQ(cut.exit_code, 2) << cut.output;
  EXPECT_NE(cut.output.find("the file is cut short after byte "), std::string::npos) << cut.output;
  const CliRun allowed = run_cli("replay --allow-truncated " + rec);
  EXPECT_EQ(allowed.exit_code, 0) << allowed.output;
  EXPECT_NE(allowed.output.find("cut short after byte"), std::string::npos) << allowed.output;
  EXPECT_NE(allowed.output.find("bit-identical"), std::string::npos) << allowed.output;

  const CliRun missing = run_cli("replay " + (dir / "none.rec").string());
  EXPECT_EQ(missing.exit_code, 2) << missing.output;
  EXPECT_NE(missing.output.find("cannot open"), std::string::npos) << missing.output;
  std::filesystem::remove_all(dir);
}

// The whole controller in real time: the documented figures, and no allocation on the
// loop thread after the warm-up (timing itself is not asserted: CI machines are noisy).
TEST(Cli, BenchLatencyMeasuresTheWholeLoopInRealTime) {
  const auto dir = fresh_test_dir();
  const std::string json = (dir / "latency.json").string(), png = (dir / "latency.png").string();
  const CliRun r =
      run_cli("bench latency --duration-s 3 --warmup-s 0.5 --load-threads 1 --json " + json + " --plot " + png);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("tick compute"), std::string::npos) << r.output;
  std::ifstream in(json);
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << r.output;
  EXPECT_NEAR(j.at("duration_s").get<double>(), 3.0, 0.2);
  EXPECT_GE(j.at("ticks").get<int>(), 55);
  for (const char* stage : {"sense", "scan", "waypoints", "tracking", "forecast", "pra", "agent", "supervisor"}) {
    EXPECT_GT(j.at("stages_us").at(stage).at("count").get<int>(), 0) << stage;
  }
  for (const char* figure : {"tick_compute_us", "tick_response_us", "wakeup_latency_us"}) {
    EXPECT_GT(j.at(figure).at("max").get<double>(), 0.0) << figure;
  }
  EXPECT_TRUE(j.at("rt_setup").at("fifo_scheduling").at("requested").get<bool>());
  if (j.at("loop_thread").at("allocation_counting").get<bool>()) {
    EXPECT_EQ(j.at("loop_thread").at("allocations").get<int>(), 0) << r.output;
  }
  EXPECT_EQ(read_file(png).substr(1, 3), "PNG");
  std::filesystem::remove_all(dir);
}

}  // namespace
