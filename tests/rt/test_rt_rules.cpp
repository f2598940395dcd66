// The rules of the real-time path, proven rather than promised: after activate(), the
// loop thread allocates nothing and takes no page faults. The counter itself is shown
// to work on a deliberately allocating stage.
#include <gtest/gtest.h>

#include <atomic>
#include <memory>
#include <thread>

#include "rt/executive.hpp"
#include "rt/fixed_string.hpp"
#include "rt/log_ring.hpp"
#include "rt/spsc_ring.hpp"
#include "rt/triple_buffer.hpp"
#include "rt/versioned_slot.hpp"
#include "tests/support/alloc_counter.hpp"

namespace ahead::rt {
namespace {

using test::allocation_counting_supported;
using test::HeapOps;
using test::start_counting_heap_ops;
using test::stop_counting_heap_ops;
using test::thread_minor_page_faults;

struct Telemetry {
  uint64_t tick;
  int64_t wake_ns;
  double value;
};
struct Command {
  uint64_t id;
  double setpoint[4];
};
struct Script {
  uint64_t context_id;
  uint32_t primitives[16];
};

// Stages that use every primitive of the kernel the way the real loop does.
class SensorStage final : public Stage {
 public:
  explicit SensorStage(TripleBuffer<Command>& input) : input_(input) {}
  void run(const TickInfo&) noexcept override {
    Command c{};
    if (input_.read(c)) latest_ = c.setpoint[0];
  }
  double latest_ = 0;

 private:
  TripleBuffer<Command>& input_;
};

class SelectorStage final : public Stage {
 public:
  explicit SelectorStage(SlotPool<Script, 5>& pool) : pool_(pool) {}
  void run(const TickInfo& tick) noexcept override {
    Script s{};
    if (pool_.try_read(tick.tick % 5, s) == SlotRead::kOk) selected_ = s.context_id;
    text_.clear();
    text_.appendf("tick %llu ctx %llu", static_cast<unsigned long long>(tick.tick),
                  static_cast<unsigned long long>(selected_));
  }
  uint64_t selected_ = 0;
  FixedString<63> text_;

