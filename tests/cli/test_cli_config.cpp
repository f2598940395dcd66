// `ahead config` and the --config / --set options as a user runs them: the dump is a
// valid file, bad files fail with exit 2 before any work, a setting changes a run and is
// recorded in the eval's config.yaml, and eval-merge refuses mixed configurations.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "tests/support/cli_runner.hpp"

namespace ahead::test {
namespace {

namespace fs = std::filesystem;

std::string read_file(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

double episode_time_s(const std::string& output) {
  std::smatch m;
  if (!std::regex_search(output, m, std::regex(R"((STOP|time limit) after ([0-9.]+) s)"))) return -1;
  return std::stod(m[2]);
}

TEST(CliConfig, DumpListsEveryParameterWithUnitRangeAndDescriptionAndChecksBack) {
  const fs::path dir = fresh_test_dir();
  const CliRun dump = run_cli("config --dump");
  ASSERT_EQ(dump.exit_code, 0) << dump.output;
  for (const char* line : {"  max_speed_mps: 0.5  # m/s, [0.05, 3]: ", "  radius_m: 0.1  # m, [0.05, 1]: ",
                           "      high: 4  # m, [0, 100]: ", "  backend: \"offline\"  # text: ",
                           "    inflation_m: 0.45  # m, [0, 3]: ", "#   perception.sogm.cell_m = 0.12 m"}) {
    EXPECT_NE(dump.output.find(line), std::string::npos) << line;
  }
  std::ofstream(dir / "dump.yaml") << dump.output;
  const CliRun check = run_cli("config --check " + (dir / "dump.yaml").string());
  EXPECT_EQ(check.exit_code, 0) << check.output;
  // Through a pipe, as the README shows it.
  const CliRun piped =
      run_cli("config --dump --set robot.max_speed_mps=0.3 | " + std::string(AHEAD_CLI) + " config --check -");
  EXPECT_EQ(piped.exit_code, 0) << piped.output;
  // A dump of a dump is the same text.
  const CliRun again = run_cli("config --dump --config " + (dir / "dump.yaml").string());
  EXPECT_EQ(again.output, dump.output);
  fs::remove_all(dir);
}

TEST(CliConfig, BadFilesAndSettingsExitTwoWithOneLine) {
  const fs::path dir = fresh_test_dir();
  std::ofstream(dir / "typo.yaml") << "robot:\n  max_speed: 0.3\n";
  std::ofstream(dir / "range.yaml") << "robot:\n  max_speed_mps: 30\n";
  std::ofstream(dir / "broken.yaml") << "robot: {max_speed_mps: 0.3\n";
  struct Case {
    std::string args, expect;
  };
  const Case cases[] = {
      {"config --check " + (dir / "typo.yaml").string(),
       "typo.yaml:2: robot.max_speed: unknown key (did you mean robot.max_speed_mps?)"},
      {"config --check " + (dir / "range.yaml").string(), "range.yaml:2: robot.max_speed_mps: 30 is out of range"},
      {"config --check " + (dir / "broken.yaml").string(), "broken.yaml:"},
      {"config --check " + (dir / "missing.yaml").string(), "missing.yaml: cannot read"},
      {"config --dump --set camera.views=24", "exceeds the fixed capacity 12"},
      {"config", "give --dump or --check"},
      {"episode --scenario empty_corridor --config " + (dir / "typo.yaml").string(),
       "did you mean robot.max_speed_mps"},
      {"episode --scenario empty_corridor --set sim.route_hint=perhaps", "expects true or false"},
      {"episode --scenario empty_corridor --brain-latency 99",
       "--brain-latency 99: planning.latency.brain_s: 99 is out of range"},
      {"episode --scenario empty_corridor --brain-images maybe", "--brain-images: maybe not in {on,off}"},
      {"episode --scenario empty_corridor --set planning.llm.brain_image_px=8",
       "planning.llm.brain_image_px: 8 is out of range"},
      {"eval --episodes builtin --set robot.radius=0.2 --out " + (dir / "out").string(), "did you mean robot.radius_m"},
  };
  for (const Case& c : cases) {
    const CliRun r = run_cli(c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.expect), std::string::npos) << c.args << "\n" << r.output;
    EXPECT_EQ(r.output.find(" agents = "), std::string::npos) << "work started: " << c.args;
  }
  EXPECT_FALSE(fs::exists(dir / "out"));
  fs::remove_all(dir);
}

TEST(CliConfig, EveryCommandThatRunsTheControllerTakesTheConfiguration) {
  for (const char* command : {"episode --scenario empty_corridor", "eval --episodes builtin", "bench sim", "bench pra",
                              "bench perception --episodes builtin", "bench forecast --episodes builtin",
                              "bench waypoints --episodes builtin", "bench pra-quality --episodes builtin"}) {
    const CliRun r = run_cli(std::string(command) + " --set perception.tracker.gate=2");
    EXPECT_EQ(r.exit_code, 2) << command << "\n" << r.output;
    EXPECT_NE(r.output.find("did you mean perception.tracker.gate_m?"), std::string::npos) << command << "\n"
                                                                                           << r.output;
  }
}

TEST(CliConfig, MaxSpeedSettingMakesTheEpisodeSlower) {
  // The route follower drives the whole corridor at its cruise speed: 0.3 instead of 0.5
  // m/s shows almost fully; AHead's time also holds its waits for plans, so less of it.
  struct Case {
    std::string agent;
    double least_ratio;
  };
  for (const Case& c : {Case{"route-follower", 1.4}, Case{"ahead", 1.05}}) {
    const std::string run = "episode --scenario empty_corridor --agent " + c.agent;
    const CliRun normal = run_cli(run);
    const CliRun slow = run_cli(run + " --set robot.max_speed_mps=0.3");
    ASSERT_EQ(normal.exit_code, 0) << normal.output;
    ASSERT_EQ(slow.exit_code, 0) << slow.output;
    EXPECT_GT(episode_time_s(normal.output), 0.0) << normal.output;
    EXPECT_GT(episode_time_s(slow.output), c.least_ratio * episode_time_s(normal.output))
        << normal.output << slow.output;
  }
  // The same value from a file gives the same run.
  const fs::path dir = fresh_test_dir();
  std::ofstream(dir / "slow.yaml") << "robot:\n  max_speed_mps: 0.3\n";
  const std::string run = "episode --scenario empty_corridor --agent ahead";
  const CliRun from_file = run_cli(run + " --config " + (dir / "slow.yaml").string());
  const CliRun from_set = run_cli(run + " --set robot.max_speed_mps=0.3");
  EXPECT_EQ(from_file.output.substr(0, from_file.output.find(" ticks in ")),
            from_set.output.substr(0, from_set.output.find(" ticks in ")));
  fs::remove_all(dir);
}

TEST(CliConfig, EvalRecordsItsConfigurationAndMergeRefusesAnother) {
  const fs::path dir = fresh_test_dir();
  const std::string run = "eval --episodes builtin --sample 2 --agents route-follower --no-pictures";
  ASSERT_EQ(run_cli(run + " --shard 0/2 --out " + (dir / "a0").string()).exit_code, 0);
  ASSERT_EQ(run_cli(run + " --shard 1/2 --out " + (dir / "a1").string()).exit_code, 0);
  const CliRun slow = run_cli(run + " --shard 1/2 --set robot.max_speed_mps=0.3 --out " + (dir / "b1").string());
  ASSERT_EQ(slow.exit_code, 0) << slow.output;

  const std::string yaml = read_file(dir / "b1/config.yaml");
  EXPECT_NE(yaml.find("  max_speed_mps: 0.3  # m/s"), std::string::npos) << yaml;
  EXPECT_EQ(run_cli("config --check " + (dir / "b1/config.yaml").string()).exit_code, 0);
  const auto digest = [&](const char* shard) {
    return nlohmann::json::parse(read_file(dir / shard / "summary.json"))["config"]["config_digest"].get<std::string>();
  };
  EXPECT_EQ(digest("a0"), digest("a1"));
  EXPECT_NE(digest("a0"), digest("b1"));

  const CliRun mixed = run_cli("eval-merge " + (dir / "a0").string() + " " + (dir / "b1").string() + " --out " +
                               (dir / "mixed").string());
  EXPECT_EQ(mixed.exit_code, 2);
  EXPECT_NE(mixed.output.find("ran with another configuration"), std::string::npos) << mixed.output;
  EXPECT_FALSE(fs::exists(dir / "mixed/summary.json"));
  const CliRun merged = run_cli("eval-merge " + (dir / "a0").string() + " " + (dir / "a1").string() + " --out " +
                                (dir / "merged").string());
  ASSERT_EQ(merged.exit_code, 0) << merged.output;
  EXPECT_EQ(read_file(dir / "merged/config.yaml"), read_file(dir / "a0/config.yaml"));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace ahead::test
