// The eval's statistics (tools/ahead/eval_stats.hpp, eval_report.hpp): bootstrap intervals
// that match the normal approximation where it holds, collapse where the data do not vary
// and are deterministic; the paired comparison counts and resamples episodes together.
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tools/ahead/eval_report.hpp"
#include "tools/ahead/eval_stats.hpp"

namespace ahead::cli {
namespace {

TEST(EvalStats, ABernoulliMeansIntervalMatchesTheNormalApproximation) {
  std::vector<double> outcomes(200, 0.0);
  for (size_t i = 0; i < 120; ++i) outcomes[i] = 1.0;  // SR 0.6 over 200 episodes
  const Interval i = bootstrap_mean_interval(outcomes, 1);
  const double half = 1.96 * std::sqrt(0.6 * 0.4 / 200.0);  // 0.068
  EXPECT_NEAR(i.low, 0.6 - half, 0.006);                    // a 90 % interval (0.545) would be outside
  EXPECT_NEAR(i.high, 0.6 + half, 0.006);
  EXPECT_TRUE(i.contains(0.6));
  // Eight episodes (the built-in suite) cannot tell 0.75 from 0.88.
  const Interval eight = bootstrap_mean_interval({1, 1, 1, 1, 1, 1, 0, 0}, 1);
  EXPECT_TRUE(eight.contains(0.75) && eight.contains(0.875) && eight.contains(0.5)) << eight.low << " " << eight.high;
}

TEST(EvalStats, IntervalsAreDeterministicAndCollapseWithoutVariation) {
  const std::vector<double> values = {0.3, 1.2, 2.5, 0.0, 4.1, 1.7, 0.9};
  const Interval a = bootstrap_mean_interval(values, 7), b = bootstrap_mean_interval(values, 7);
  EXPECT_EQ(a.low, b.low);
  EXPECT_EQ(a.high, b.high);
  const Interval ones = bootstrap_mean_interval(std::vector<double>(50, 1.0), 7);
  EXPECT_EQ(ones.low, 1.0);
  EXPECT_EQ(ones.high, 1.0);
  const Interval none = bootstrap_mean_interval({}, 7);
  EXPECT_EQ(none.low, 0.0);
  EXPECT_EQ(none.high, 0.0);
}

TEST(EvalStats, PairedIntervalsResampleEpisodesTogether) {
  // Two agents that differ on the same few episodes: paired, the difference is clear;
  // treated as independent samples of 0/1 it would not be.
  std::vector<double> a(100, 0.0), b(100, 0.0);
  for (size_t i = 0; i < 60; ++i) a[i] = b[i] = 1.0;
  for (size_t i = 60; i < 68; ++i) a[i] = 1.0;  // 8 episodes only a solved
  const Interval d = paired_difference_interval(a, b, 3);
  EXPECT_GT(d.low, 0.0) << d.low;
  EXPECT_LT(d.high, 0.16);
  const Interval same = paired_difference_interval(a, a, 3);
  EXPECT_EQ(same.low, 0.0);
  EXPECT_EQ(same.high, 0.0);
  const Interval ia = bootstrap_mean_interval(a, 3), ib = bootstrap_mean_interval(b, 3);
  EXPECT_LT(ia.low, ib.high) << "unpaired, the two SR intervals overlap";
}

// Exact binomial tail values (computed independently: 2 * sum C(n, i) / 2^n).
TEST(EvalStats, McNemarsExactPValue) {
  EXPECT_NEAR(mcnemar_exact_p(4, 0), 0.125, 1e-12);  // an interval can exclude 0 here
  EXPECT_NEAR(mcnemar_exact_p(17, 9), 0.16863754391670227, 1e-12);
  EXPECT_NEAR(mcnemar_exact_p(25, 7), 0.0021024015732109547, 1e-12);
  EXPECT_NEAR(mcnemar_exact_p(1, 4), 0.375, 1e-12);
  EXPECT_EQ(mcnemar_exact_p(13, 13), 1.0);
  EXPECT_EQ(mcnemar_exact_p(0, 0), 1.0);
}

nlohmann::json record(const std::string& agent, size_t episode, bool success, int human_collisions) {
  return {{"agent", agent},
          {"episode", "e" + std::to_string(episode)},
          {"episode_index", episode},
          {"success", success},
          {"success_h", success},
          {"collisions", human_collisions},
          {"collisions_human", human_collisions},
          {"NE", success ? 1.0 : 5.0},
          {"SPL", success ? 0.9 : 0.0},
          {"intimate_frac", 0.0},
          {"personal_frac", 0.0},
          {"wait_time_s", 0.0},
          {"min_human_dist_m", nullptr},
          {"time_s", 30.0}};
}

TEST(EvalStats, ThePairedComparisonCountsTheEpisodesOnlyOneAgentSolved) {
  std::vector<nlohmann::json> records;
  for (size_t e = 0; e < 40; ++e) {
    records.push_back(record("ahead", e, e < 30, 0));
    records.push_back(record("reactive", e, e < 26 || e == 35, e % 10 == 0 ? 1 : 0));
  }
  const nlohmann::json paired = compare_paired(records, {"reactive", "ahead"}, "ahead");
  ASSERT_TRUE(paired.contains("ahead vs reactive")) << paired.dump();
  const nlohmann::json& p = paired["ahead vs reactive"];
  EXPECT_EQ(p["episodes"].get<int>(), 40);
  EXPECT_EQ(p["only_ahead"].get<int>(), 4);  // episodes 26-29
  EXPECT_EQ(p["only_other"].get<int>(), 1);  // episode 35
  EXPECT_DOUBLE_EQ(p["SR_diff"].get<double>(), 3.0 / 40.0);
  EXPECT_DOUBLE_EQ(p["CR_h_diff"].get<double>(), -4.0 / 40.0);
  EXPECT_NEAR(p["SR_mcnemar_p"].get<double>(), 0.375, 1e-4);
  const nlohmann::json& ci = p["SR_diff_ci95"];
  EXPECT_LE(ci[0].get<double>(), 0.075);
  EXPECT_GE(ci[1].get<double>(), 0.075);
  EXPECT_TRUE(compare_paired(records, {"reactive"}, "ahead").empty()) << "no reference agent, no comparison";
  // The table says when an interval contains 0 (the pair is not separated).
  const std::string table = render_statistics(summarize(records, {"reactive", "ahead"}), paired, {"reactive", "ahead"});
  EXPECT_NE(table.find("| ahead vs reactive | 40 | 4 | 1 |"), std::string::npos) << table;
  EXPECT_NE(table.find("(0 inside)"), std::string::npos) << table;
  EXPECT_NE(table.find("| ahead | 0.6"), std::string::npos) << "SR 0.75 over 40: an interval from about 0.6\n" << table;
}

}  // namespace
}  // namespace ahead::cli
