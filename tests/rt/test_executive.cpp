// Executive on the simulated clock: exact absolute deadlines, no drift, overrun
// accounting and policies, rate-group divisors, lifecycle errors.
#include <gtest/gtest.h>

#include <vector>

#include "rt/executive.hpp"

namespace ahead::rt {
namespace {

constexpr int64_t kPeriod = 50 * kNsPerMs;

// Records what the executive tells it; optionally consumes simulated time.
class RecordingStage : public Stage {
 public:
  explicit RecordingStage(SimulatedClock* clock = nullptr) : clock_(clock) {}
  void run(const TickInfo& tick) noexcept override {
    ticks.push_back(tick);
    if (clock_ && work_for_tick) clock_->advance_ns(work_for_tick(tick.tick));
  }
  void commit() noexcept override { ++commits; }
  void on_overrun(OverrunPolicy policy) noexcept override {
    ++overruns;
    last_policy = policy;
  }
  std::vector<TickInfo> ticks;
  int commits = 0;
  int overruns = 0;
  OverrunPolicy last_policy = OverrunPolicy::kDropResult;
  int64_t (*work_for_tick)(uint64_t) = nullptr;

 private:
  SimulatedClock* clock_;
};

// Counts runs without storing anything (for long runs).
class CountingStage : public Stage {
 public:
  explicit CountingStage(SimulatedClock& clock, int64_t work_ns) : clock_(clock), work_ns_(work_ns) {}
  void run(const TickInfo& tick) noexcept override {
    ++runs;
    if (tick.release_ns != expected_release) ++schedule_errors;
    if (tick.wake_ns != tick.release_ns) ++schedule_errors;
    expected_release += kPeriod;
    clock_.advance_ns(work_ns_);
  }
  uint64_t runs = 0;
  uint64_t schedule_errors = 0;
  int64_t expected_release = 0;

