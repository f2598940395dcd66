// LogRing: the loop's fixed-size log records (order, arguments, level filter, drops when
// full) and the executive's overrun and cycle-slip records. Formatting is the drain's
// (tests/firmware/test_log_drain.cpp).
#include <gtest/gtest.h>

#include <cstring>
#include <string>

#include "rt/executive.hpp"
#include "rt/log_ring.hpp"

namespace ahead::rt {
namespace {

TEST(LogRing, RecordsArriveInOrderWithTheirArguments) {
  LogRing ring;
  EXPECT_TRUE(ring.push(LogLevel::kWarn, 50, "stage {} over budget: {:.1f} ms", "scan", 6.5));
  EXPECT_TRUE(ring.push(LogLevel::kInfo, 100, "skipped {}", uint64_t{3}));
  EXPECT_TRUE(ring.push(LogLevel::kError, 150, "no arguments"));
  LogRecord r;
  ASSERT_TRUE(ring.pop(r));
  EXPECT_EQ(r.level, LogLevel::kWarn);
  EXPECT_EQ(r.tick_ns, 50);
  EXPECT_STREQ(r.format, "stage {} over budget: {:.1f} ms");
  ASSERT_EQ(r.arg_count, 2);
  EXPECT_EQ(r.args[0].kind, LogArg::Kind::kText);
  EXPECT_STREQ(r.args[0].s, "scan");
  EXPECT_EQ(r.args[1].kind, LogArg::Kind::kReal);
  EXPECT_DOUBLE_EQ(r.args[1].d, 6.5);
  ASSERT_TRUE(ring.pop(r));
  EXPECT_EQ(r.tick_ns, 100);
  ASSERT_EQ(r.arg_count, 1);
  EXPECT_EQ(r.args[0].kind, LogArg::Kind::kInt);
  EXPECT_EQ(r.args[0].i, 3);
  ASSERT_TRUE(ring.pop(r));
  EXPECT_EQ(r.arg_count, 0);
  EXPECT_FALSE(ring.pop(r));
  EXPECT_EQ(ring.dropped(), 0u);
}

TEST(LogRing, RecordsBelowTheLevelAreNotPushedAndNotCountedAsDrops) {
  LogRing ring;  // default: info
  EXPECT_FALSE(ring.push(LogLevel::kDebug, 0, "debug"));
  ring.set_level(LogLevel::kTrace);
  EXPECT_TRUE(ring.push(LogLevel::kTrace, 0, "trace"));
  ring.set_level(LogLevel::kOff);
  EXPECT_FALSE(ring.push(LogLevel::kError, 0, "error"));
  EXPECT_FALSE(ring.push(LogLevel::kOff, 0, "never a level of a record"));
  EXPECT_EQ(ring.dropped(), 0u);
}

TEST(LogRing, AFullRingDropsAndCountsWithoutLosingTheOlderRecords) {
  LogRing ring;
  for (size_t i = 0; i < LogRing::kCapacity; ++i)
    EXPECT_TRUE(ring.push(LogLevel::kInfo, static_cast<int64_t>(i), "{}", i));
  EXPECT_FALSE(ring.push(LogLevel::kInfo, -1, "one too many"));
  EXPECT_FALSE(ring.push(LogLevel::kInfo, -2, "two too many"));
  EXPECT_EQ(ring.dropped(), 2u);
  LogRecord r;
  for (size_t i = 0; i < LogRing::kCapacity; ++i) {
    ASSERT_TRUE(ring.pop(r));
    EXPECT_EQ(r.tick_ns, static_cast<int64_t>(i));
  }
  EXPECT_FALSE(ring.pop(r));
  EXPECT_TRUE(ring.push(LogLevel::kInfo, 7, "room again"));
}

class AdvancingStage final : public Stage {
 public:
  AdvancingStage(SimulatedClock& clock, int64_t work_ns, uint64_t on_tick)
      : clock_(clock), work_ns_(work_ns), on_tick_(on_tick) {}
  void run(const TickInfo& tick) noexcept override {
    if (tick.tick == on_tick_) clock_.advance_ns(work_ns_);
  }

 private:
  SimulatedClock& clock_;
  int64_t work_ns_;
  uint64_t on_tick_;
};

TEST(LogRing, TheExecutiveLogsOverrunsAndCycleSlipsAtTheTickTime) {
  constexpr int64_t kPeriod = 50 * kNsPerMs;
  SimulatedClock clock(0);
  LogRing ring;
  Executive exec(clock);
  // Tick 1 computes for 2.5 periods: over its 10 ms budget, and the releases of ticks 2
  // and 3 are gone.
  AdvancingStage slow(clock, kPeriod * 5 / 2, 1);
  ASSERT_TRUE(exec.configure({.period_ns = kPeriod, .log = &ring}));
  ASSERT_TRUE(exec.add_stage({.name = "slow", .budget_ns = 10 * kNsPerMs}, slow));
  ASSERT_TRUE(exec.activate());
  exec.run_ticks(3);
  LogRecord r;
  ASSERT_TRUE(ring.pop(r));
  EXPECT_EQ(r.level, LogLevel::kWarn);
  EXPECT_EQ(r.tick_ns, kPeriod);  // tick 1's release
  EXPECT_NE(std::string(r.format).find("over budget"), std::string::npos);
  ASSERT_EQ(r.arg_count, 5);
  EXPECT_STREQ(r.args[0].s, "slow");
  EXPECT_EQ(r.args[1].i, 1);             // the stage's first miss
  EXPECT_DOUBLE_EQ(r.args[2].d, 125.0);  // ms
  EXPECT_DOUBLE_EQ(r.args[3].d, 10.0);
  EXPECT_STREQ(r.args[4].s, "result dropped");
  ASSERT_TRUE(ring.pop(r));
  EXPECT_NE(std::string(r.format).find("cycle slip"), std::string::npos);
  EXPECT_EQ(r.tick_ns, 4 * kPeriod);  // the release the loop resumed at
  ASSERT_EQ(r.arg_count, 1);
  EXPECT_EQ(r.args[0].i, 2);
  EXPECT_FALSE(ring.pop(r));
  EXPECT_EQ(exec.cycle_slips(), 2u);
  EXPECT_EQ(exec.total_misses(), 1u);
}

}  // namespace
}  // namespace ahead::rt
