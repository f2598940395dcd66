// The command line as a user runs it: help, version, bad input, bench executive JSON.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "tests/support/cli_runner.hpp"

namespace {

using ahead::test::CliRun;
using ahead::test::fresh_test_dir;
using ahead::test::run_cli;

TEST(Cli, HelpOnEverySubcommand) {
  for (const char* args : {"--help", "version --help", "bench --help", "bench executive --help"}) {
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

TEST(Cli, BenchExecutiveWritesTheDocumentedJson) {
  const auto dir = fresh_test_dir();
  const auto json_path = dir / "out.json";
  const CliRun r = run_cli("bench executive --period-ms 2 --ticks 100 --load-us 50 --priority 0 --json " +
                    json_path.string());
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

}  // namespace
