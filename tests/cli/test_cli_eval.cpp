// `ahead eval` and `ahead eval-merge` as a user runs them: the documented files, the
// summary agreeing with the per-episode records, identical results for any --jobs and
// for shards merged back (all but the host's compute-time figures), and bad input
// refused before any work starts.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "tests/support/cli_runner.hpp"
#include "tests/support/host_timing.hpp"

namespace ahead::test {
namespace {

namespace fs = std::filesystem;

std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<nlohmann::json> read_records(const fs::path& path) {
  std::vector<nlohmann::json> out;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) out.push_back(nlohmann::json::parse(line));
  return out;
}

// A small run: three built-in scenarios drawn with the seed, two agents.
const std::string kSmallRun = "eval --episodes builtin --sample 3 --agents reactive,ahead --no-pictures";

TEST(CliEval, WritesResultsSummaryTableAndPlotsThatAgree) {
  const fs::path dir = fresh_test_dir();
  const CliRun r = run_cli(
      "eval --episodes builtin --sample 2 --seed 3 --agents anticipatory,ahead-serial --jobs 2 --out " + dir.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* file : {"results.jsonl", "summary.json", "table.md", "metrics.png", "throughput.json",
                           "worst_anticipatory.png", "worst_ahead-serial.png"}) {
    EXPECT_TRUE(fs::exists(dir / file)) << file;
  }
  const std::vector<nlohmann::json> records = read_records(dir / "results.jsonl");
  ASSERT_EQ(records.size(), 4u);
  const nlohmann::json summary = nlohmann::json::parse(read_file(dir / "summary.json"));
  for (const std::string agent : {"anticipatory", "ahead-serial"}) {
    const nlohmann::json& s = summary.at("agents").at(agent);
    for (const char* key :
         {"episodes", "NE", "TCR", "CR", "SR", "TCR_h", "CR_h", "SR_h", "SPL", "min_human_dist", "intimate_frac",
          "personal_frac", "switches_per_min", "fallbacks", "deadline_misses", "failsafe_transitions"}) {
      EXPECT_TRUE(s.contains(key)) << agent << " " << key;
    }
    EXPECT_EQ(s.at("failsafe_transitions").get<int>(), 0) << "no fault, no failsafe transition";
    double successes = 0, ne = 0;
    int n = 0;
    for (const nlohmann::json& rec : records) {
      if (rec.at("agent") != agent) continue;
      ++n;
      successes += rec.at("success").get<bool>() ? 1.0 : 0.0;
      for (const char* key :
           {"failsafe_transitions", "late_commands", "invalid_commands", "hal_errors", "stale_answers"})
        EXPECT_EQ(rec.at(key).get<int>(), 0) << agent << " " << key;
      ne += rec.at("NE").get<double>();
    }
    EXPECT_EQ(s.at("episodes").get<int>(), n);
    EXPECT_DOUBLE_EQ(s.at("SR").get<double>(), successes / n);
    EXPECT_NEAR(s.at("NE").get<double>(), ne / n, 1e-4);  // the summary is rounded
  }
  const std::string table = read_file(dir / "table.md");
  EXPECT_NE(table.find("| Agent | NE"), std::string::npos) << table;
  EXPECT_NE(table.find("| anticipatory |"), std::string::npos) << table;
  EXPECT_NE(table.find("| ahead-serial |"), std::string::npos) << table;
  EXPECT_NE(r.output.find("| ahead-serial |"), std::string::npos) << "the table is printed";
  EXPECT_NE(r.output.find(" agents = 4 runs"), std::string::npos) << "the start line (the bad-input test looks for it)";
  const nlohmann::json throughput = nlohmann::json::parse(read_file(dir / "throughput.json"));
  EXPECT_GT(throughput.at("sim_s_per_core_s").get<double>(), 1.0);
  fs::remove_all(dir);
}

TEST(CliEval, SameSeedSameResultsForAnyJobsAndForMergedShards) {
  const fs::path dir = fresh_test_dir();
  auto run = [&](const std::string& name, const std::string& extra) {
    const CliRun r = run_cli(kSmallRun + " " + extra + " --out " + (dir / name).string());
    EXPECT_EQ(r.exit_code, 0) << extra << "\n" << r.output;
  };
  run("jobs1", "--seed 7 --jobs 1");
  run("jobs2", "--seed 7 --jobs 2");
  run("shard0", "--seed 7 --jobs 2 --shard 0/2");
  run("shard1", "--seed 7 --jobs 1 --shard 1/2");
  const CliRun merge = run_cli("eval-merge " + (dir / "shard1").string() + " " + (dir / "shard0").string() + " --out " +
                               (dir / "merged").string());
  ASSERT_EQ(merge.exit_code, 0) << merge.output;
  const std::string results = run_content((dir / "jobs1/results.jsonl").string()),
                    summary = run_content((dir / "jobs1/summary.json").string());
  const std::vector<nlohmann::json> records = read_records(dir / "jobs1/results.jsonl");
  ASSERT_EQ(records.size(), 6u);
  for (const nlohmann::json& r : records) {  // measured, on the monotonic clock, in lockstep too
    ASSERT_TRUE(r.contains("stage_worst_us")) << r.dump();
    EXPECT_GT(r.at("stage_worst_us").at("tick").get<double>(), 0.0) << r.dump();
    EXPECT_TRUE(r.at("stage_worst_us").contains("scan")) << r.dump();
  }
  EXPECT_EQ(results, run_content((dir / "jobs2/results.jsonl").string()));
  EXPECT_EQ(summary, run_content((dir / "jobs2/summary.json").string()));
  EXPECT_EQ(results, run_content((dir / "merged/results.jsonl").string()));
  EXPECT_EQ(summary, run_content((dir / "merged/summary.json").string()));
  EXPECT_NE(results, run_content((dir / "shard0/results.jsonl").string()));  // a shard is only part of the run

  // Another seed is another run.
  run("seed8", "--jobs 2 --seed 8");
  EXPECT_NE(results, run_content((dir / "seed8/results.jsonl").string()));
  fs::remove_all(dir);
}

TEST(CliEval, MergeRefusesMissingShardsAndShardsOfDifferentRuns) {
  const fs::path dir = fresh_test_dir();
  ASSERT_EQ(run_cli(kSmallRun + " --shard 0/2 --out " + (dir / "a0").string()).exit_code, 0);
  ASSERT_EQ(run_cli(kSmallRun + " --seed 9 --shard 1/2 --out " + (dir / "b1").string()).exit_code, 0);
  CliRun r = run_cli("eval-merge " + (dir / "a0").string() + " --out " + (dir / "m1").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("shard 1/2 is missing"), std::string::npos) << r.output;
  r = run_cli("eval-merge " + (dir / "a0").string() + " " + (dir / "b1").string() + " --out " + (dir / "m2").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("different run"), std::string::npos) << r.output;
  r = run_cli("eval-merge " + (dir / "nothing").string() + " --out " + (dir / "m3").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("nothing: no results.jsonl"), std::string::npos) << r.output;
  std::ofstream(dir / "a0/results.jsonl", std::ios::app) << "{\"agent\": \n";
  r = run_cli("eval-merge " + (dir / "a0").string() + " --out " + (dir / "m4").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("malformed JSON"), std::string::npos) << r.output;
  for (const char* m : {"m1", "m2", "m3", "m4"}) EXPECT_FALSE(fs::exists(dir / m / "summary.json")) << m;
  fs::remove_all(dir);
}

// --resume (the cluster scripts' reruns): a folder with this run's complete results is
// skipped; another run, or results cut short, run again.
TEST(CliEval, ResumeSkipsOnlyAFolderThatHoldsThisRunsCompleteResults) {
  const fs::path dir = fresh_test_dir();
  const std::string out = " --out " + (dir / "s0").string();
  ASSERT_EQ(run_cli(kSmallRun + " --shard 0/2 --resume" + out).exit_code, 0);
  const std::string results = run_content((dir / "s0/results.jsonl").string());
  CliRun r = run_cli(kSmallRun + " --shard 0/2 --resume" + out);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("already holds this run's"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find(" agents = "), std::string::npos) << "nothing ran:\n" << r.output;
  r = run_cli(kSmallRun + " --shard 1/2 --resume" + out);  // another shard: runs
  EXPECT_EQ(r.output.find("already holds this run's"), std::string::npos) << r.output;
  ASSERT_EQ(run_cli(kSmallRun + " --shard 0/2" + out).exit_code, 0);
  r = run_cli(kSmallRun + " --seed 9 --shard 0/2 --resume" + out);  // another run, as many runs: runs
  EXPECT_EQ(r.output.find("already holds this run's"), std::string::npos) << r.output;
  EXPECT_NE(run_content((dir / "s0/results.jsonl").string()), results);
  ASSERT_EQ(run_cli(kSmallRun + " --shard 0/2" + out).exit_code, 0);
  EXPECT_EQ(run_content((dir / "s0/results.jsonl").string()), results);
  // A results file cut short (a killed task) is not complete.
  std::string cut = results.substr(0, results.rfind('\n', results.size() - 2) + 1);
  std::ofstream(dir / "s0/results.jsonl", std::ios::trunc) << cut;
  r = run_cli(kSmallRun + " --shard 0/2 --resume" + out);
  EXPECT_EQ(r.output.find("already holds this run's"), std::string::npos) << r.output;
  EXPECT_EQ(run_content((dir / "s0/results.jsonl").string()), results);
  fs::remove_all(dir);
}

TEST(CliEval, RepeatRunsEachEpisodeWithItsOwnCrowdSeedAndTheOptionsAreRecorded) {
  const fs::path dir = fresh_test_dir();
  const CliRun r = run_cli(
      "eval --episodes builtin --sample 2 --repeat 2 --agents ahead --people-see-robot --depth-noise 0.01 "
      "--depth-dropout 0.02 --odometry-drift 0.001,0.01 --brain-images off --no-pictures --jobs 2 --out " +
      dir.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::vector<nlohmann::json> records = read_records(dir / "results.jsonl");
  ASSERT_EQ(records.size(), 4u);
  std::set<uint64_t> seeds;
  for (size_t i = 0; i < records.size(); ++i) {
    const std::string id = records[i].at("episode").get<std::string>();
    EXPECT_EQ(id.substr(id.size() - 2), i % 2 == 0 ? "#1" : "#2") << id;
    seeds.insert(records[i].at("seed").get<uint64_t>());
    // Every fallback has a reason, counted per reason.
    uint64_t by_reason = 0;
    for (const auto& [reason, count] : records[i].at("fallback_reasons").items()) by_reason += count.get<uint64_t>();
    EXPECT_EQ(by_reason, records[i].at("fallbacks").get<uint64_t>()) << id;
  }
  EXPECT_EQ(seeds.size(), 4u) << "each copy its own crowd seed";
  // The built-in scenarios' scripted people are not seeded: copy 2 moves their timing, so
  // a copy is another situation, not a duplicate that would narrow the intervals.
  for (size_t i = 0; i + 1 < records.size(); i += 2) {
    EXPECT_FALSE(records[i].at("time_s") == records[i + 1].at("time_s") &&
                 records[i].at("path_length_m") == records[i + 1].at("path_length_m") &&
                 records[i].at("min_human_dist_m") == records[i + 1].at("min_human_dist_m"))
        << records[i].at("episode") << " and its copy ran the same";
  }
  const nlohmann::json config = nlohmann::json::parse(read_file(dir / "summary.json")).at("config");
  EXPECT_EQ(config.at("repeat").get<int>(), 2);
  EXPECT_TRUE(config.at("people_see_robot").get<bool>());
  EXPECT_TRUE(config.at("route_hint").get<bool>());  // --no-route-hint would have said false
  EXPECT_FALSE(config.at("brain_images").get<bool>());
  EXPECT_EQ(config.at("brain_image_px").get<int>(), 224);
  EXPECT_DOUBLE_EQ(config.at("depth_noise_per_m").get<double>(), 0.01);
  EXPECT_DOUBLE_EQ(config.at("depth_dropout").get<double>(), 0.02);
  EXPECT_DOUBLE_EQ(config.at("odometry_yaw_bias_radps").get<double>(), 0.001);
  EXPECT_DOUBLE_EQ(config.at("odometry_scale_error").get<double>(), 0.01);
  const std::string table = read_file(dir / "table.md");
  EXPECT_NE(table.find("2 crowd seeds each, people see the robot, depth noise 0.01/m"), std::string::npos) << table;
  fs::remove_all(dir);
}

TEST(CliEval, ACrowdDensitySweepRunsTheSameEpisodesAtEachDensity) {
  const fs::path dir = fresh_test_dir();
  const CliRun r = run_cli(
      "eval --episodes ha-r2r-de:HA_val_seen.json --sample 2 --agents reactive --crowd-density 0,0.1 --no-pictures "
      "--out " +
      dir.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* file :
       {"density.json", "density.md", "density.png", "density-0/summary.json", "density-0.1/summary.json"}) {
    EXPECT_TRUE(fs::exists(dir / file)) << file;
  }
  const nlohmann::json sweep = nlohmann::json::parse(read_file(dir / "density.json"));
  ASSERT_EQ(sweep.size(), 2u);
  EXPECT_EQ(sweep[1].at("crowd_density_per_m2").get<double>(), 0.1);
  // The same episodes, more people at the higher density.
  const std::vector<nlohmann::json> sparse = read_records(dir / "density-0" / "results.jsonl"),
                                    dense = read_records(dir / "density-0.1" / "results.jsonl");
  ASSERT_EQ(sparse.size(), dense.size());
  for (size_t i = 0; i < sparse.size(); ++i) {
    EXPECT_EQ(sparse[i].at("episode"), dense[i].at("episode"));
    EXPECT_LT(sparse[i].at("people").get<int>(), dense[i].at("people").get<int>());
  }
  EXPECT_NE(read_file(dir / "density.md").find("| 0.1 | reactive |"), std::string::npos);
  fs::remove_all(dir);
}

TEST(CliEval, BadInputIsAClearErrorWithExitTwoBeforeAnyWork) {
  const fs::path dir = fresh_test_dir();
  const fs::path out = dir / "out";
  const fs::path bad_file = dir / "bad.json";
  std::ofstream(bad_file) << "[{\"scan\": ";
  struct Case {
    std::string args, expect;
  };
  const Case cases[] = {
      {"eval --agents reactive,teleporter", "unknown agent 'teleporter'"},
      {"eval --agents ,", "unknown agent ''"},
      {"eval --episodes nonsense:file", "expected builtin"},
      {"eval --episodes ha-r2r-de:HA_val_seen.json --data /nonexistent", "/nonexistent"},
      {"eval --episodes ha-r2r-de:" + bad_file.string(), bad_file.string()},
      {"eval --shard 2/2", "--shard"},
      {"eval --shard x", "--shard"},
      {"eval --jobs 0", "--jobs"},
      {"eval --sample -1", "--sample"},
      {"eval --backend teleport", "teleport"},
      {"eval --repeat 0", "--repeat"},
      {"eval --crowd-density 0.05", "built-in scenarios and scenario files have their own people"},
      {"eval --episodes ha-r2r-de:HA_val_seen.json --crowd-density 2", "outside [0, 1]"},
      {"eval --depth-noise 5", "sim.depth_noise.stddev_per_m"},
      {"eval --odometry-drift 0.001,x", "sim.odometry_drift.scale_error"},
      {"eval --no-route-hint", "follows the route hint and has no language model"},
      {"eval --set sim.route_hint=false --agents ahead", "the offline planner finds its way by the route hint"},
      {"eval --no-route-hint --backend openai --agents ahead,reactive", "agent 'reactive' follows the route hint"},
  };
  for (const Case& c : cases) {
    const CliRun r = run_cli(c.args + " --out " + out.string());
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.expect), std::string::npos) << c.args << "\n" << r.output;
    EXPECT_EQ(r.output.find(" agents = "), std::string::npos) << "work started: " << c.args << "\n" << r.output;
  }
  EXPECT_FALSE(fs::exists(out));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace ahead::test
