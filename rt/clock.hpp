// Clock: the one source of time for the executive and everything it schedules.
// MonotonicClock is real time (clock_nanosleep with TIMER_ABSTIME); SimulatedClock
// advances only when the executive sleeps, so lockstep runs are independent of host
// load and bit-identical for a given seed.
#pragma once

#include <atomic>
#include <cstdint>

namespace ahead::rt {

class Clock {
 public:
  virtual ~Clock() = default;
  // Current time in ns on this clock's time line (monotonic, arbitrary epoch).
  virtual int64_t now_ns() const noexcept = 0;
  // Block until now_ns() >= deadline_ns (absolute); returns now_ns() at wake-up.
  virtual int64_t sleep_until_ns(int64_t deadline_ns) noexcept = 0;
  // True when time advances by itself (real time), false for lockstep simulation.
  virtual bool is_real_time() const noexcept = 0;
};

class MonotonicClock final : public Clock {
 public:
  int64_t now_ns() const noexcept override;
  int64_t sleep_until_ns(int64_t deadline_ns) noexcept override;
  bool is_real_time() const noexcept override { return true; }
};

// Lockstep clock: sleeping jumps straight to the deadline. Other threads may read it
// (planner latency model), so the time is an atomic.
class SimulatedClock final : public Clock {
 public:
  explicit SimulatedClock(int64_t start_ns = 0) : now_ns_(start_ns) {}
  int64_t now_ns() const noexcept override { return now_ns_.load(std::memory_order_acquire); }
  int64_t sleep_until_ns(int64_t deadline_ns) noexcept override;
  bool is_real_time() const noexcept override { return false; }
  // Models time spent computing (tests of overrun handling, fault injection).
  void advance_ns(int64_t delta_ns) noexcept;
  void reset_ns(int64_t now_ns) noexcept { now_ns_.store(now_ns, std::memory_order_release); }  // set-up time

 private:
  std::atomic<int64_t> now_ns_;
  static_assert(std::atomic<int64_t>::is_always_lock_free);
};

// Reads CLOCK_MONOTONIC directly (vDSO, no syscall): for measuring stage durations.
int64_t monotonic_now_ns() noexcept;

}  // namespace ahead::rt
