// The timing gate's parse-and-compare logic on synthetic callgrind output and baselines.
#include <gtest/gtest.h>

#include "tests/timing/timing_gate.hpp"

namespace ahead::timing {
namespace {

// What valgrind 3.19 writes for the loop thread with --separate-threads=yes (abridged).
constexpr const char* kCallgrindOut =
    "# callgrind format\n"
    "version: 1\n"
    "creator: callgrind-3.19.0\n"
    "pid: 12020\n"
    "cmd:  ahead_timing_probe --stage perception --ticks 60\n"
    "part: 1\n"
    "thread: 1\n"
    "\n"
    "desc: I1 cache: \n"
    "positions: line\n"
    "events: Ir\n"
    "summary: 0\n"
    "\n"
    "fl=(1) /work/main/perception/depth_scan.cpp\n"
    "fn=(1) ahead::perception::DepthScan::process(ahead::hal::PanoramaFrame const&)\n"
    "52 1200\n"
    "\n"
    "totals: 516231197\n";

TEST(TimingGateCallgrindOutput, TheTotalsLineGivesTheInstructions) {
  uint64_t ir = 0;
  std::string error;
  ASSERT_TRUE(parse_callgrind_total(kCallgrindOut, ir, error)) << error;
  EXPECT_EQ(ir, 516231197u);
}

TEST(TimingGateCallgrindOutput, WithoutTotalsTheSummaryLineCountsAndTheFirstEventIsIr) {
  uint64_t ir = 0;
  std::string error;
  ASSERT_TRUE(parse_callgrind_total("events: Ir Dr\nsummary: 1234 99\n", ir, error)) << error;
  EXPECT_EQ(ir, 1234u);
}

TEST(TimingGateCallgrindOutput, NoCountIsAnError) {
  uint64_t ir = 0;
  std::string error;
  EXPECT_FALSE(parse_callgrind_total("events: Ir\nfn=main\n", ir, error));
  EXPECT_NE(error.find("totals"), std::string::npos);
  EXPECT_FALSE(parse_callgrind_total("totals: many\n", ir, error));
  EXPECT_NE(error.find("many"), std::string::npos);
  EXPECT_FALSE(parse_callgrind_total("", ir, error));
}

TEST(TimingGateBaseline, LinesCommentsAndBlankLines) {
  std::vector<BaselineEntry> entries;
  std::string error;
  ASSERT_TRUE(
      parse_baseline("# header\n\nperception 8603853   # 2025-12-18, GNU 12.2.0\n"
                     "  supervisor\t300\r\n",
                     entries, error))
      << error;
  ASSERT_EQ(entries.size(), 2u);
  EXPECT_EQ(entries[0].stage, "perception");
  EXPECT_DOUBLE_EQ(entries[0].instructions_per_tick, 8603853.0);
  EXPECT_EQ(entries[0].comment, "2025-12-18, GNU 12.2.0");
  EXPECT_EQ(entries[1].stage, "supervisor");
  EXPECT_DOUBLE_EQ(entries[1].instructions_per_tick, 300.0);
  EXPECT_EQ(entries[1].comment, "");
  EXPECT_EQ(find_baseline(entries, "supervisor"), &entries[1]);
  EXPECT_EQ(find_baseline(entries, "forecast"), nullptr);
}

TEST(TimingGateBaseline, MalformedLinesNameTheirLine) {
  std::vector<BaselineEntry> entries;
  std::string error;
  EXPECT_FALSE(parse_baseline("# x\nperception\n", entries, error));
  EXPECT_NE(error.find("line 2"), std::string::npos) << error;
  EXPECT_FALSE(parse_baseline("perception 12abc\n", entries, error));
  EXPECT_NE(error.find("line 1"), std::string::npos) << error;
  EXPECT_FALSE(parse_baseline("pra 0\n", entries, error));  // a count of zero cannot be a baseline
  EXPECT_FALSE(parse_baseline("pra 10\npra 11\n", entries, error));
  EXPECT_NE(error.find("twice"), std::string::npos) << error;
}

TEST(TimingGateBaseline, FormattedFileParsesBackAndUpdatesReplaceInPlace) {
  std::vector<BaselineEntry> entries = {{"perception", 8603853, "old"}, {"pra", 526253.5, ""}};
  set_baseline(entries, {"perception", 8700000, "new"});
  set_baseline(entries, {"supervisor", 300, "added"});
  ASSERT_EQ(entries.size(), 3u);
  EXPECT_EQ(entries[0].comment, "new");
  std::vector<BaselineEntry> parsed;
  std::string error;
  const std::string text = format_baseline(entries);
  EXPECT_NE(text.find("tools/update-timing-baseline"), std::string::npos);
  ASSERT_TRUE(parse_baseline(text, parsed, error)) << error << "\n" << text;
  ASSERT_EQ(parsed.size(), 3u);
  EXPECT_EQ(parsed[0].stage, "perception");
  EXPECT_DOUBLE_EQ(parsed[0].instructions_per_tick, 8700000);
  EXPECT_DOUBLE_EQ(parsed[1].instructions_per_tick, 526254);  // written as whole instructions
  EXPECT_EQ(parsed[2].comment, "added");
}

constexpr const char* kUpdate = "tools/update-timing-baseline pra";

TEST(TimingGateJudge, WithinTheToleranceEitherWayPasses) {
  for (double measured : {1029.0, 1030.0, 1000.0, 971.0, 970.0}) {
    const Judgement j = judge("pra", measured, 1000.0, 3.0, kUpdate);
    EXPECT_EQ(j.verdict, Verdict::kWithin) << measured;
    EXPECT_EQ(j.message.find(kUpdate), std::string::npos) << j.message;
  }
}

TEST(TimingGateJudge, MoreThanThreePercentSlowerFailsWithCountsPercentAndUpdateCommand) {
  const Judgement j = judge("pra", 1031.0, 1000.0, 3.0, kUpdate);
  EXPECT_EQ(j.verdict, Verdict::kSlower);
  EXPECT_NEAR(j.change_percent, 3.1, 1e-9);
  EXPECT_NE(j.message.find("1031 instructions per tick"), std::string::npos) << j.message;
  EXPECT_NE(j.message.find("baseline 1000"), std::string::npos) << j.message;
  EXPECT_NE(j.message.find("+3.10 %"), std::string::npos) << j.message;
  EXPECT_NE(j.message.find("FAILED"), std::string::npos) << j.message;
  EXPECT_NE(j.message.find(kUpdate), std::string::npos) << j.message;
}

TEST(TimingGateJudge, MoreThanThreePercentFasterPassesWithAReminderToUpdate) {
  const Judgement j = judge("pra", 950.0, 1000.0, 3.0, kUpdate);
  EXPECT_EQ(j.verdict, Verdict::kFaster);
  EXPECT_NEAR(j.change_percent, -5.0, 1e-9);
  EXPECT_NE(j.message.find("-5.00 %"), std::string::npos) << j.message;
  EXPECT_NE(j.message.find("update"), std::string::npos) << j.message;
  EXPECT_NE(j.message.find(kUpdate), std::string::npos) << j.message;
  EXPECT_EQ(j.message.find("FAILED"), std::string::npos) << j.message;
}

}  // namespace
}  // namespace ahead::timing