 private:
  SlotPool<Script, 5>& pool_;
};

class TelemetryStage final : public Stage {
 public:
  explicit TelemetryStage(SpscRing<Telemetry, 256>& ring) : ring_(ring) {}
  void run(const TickInfo& tick) noexcept override { ring_.try_push({tick.tick, tick.wake_ns, 1.0}); }
  void commit() noexcept override { histogram_.record(42'000); }

 private:
  SpscRing<Telemetry, 256>& ring_;
  LatencyHistogram histogram_;
};

class AllocatingStage final : public Stage {
 public:
  void run(const TickInfo&) noexcept override { keep_ = std::make_unique<int>(1); }

 private:
  std::unique_ptr<int> keep_;
};

struct LoopResult {
  HeapOps heap_ops;
  long page_faults_after_warmup = -1;
  uint64_t ticks = 0;
};

// Runs the executive on its own thread on the real clock: 50 warm-up ticks, then
// `ticks` counted ones, while other threads feed the handoffs.
LoopResult run_loop(Stage* extra_stage, uint64_t ticks) {
  TripleBuffer<Command> commands;
  SlotPool<Script, 5> scripts;
  SpscRing<Telemetry, 256> telemetry;
  std::atomic<bool> stop{false};
  std::thread feeder([&] {
    uint64_t i = 0;
    Telemetry t{};
    while (!stop.load(std::memory_order_acquire)) {
      commands.write(Command{i, {static_cast<double>(i), 0, 0, 0}});
      scripts.write(i % 5, Script{i, {}});
      while (telemetry.try_pop(t)) {
      }
      ++i;
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  });

  LoopResult result;
  std::thread loop([&] {
    MonotonicClock clock;
    Executive exec(clock);
    SensorStage sensor(commands);
    SelectorStage selector(scripts);
    TelemetryStage telemetry_stage(telemetry);
    Status s = exec.configure({.period_ns = 1 * kNsPerMs});
    if (s) s = exec.add_stage({.name = "sensor", .budget_ns = 500 * kNsPerUs}, sensor);
    if (s) s = exec.add_stage({.name = "selector", .budget_ns = 500 * kNsPerUs, .divisor = 2}, selector);
    if (s) s = exec.add_stage({.name = "telemetry"}, telemetry_stage);
    if (s && extra_stage) s = exec.add_stage({.name = "extra"}, *extra_stage);
    RtSetupRequest request;
    request.fifo_priority = 0;  // do not compete with the test runner
    request.lock_memory = false;
    RtSetupReport report;
    if (s) s = exec.activate(&request, &report);
    EXPECT_TRUE(s) << s.message();
    if (!s) return;
    exec.run_ticks(50);  // warm-up: first touches of code and data
    const long faults_before = thread_minor_page_faults();
    start_counting_heap_ops();
    exec.run_ticks(ticks);
    result.heap_ops = stop_counting_heap_ops();
    result.page_faults_after_warmup = thread_minor_page_faults() - faults_before;
    result.ticks = exec.ticks_run() - 50;
    EXPECT_TRUE(exec.deactivate());
  });
  loop.join();
  stop.store(true, std::memory_order_release);
  feeder.join();
  return result;
}

TEST(RtRules, LoopAllocatesNothingAndTakesNoPageFaultsAfterActivate) {
  if (!allocation_counting_supported()) GTEST_SKIP() << "allocation counting needs the plain allocator (no sanitizer)";
  const LoopResult r = run_loop(nullptr, 1000);
  EXPECT_GE(r.ticks, 1000u);
  EXPECT_EQ(r.heap_ops.allocations, 0u);
  EXPECT_EQ(r.heap_ops.frees, 0u);
  EXPECT_EQ(r.page_faults_after_warmup, 0);
}

// Logs every tick (text, integer and real arguments) and overruns its budget every 10th
// tick, so that the executive logs too.
class LoggingStage final : public Stage {
 public:
  explicit LoggingStage(LogRing& log) : log_(log) {}
  void run(const TickInfo& tick) noexcept override {
    log_.push(LogLevel::kInfo, tick.release_ns, "tick {} of {} at {:.3f} s", tick.tick, "the loop",
              static_cast<double>(tick.release_ns) * 1e-9);
    if (tick.tick % 10 == 0) {
      const int64_t end = monotonic_now_ns() + 300 * kNsPerUs;  // past its 200 us budget
      while (monotonic_now_ns() < end) {
      }
    }
  }

 private:
  LogRing& log_;
};

TEST(RtRules, LoggingFromTheLoopAllocatesNothing) {
  if (!allocation_counting_supported()) GTEST_SKIP() << "allocation counting needs the plain allocator (no sanitizer)";
  LogRing log;
  std::atomic<bool> stop{false};
  std::atomic<uint64_t> drained{0};
  std::thread drain([&] {  // the consumer side only pops (formatting is the drain's, off the loop)
    LogRecord r;
    while (!stop.load(std::memory_order_acquire)) {
      while (log.pop(r)) drained.fetch_add(1, std::memory_order_relaxed);
      std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
    while (log.pop(r)) drained.fetch_add(1, std::memory_order_relaxed);
  });
  HeapOps ops;
  uint64_t misses = 0, ticks = 0;
  std::thread loop([&] {
    MonotonicClock clock;
    Executive exec(clock);
    LoggingStage stage(log);
    if (!exec.configure({.period_ns = 1 * kNsPerMs, .log = &log})) return;
    if (!exec.add_stage({.name = "logging", .budget_ns = 200 * kNsPerUs}, stage)) return;
    if (!exec.activate()) return;
    exec.run_ticks(20);  // warm-up
    start_counting_heap_ops();
    exec.run_ticks(500);
    ops = stop_counting_heap_ops();
    misses = exec.total_misses();
    ticks = exec.ticks_run();
    if (!exec.deactivate()) ticks = 0;
  });
  loop.join();
  stop.store(true, std::memory_order_release);
  drain.join();
  EXPECT_EQ(ticks, 520u);
  EXPECT_GE(misses, 40u);  // about every 10th tick: the executive's overrun records were pushed too
  EXPECT_EQ(ops.allocations, 0u);
  EXPECT_EQ(ops.frees, 0u);
  // Every record arrived or was counted as dropped: the stage's, and the executive's at
  // the 1st, 2nd, 4th ... miss (plus a cycle-slip record per late tick).
  uint64_t overrun_records = 0;
  for (uint64_t m = 1; m <= misses; m *= 2) ++overrun_records;
  EXPECT_GE(drained.load() + log.dropped(), ticks + overrun_records);
}

TEST(RtRules, CounterCatchesAnAllocatingStage) {
  if (!allocation_counting_supported()) GTEST_SKIP() << "allocation counting needs the plain allocator (no sanitizer)";
  AllocatingStage allocating;
  const LoopResult r = run_loop(&allocating, 200);
  EXPECT_GE(r.heap_ops.allocations, 200u);
  EXPECT_GE(r.heap_ops.frees, 200u);
}

TEST(RtRules, CounterSeesOrdinaryAllocationsOnThisThreadOnly) {
  if (!allocation_counting_supported()) GTEST_SKIP() << "allocation counting needs the plain allocator (no sanitizer)";
  static double* volatile sink = nullptr;  // keeps new/delete from being elided
  start_counting_heap_ops();
  sink = new double[16];
  delete[] sink;
  HeapOps ops = stop_counting_heap_ops();
  EXPECT_EQ(ops.allocations, 1u);
  EXPECT_EQ(ops.frees, 1u);

  start_counting_heap_ops();
  std::thread other([] {
    for (int i = 0; i < 1000; ++i) {
      sink = new double[4];
      delete[] sink;
    }
  });
  other.join();
  ops = stop_counting_heap_ops();
  EXPECT_LT(ops.allocations, 10u);  // the thread's own state, not its 1000 allocations
}

}  // namespace
}  // namespace ahead::rt
