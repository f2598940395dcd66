// The learned PRA on the command line: --pra on the commands that run the controller,
// the weights file's errors (refuse with exit 2 naming the file, or fall back and say
// so), the training samples of `ahead bench pra-dataset`, and the PRA bench.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "planning/pra_dataset.hpp"
#include "tests/support/cli_runner.hpp"

namespace ahead {
namespace {

using test::CliRun;
using test::fresh_test_dir;
using test::run_cli;

std::string read_text(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(CliPra, TheLearnedPraRunsAnEpisodeWithTheCommittedWeights) {
  const auto dir = fresh_test_dir();
  const CliRun r =
      run_cli("episode --scenario circle_crossing --agent ahead --pra learned --json " + (dir / "e.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json j = nlohmann::json::parse(read_text(dir / "e.json"));
  EXPECT_EQ(j["pra"], "learned");
  EXPECT_EQ(j["pra_non_finite_outputs"], 0);
  EXPECT_FALSE(j.contains("pra_fallback"));
  std::filesystem::remove_all(dir);
}

TEST(CliPra, BadWeightsRefuseWithExitTwoNamingTheFileOrFallBackAndSaySo) {
  const auto dir = fresh_test_dir();
  const std::string corrupt = (dir / "corrupt.bin").string();
  {
    std::ifstream good(AHEAD_SOURCE_DIR "/planning/weights/learned_pra.bin", std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(good)), std::istreambuf_iterator<char>());
    ASSERT_GT(bytes.size(), 1000u);
    bytes[bytes.size() / 2] = static_cast<char>(bytes[bytes.size() / 2] ^ 0x40);
    std::ofstream(corrupt, std::ios::binary) << bytes;
  }
  for (const std::string& weights : {corrupt, (dir / "missing.bin").string()}) {
    const std::string json = (dir / "refused.json").string();
    const CliRun refused = run_cli(
        "episode --scenario circle_crossing --agent ahead --pra learned --set "
        "planning.pra.weights=" +
        weights + " --json " + json);
    EXPECT_EQ(refused.exit_code, 2) << refused.output;
    EXPECT_NE(refused.output.find(weights), std::string::npos) << refused.output;
    EXPECT_FALSE(std::filesystem::exists(json)) << "nothing written";
  }
  const CliRun eval_refused = run_cli("eval --episodes builtin --agents ahead --pra learned --out " +
                                      (dir / "eval").string() + " --set planning.pra.weights=" + corrupt);
  EXPECT_EQ(eval_refused.exit_code, 2) << eval_refused.output;
  EXPECT_NE(eval_refused.output.find("CRC32 mismatch"), std::string::npos) << eval_refused.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "eval" / "summary.json"));

  const CliRun fallback =
      run_cli("episode --scenario circle_crossing --agent ahead --pra learned --set planning.pra.weights=" + corrupt +
              " --set planning.pra.on_weights_error=analytic --json " + (dir / "fallback.json").string());
  ASSERT_EQ(fallback.exit_code, 0) << fallback.output;
  EXPECT_NE(fallback.output.find("running the analytic PRA"), std::string::npos) << fallback.output;
  const nlohmann::json j = nlohmann::json::parse(read_text(dir / "fallback.json"));
  EXPECT_EQ(j["pra"], "analytic");
  EXPECT_NE(j["pra_fallback"].get<std::string>().find(corrupt), std::string::npos) << j.dump();
  std::filesystem::remove_all(dir);
}

TEST(CliPra, TheDatasetHoldsTheRunsInputsAndTheTruthsLabelsAndRefusesValidationSplits) {
  const auto dir = fresh_test_dir();
  const std::string out = (dir / "samples.bin").string();
  const CliRun refused = run_cli("bench pra-dataset --episodes ha-r2r-de:HA_val_seen.json --out " + out);
  EXPECT_EQ(refused.exit_code, 2) << refused.output;
  EXPECT_NE(refused.output.find("never a validation or test split"), std::string::npos) << refused.output;
  EXPECT_FALSE(std::filesystem::exists(out));

  const CliRun r = run_cli("bench pra-dataset --episodes scenarios:" AHEAD_SOURCE_DIR
                           "/scenarios/builtin/circle_crossing.yaml --out " +
                           out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::vector<planning::PraSample> samples;
  std::string error;
  ASSERT_TRUE(planning::read_pra_samples(out, false, samples, error)) << error;
  ASSERT_GT(samples.size(), 5u);
  size_t risky = 0, differ = 0, cells = 0;
  for (const planning::PraSample& s : samples) {
    ASSERT_FALSE(s.sogm.empty());
    for (size_t k = 0; k < s.inputs.size(); ++k) {
      // The query's analytic row is the analytic PRA's U on the stored SOGM: in [0, 1];
      // the label is the truth's, which the forecast does not always match.
      for (size_t l = 0; l < kKeypoints; ++l) {
        for (size_t j = 0; j < kSogmSteps; ++j) {
          const float analytic = s.inputs[k].query[l][5 + j];
          EXPECT_TRUE(analytic >= 0.0f && analytic <= 1.0f);
          differ += std::fabs(analytic - s.labels[k].U[l][j]) > 0.2f;
          ++cells;
        }
      }
      risky += s.labels[k].level > 0;
    }
  }
  EXPECT_GT(risky, 0u) << "people cross the circle: some labels are risky";
  EXPECT_GT(differ, 0u) << "labels from the true future, not the run's own forecast";
  EXPECT_LT(differ, cells / 2) << "... but of the same situation";
  std::filesystem::remove_all(dir);
}

TEST(CliPra, TheBenchTimesTheLearnedPraAndNeedsTorchForTheComparison) {
  const CliRun r = run_cli("bench pra --pra learned --iterations 300");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("learned PRA + compiler"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("GFLOP/s"), std::string::npos) << r.output;
  const CliRun analytic_vs = run_cli("bench pra --vs-libtorch --iterations 10");
  EXPECT_EQ(analytic_vs.exit_code, 2) << analytic_vs.output;
  EXPECT_NE(analytic_vs.output.find("add --pra learned"), std::string::npos) << analytic_vs.output;
#ifndef AHEAD_WITH_TORCH
  const CliRun no_torch = run_cli("bench pra --pra learned --vs-libtorch --iterations 10");
  EXPECT_EQ(no_torch.exit_code, 2) << no_torch.output;
  EXPECT_NE(no_torch.output.find("needs a build with LibTorch"), std::string::npos) << no_torch.output;
#endif
}

}  // namespace
}  // namespace ahead
