// Executive: the periodic scheduler of the real-time loop.
//
// Ticks are released on an absolute schedule, release(i) = start + i * period, by
// sleeping on a Clock (clock_nanosleep TIMER_ABSTIME in real time, a jump in lockstep
// simulation). Stages are registered once, in execution order, each with a budget and
// a rate-group divisor (runs on ticks where tick % divisor == phase). A stage computes
// in run() into a candidate and the executive then either commit()s it or, when run()
// took longer than the budget on the schedule clock, tells it on_overrun() to drop the
// result or keep the previous one. Stage time is also measured on a separate clock (the
// monotonic one in lockstep): a run over budget on either clock is a deadline miss, but
// only the schedule clock decides the policy, so lockstep runs stay deterministic. A
// tick that runs past the next release skips the releases already gone (counted as
// cycle slips) so the schedule never drifts. Overruns and slips are also pushed to the
// loop's log ring when one is configured (wait-free; a drain thread writes them).
//
// Lifecycle: configure() (allocates nothing after) -> add_stage()* -> activate() (RT
// setup on the calling thread) -> step()/run_*() -> deactivate().
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>

#include "rt/clock.hpp"
#include "rt/latency_histogram.hpp"
#include "rt/log_ring.hpp"
#include "rt/rt_setup.hpp"
#include "rt/running_stats.hpp"
#include "rt/status.hpp"
#include "rt/time.hpp"

namespace ahead::rt {

enum class OverrunPolicy : uint8_t {
  kDropResult,     // downstream sees "no result this tick"
  kReusePrevious,  // downstream keeps the last committed result
};

struct TickInfo {
  uint64_t tick = 0;       // index since activate()
  int64_t release_ns = 0;  // planned start of this tick
  int64_t wake_ns = 0;     // when the executive actually woke up
};

class Stage {
 public:
  virtual ~Stage() = default;
  virtual void run(const TickInfo& tick) noexcept = 0;  // compute into a private result
  virtual void commit() noexcept {}                     // within budget: publish it
  virtual void on_overrun(OverrunPolicy policy) noexcept { (void)policy; }
};

struct StageSpec {
  const char* name = "stage";  // static storage (a literal)
  int64_t budget_ns = 0;       // <= 0: no budget, never a miss
  uint32_t divisor = 1;        // rate group: every divisor-th tick ...
  uint32_t phase = 0;          // ... on ticks where tick % divisor == phase
  OverrunPolicy overrun = OverrunPolicy::kDropResult;
  bool grouped = false;  // counted in group_compute() (e.g. the perception stages)
  // The simulated HAL's work (world step, rendering) run on the loop thread: measured as
  // a stage but left out of tick_compute(), which is the controller's.
  bool simulator = false;
};

struct StageStats {
  uint64_t runs = 0;
  uint64_t misses = 0;       // runs past the budget on the measuring or the schedule clock
  uint64_t overruns = 0;     // runs past the budget on the schedule clock: result dropped or previous kept
  RunningStats time_ns;      // stage time (run() + commit()) on the measuring clock
  int64_t last_time_ns = 0;  // ... of its newest run, in tick last_tick
  uint64_t last_tick = 0;
  LatencyHistogram time_hist;
};

struct ExecutiveConfig {
  int64_t period_ns = 50 * kNsPerMs;
  // Clock that measures stage time for the statistics and the misses; null = the
  // schedule clock. In lockstep mode pass a MonotonicClock to see real compute time; the
  // overrun policy is always decided on the schedule clock, so lockstep runs stay
  // deterministic.
  const Clock* stage_timer = nullptr;
  // Budget overruns and cycle slips are also logged here (warn, stamped with the tick's
  // release time); null: counted only.
  LogRing* log = nullptr;
};

class Executive {
 public:
  static constexpr size_t kMaxStages = 16;

  explicit Executive(Clock& clock) noexcept : clock_(clock) {}

  Status configure(const ExecutiveConfig& config) noexcept;
  Status add_stage(const StageSpec& spec, Stage& stage) noexcept;
  // RT setup on the calling thread (null: none); the first tick is released now.
  Status activate(const RtSetupRequest* rt_request = nullptr, RtSetupReport* rt_report = nullptr) noexcept;
  // Sleeps until the next release and runs the stages due; false unless active.
  bool step() noexcept;
  void run_ticks(uint64_t ticks) noexcept;
  void run_until(const std::atomic<bool>& stop) noexcept;
  Status deactivate() noexcept;
  void reset_stats() noexcept;

  bool is_active() const noexcept { return state_ == State::kActive; }
  int64_t period_ns() const noexcept { return config_.period_ns; }
  uint64_t next_tick() const noexcept { return tick_; }
  int64_t next_release_ns() const noexcept { return start_ns_ + static_cast<int64_t>(tick_) * config_.period_ns; }
  uint64_t ticks_run() const noexcept { return ticks_run_; }
  uint64_t cycle_slips() const noexcept { return cycle_slips_; }  // releases skipped
  const LatencyHistogram& wakeup_latency() const noexcept { return wakeup_latency_; }
  // Sum of the stage times of each tick (on the measuring clock), of the controller's
  // stages (all but the simulator's) and of the grouped ones (ticks where one ran).
  const LatencyHistogram& tick_compute() const noexcept { return tick_compute_; }
  // Release to the end of the tick's last stage (the base command sent), on the schedule
  // clock: wake-up latency plus every stage. Meaningful in real time only.
  const LatencyHistogram& tick_response() const noexcept { return tick_response_; }
  const LatencyHistogram& group_compute() const noexcept { return group_compute_; }
  size_t stage_count() const noexcept { return stage_count_; }
  const StageSpec& stage_spec(size_t i) const noexcept { return stages_[i].spec; }
  const StageStats& stage_stats(size_t i) const noexcept { return stages_[i].stats; }
  uint64_t total_misses() const noexcept;
  uint64_t total_overruns() const noexcept;

 private:
  enum class State : uint8_t { kUnconfigured, kConfigured, kActive };
  struct Entry {
    StageSpec spec;
    Stage* stage = nullptr;
    StageStats stats;
  };

  Clock& clock_;
  ExecutiveConfig config_;
  State state_ = State::kUnconfigured;
  std::array<Entry, kMaxStages> stages_{};
  size_t stage_count_ = 0;
  int64_t start_ns_ = 0;
  uint64_t tick_ = 0;
  uint64_t ticks_run_ = 0;
  uint64_t cycle_slips_ = 0;
  LatencyHistogram wakeup_latency_;
  LatencyHistogram tick_compute_;
  LatencyHistogram tick_response_;
  LatencyHistogram group_compute_;
  RtSetupReport rt_report_;
};

}  // namespace ahead::rt
