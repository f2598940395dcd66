// `ahead scenario` and scenario files in `episode` and `eval`, as a user runs them: the
// shipped files and the documentation's example are valid, bad files are refused with
// file, line and field before anything runs, a picture is drawn the same every time,
// and scenario files mix with the built-in suite in one eval.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>

#include "tests/support/cli_runner.hpp"

namespace ahead::test {
namespace {

namespace fs = std::filesystem;
const fs::path kSource = AHEAD_SOURCE_DIR;

std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void write_file(const fs::path& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

TEST(CliScenario, ShippedFilesAndTheDocumentedExampleAreValid) {
  const CliRun r = run_cli("scenario --check " + (kSource / "scenarios/builtin").string() + " " +
                           (kSource / "scenarios/examples").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  size_t ok = 0;
  for (size_t at = r.output.find(": ok ("); at != std::string::npos; at = r.output.find(": ok (", at + 1)) ++ok;
  EXPECT_EQ(ok, 11u) << r.output;  // 8 built-in, 3 examples
  // The YAML block of docs/scenarios.md's "One example per behaviour".
  const std::string doc = read_file(kSource / "docs/scenarios.md");
  const size_t section = doc.find("## One example per behaviour");
  ASSERT_NE(section, std::string::npos);
  const size_t begin = doc.find("```yaml\n", section) + 8, end = doc.find("```", begin);
  const fs::path dir = fresh_test_dir();
  write_file(dir / "doc_example.yaml", doc.substr(begin, end - begin));
  const CliRun example = run_cli("scenario --check " + (dir / "doc_example.yaml").string());
  EXPECT_EQ(example.exit_code, 0) << example.output;
  for (const char* behaviour : {"scripted", "standing", "random_walk", "group", "flow"})
    EXPECT_NE(doc.find("behavior: " + std::string(behaviour), section), std::string::npos) << behaviour;
  fs::remove_all(dir);
}

TEST(CliScenario, BadFileIsRefusedWithFileLineAndFieldBeforeAnythingRuns) {
  const fs::path dir = fresh_test_dir();
  fs::create_directories(dir / "set");
  write_file(dir / "set/a_good.yaml", read_file(kSource / "scenarios/builtin/overtaking.yaml"));
  write_file(dir / "set/b_bad.yaml",
             "instruction: x\nfree: [{rect: [0, 0, 5, 5]}]\nrobot: {start: [1, 1]}\ngoal: [4, 4]\npeople:\n"
             "  - {behavior: standing, at: [2, 2], radius_m: 1.5}\n");
  const CliRun check = run_cli("scenario --check " + (dir / "set/b_bad.yaml").string());
  EXPECT_EQ(check.exit_code, 2);
  EXPECT_NE(check.output.find("b_bad.yaml:6: people[0].radius_m: 1.5 is outside [0.1, 1]"), std::string::npos)
      << check.output;
  // In an eval, the good file first: nothing runs, nothing is written.
  const CliRun eval = run_cli("eval --episodes scenarios:" + (dir / "set").string() + " --agents reactive --out " +
                              (dir / "out").string());
  EXPECT_EQ(eval.exit_code, 2) << eval.output;
  EXPECT_NE(eval.output.find("b_bad.yaml:6:"), std::string::npos) << eval.output;
  EXPECT_FALSE(fs::exists(dir / "out/results.jsonl"));
  const CliRun episode = run_cli("episode --scenario-file " + (dir / "set/b_bad.yaml").string());
  EXPECT_EQ(episode.exit_code, 2) << episode.output;
  EXPECT_EQ(run_cli("scenario --check " + (dir / "missing.yaml").string()).exit_code, 2);
  write_file(dir / "twice.yaml", "name: b_bad\n" + read_file(kSource / "scenarios/builtin/overtaking.yaml"));
  fs::remove(dir / "set/b_bad.yaml");
  fs::copy_file(dir / "twice.yaml", dir / "set/c_twice.yaml");
  write_file(dir / "set/d_twice.yaml", read_file(dir / "twice.yaml"));
  const CliRun twice =
      run_cli("eval --episodes scenarios:" + (dir / "set").string() + " --out " + (dir / "out").string());
  EXPECT_EQ(twice.exit_code, 2);
  EXPECT_NE(twice.output.find("scenario:b_bad comes twice"), std::string::npos) << twice.output;
  const CliRun density = run_cli("eval --episodes scenarios:" + (dir / "set/a_good.yaml").string() +
                                 " --crowd-density 0.1 --out " + (dir / "out").string());
  EXPECT_EQ(density.exit_code, 2);
  EXPECT_NE(density.output.find("Matterport"), std::string::npos) << density.output;
  fs::remove_all(dir);
}

TEST(CliScenario, RenderDrawsTheSamePictureEveryTimeAndPrintShowsABuiltinsFile) {
  const fs::path dir = fresh_test_dir();
  const std::string file = (kSource / "scenarios/examples/lift_lobby.yaml").string();
  ASSERT_EQ(run_cli("scenario --render " + file + " --out " + (dir / "a.png").string()).exit_code, 0);
  ASSERT_EQ(run_cli("scenario --render " + file + " --out " + (dir / "b.png").string()).exit_code, 0);
  const std::string a = read_file(dir / "a.png");
  EXPECT_GT(a.size(), 1000u);
  EXPECT_EQ(a, read_file(dir / "b.png"));
  EXPECT_EQ(run_cli("scenario --render " + file).exit_code, 2);  // no --out
  const CliRun print = run_cli("scenario --print doorway");
  EXPECT_EQ(print.exit_code, 0);
  EXPECT_EQ(print.output, read_file(kSource / "scenarios/builtin/doorway.yaml"));
  EXPECT_EQ(run_cli("scenario --print nowhere").exit_code, 2);
  fs::remove_all(dir);
}

TEST(CliScenario, EpisodeRunsAFileAndEvalMixesFilesWithTheBuiltinSuite) {
  const fs::path dir = fresh_test_dir();
  const CliRun episode =
      run_cli("episode --scenario-file " + (kSource / "scenarios/examples/door_queue.yaml").string() +
              " --agent ahead --set sim.episode_limit_s=10 --json " + (dir / "episode.json").string());
  ASSERT_EQ(episode.exit_code, 0) << episode.output;
  EXPECT_EQ(nlohmann::json::parse(read_file(dir / "episode.json")).at("episode"), "scenario:door_queue");
  const CliRun eval = run_cli("eval --episodes scenarios:" + (kSource / "scenarios/examples/lift_lobby.yaml").string() +
                              ",builtin --agents reactive --jobs 2 --no-pictures --out " + (dir / "eval").string());
  ASSERT_EQ(eval.exit_code, 0) << eval.output;
  std::ifstream results(dir / "eval/results.jsonl");
  std::set<std::string> episodes;
  for (std::string line; std::getline(results, line);)
    episodes.insert(nlohmann::json::parse(line).at("episode").get<std::string>());
  EXPECT_EQ(episodes.size(), 9u);
  EXPECT_TRUE(episodes.count("scenario:lift_lobby"));
  EXPECT_TRUE(episodes.count("builtin:dense_lobby"));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace ahead::test