 private:
  SimulatedClock& clock_;
  int64_t work_ns_;
};

TEST(Executive, ReleasesTicksOnExactAbsoluteDeadlines) {
  SimulatedClock clock(1'000);
  Executive exec(clock);
  RecordingStage stage;
  ASSERT_TRUE(exec.configure({.period_ns = kPeriod}));
  ASSERT_TRUE(exec.add_stage({.name = "rec"}, stage));
  ASSERT_TRUE(exec.activate());
  exec.run_ticks(5);
  ASSERT_EQ(stage.ticks.size(), 5u);
  for (uint64_t i = 0; i < 5; ++i) {
    EXPECT_EQ(stage.ticks[i].tick, i);
    EXPECT_EQ(stage.ticks[i].release_ns, 1'000 + static_cast<int64_t>(i) * kPeriod);
    EXPECT_EQ(stage.ticks[i].wake_ns, stage.ticks[i].release_ns);
  }
  EXPECT_EQ(exec.wakeup_latency().max_ns(), 0);
  EXPECT_EQ(stage.commits, 5);
}

TEST(Executive, NoDriftOverAMillionTicksWithWorkInEachTick) {
  SimulatedClock clock(0);
  Executive exec(clock);
  CountingStage stage(clock, kPeriod * 3 / 10);  // 30 % of the period spent computing
  ASSERT_TRUE(exec.configure({.period_ns = kPeriod}));
  ASSERT_TRUE(exec.add_stage({.name = "work", .budget_ns = kPeriod / 2}, stage));
  ASSERT_TRUE(exec.activate());
  constexpr uint64_t kTicks = 1'000'000;
  exec.run_ticks(kTicks);
  EXPECT_EQ(stage.runs, kTicks);
  EXPECT_EQ(stage.schedule_errors, 0u);
  EXPECT_EQ(exec.next_release_ns(), static_cast<int64_t>(kTicks) * kPeriod);
  EXPECT_EQ(clock.now_ns(), static_cast<int64_t>(kTicks - 1) * kPeriod + kPeriod * 3 / 10);
  EXPECT_EQ(exec.cycle_slips(), 0u);
  EXPECT_EQ(exec.total_misses(), 0u);
}

TEST(Executive, CountsBudgetOverrunsAndAppliesThePolicy) {
  SimulatedClock clock(0);
  Executive exec(clock);
  RecordingStage late(&clock);
  late.work_for_tick = [](uint64_t tick) -> int64_t { return tick % 3 == 2 ? 12 * kNsPerMs : 2 * kNsPerMs; };
  RecordingStage after;
  ASSERT_TRUE(exec.configure({.period_ns = kPeriod}));
  ASSERT_TRUE(
      exec.add_stage({.name = "late", .budget_ns = 10 * kNsPerMs, .overrun = OverrunPolicy::kReusePrevious}, late));
  ASSERT_TRUE(exec.add_stage({.name = "after"}, after));
  ASSERT_TRUE(exec.activate());
  exec.run_ticks(9);
  EXPECT_EQ(exec.stage_stats(0).runs, 9u);
  EXPECT_EQ(exec.stage_stats(0).misses, 3u);  // ticks 2, 5, 8
  EXPECT_EQ(exec.stage_stats(0).overruns, 3u);
  EXPECT_EQ(exec.total_overruns(), 3u);
  EXPECT_EQ(late.overruns, 3);
  EXPECT_EQ(late.commits, 6);
  EXPECT_EQ(late.last_policy, OverrunPolicy::kReusePrevious);
  EXPECT_EQ(after.commits, 9);  // a late stage does not stop the others
  EXPECT_EQ(exec.cycle_slips(), 0u);
  EXPECT_DOUBLE_EQ(exec.stage_stats(0).time_ns.max(), 12.0 * kNsPerMs);
}

TEST(Executive, TickPastTheNextReleaseSkipsGoneReleasesAndKeepsTheSchedule) {
  SimulatedClock clock(0);
  Executive exec(clock);
  RecordingStage stage(&clock);
  // Tick 1 computes for 2.5 periods: the releases of ticks 2 and 3 are gone.
  stage.work_for_tick = [](uint64_t tick) -> int64_t { return tick == 1 ? kPeriod * 5 / 2 : 0; };
  ASSERT_TRUE(exec.configure({.period_ns = kPeriod}));
  ASSERT_TRUE(exec.add_stage({.name = "slow", .budget_ns = kPeriod}, stage));
  ASSERT_TRUE(exec.activate());
  exec.run_ticks(4);
  ASSERT_EQ(stage.ticks.size(), 4u);
  EXPECT_EQ(stage.ticks[2].tick, 4u);
  EXPECT_EQ(stage.ticks[2].release_ns, 4 * kPeriod);
  EXPECT_EQ(stage.ticks[3].release_ns, 5 * kPeriod);
  EXPECT_EQ(exec.cycle_slips(), 2u);
  EXPECT_EQ(exec.total_misses(), 1u);
  EXPECT_EQ(exec.ticks_run(), 4u);
}

TEST(Executive, RateGroupDivisorsAndPhases) {
  SimulatedClock clock(0);
  Executive exec(clock);
  RecordingStage every, quarter, quarter_phase3;
  ASSERT_TRUE(exec.configure({.period_ns = kPeriod}));
  ASSERT_TRUE(exec.add_stage({.name = "every"}, every));
  ASSERT_TRUE(exec.add_stage({.name = "quarter", .divisor = 4}, quarter));
  ASSERT_TRUE(exec.add_stage({.name = "quarter3", .divisor = 4, .phase = 3}, quarter_phase3));
  ASSERT_TRUE(exec.activate());
  exec.run_ticks(100);
  EXPECT_EQ(every.ticks.size(), 100u);
  ASSERT_EQ(quarter.ticks.size(), 25u);
  ASSERT_EQ(quarter_phase3.ticks.size(), 25u);
  for (size_t i = 0; i < 25; ++i) {
    EXPECT_EQ(quarter.ticks[i].tick, 4 * i);
    EXPECT_EQ(quarter_phase3.ticks[i].tick, 4 * i + 3);
  }
}

TEST(Executive, LifecycleIsEnforced) {
  SimulatedClock clock(0);
  Executive exec(clock);
  RecordingStage stage;
  EXPECT_FALSE(exec.step());
  EXPECT_EQ(exec.add_stage({}, stage).code(), StatusCode::kInvalidArgument);
  EXPECT_FALSE(exec.configure({.period_ns = 0}));
  ASSERT_TRUE(exec.configure({.period_ns = kPeriod}));
  EXPECT_FALSE(exec.add_stage({.divisor = 0}, stage));
  EXPECT_FALSE(exec.add_stage({.divisor = 2, .phase = 2}, stage));
  ASSERT_TRUE(exec.add_stage({}, stage));
  for (size_t i = 1; i < Executive::kMaxStages; ++i) ASSERT_TRUE(exec.add_stage({}, stage));
  EXPECT_EQ(exec.add_stage({}, stage).code(), StatusCode::kCapacity);
  ASSERT_TRUE(exec.activate());
  EXPECT_FALSE(exec.add_stage({}, stage));
  EXPECT_FALSE(exec.configure({.period_ns = kPeriod}));
  EXPECT_TRUE(exec.step());
  ASSERT_TRUE(exec.deactivate());
  EXPECT_FALSE(exec.step());
  EXPECT_FALSE(exec.deactivate());
}

// Lockstep with a monotonic stage timer: compute past the budget on the timer is a
// deadline miss, but the result is still committed (the schedule clock saw no time
// pass), so what the loop does stays deterministic.
TEST(Executive, SeparateStageTimerCountsMissesWithoutChangingThePolicy) {
  SimulatedClock schedule(0);
  SimulatedClock timer(0);
  Executive exec(schedule);
  class TimerWork : public RecordingStage {
   public:
    explicit TimerWork(SimulatedClock& t) : t_(t) {}
    void run(const TickInfo& tick) noexcept override {
      RecordingStage::run(tick);
      t_.advance_ns(tick.tick == 1 ? 30 * kNsPerMs : 4 * kNsPerMs);
    }
    SimulatedClock& t_;
  } stage(timer);
  ASSERT_TRUE(exec.configure({.period_ns = kPeriod, .stage_timer = &timer}));
  ASSERT_TRUE(exec.add_stage({.name = "w", .budget_ns = 10 * kNsPerMs}, stage));
  ASSERT_TRUE(exec.activate());
  exec.run_ticks(3);
  EXPECT_EQ(exec.stage_stats(0).misses, 1u);  // tick 1, on the timer
  EXPECT_EQ(exec.stage_stats(0).overruns, 0u);
  EXPECT_EQ(stage.commits, 3);
  EXPECT_EQ(stage.overruns, 0);
  EXPECT_DOUBLE_EQ(exec.stage_stats(0).time_ns.max(), 30.0 * kNsPerMs);
}

TEST(Executive, RealClockKeepsAbsoluteSchedule) {
  MonotonicClock clock;
  Executive exec(clock);
  RecordingStage stage;
  ASSERT_TRUE(exec.configure({.period_ns = 2 * kNsPerMs}));
  ASSERT_TRUE(exec.add_stage({.name = "rec"}, stage));
  ASSERT_TRUE(exec.activate());
  exec.run_ticks(20);
  ASSERT_EQ(stage.ticks.size(), 20u);
  const int64_t start = stage.ticks[0].release_ns;
  for (size_t i = 0; i < stage.ticks.size(); ++i) {
    if (stage.ticks[i].tick != i) continue;  // a slip on a loaded host is allowed
    EXPECT_EQ(stage.ticks[i].release_ns, start + static_cast<int64_t>(i) * 2 * kNsPerMs);
    EXPECT_GE(stage.ticks[i].wake_ns, stage.ticks[i].release_ns);
  }
}

}  // namespace
}  // namespace ahead::rt
