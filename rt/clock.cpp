#include "rt/clock.hpp"

#include <cerrno>
#include <ctime>

#include "rt/time.hpp"

namespace ahead::rt {

int64_t monotonic_now_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * kNsPerS + ts.tv_nsec;
}

int64_t MonotonicClock::now_ns() const noexcept { return monotonic_now_ns(); }

int64_t MonotonicClock::sleep_until_ns(int64_t deadline_ns) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(deadline_ns / kNsPerS);
  ts.tv_nsec = static_cast<long>(deadline_ns % kNsPerS);
  // Absolute sleep: a signal or a late wake-up never shifts the schedule.
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
  return monotonic_now_ns();
}

int64_t SimulatedClock::sleep_until_ns(int64_t deadline_ns) noexcept {
  int64_t now = now_ns_.load(std::memory_order_relaxed);
  while (now < deadline_ns && !now_ns_.compare_exchange_weak(now, deadline_ns, std::memory_order_acq_rel)) {
  }
  return now_ns_.load(std::memory_order_acquire);
}

void SimulatedClock::advance_ns(int64_t delta_ns) noexcept {
  if (delta_ns > 0) now_ns_.fetch_add(delta_ns, std::memory_order_acq_rel);
}

}  // namespace ahead::rt
