// LogDrain: the non-RT side of rt::LogRing. A thread that empties the ring every poll
// period, formats each record with fmt and writes it through spdlog, and reports the
// records the loop had to drop (ring full). It never blocks the loop (the ring is
// wait-free on both sides) and catches every exception (a bad format costs one line).
#pragma once

#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "rt/log_ring.hpp"

namespace spdlog {
class logger;
}

namespace ahead::firmware {

// The record's text: its format with its arguments (throws fmt::format_error on a bad
// format or argument count).
std::string format_log_record(const rt::LogRecord& record);

class LogDrain {
 public:
  LogDrain() = default;
  ~LogDrain() { stop(); }
  LogDrain(const LogDrain&) = delete;
  LogDrain& operator=(const LogDrain&) = delete;

  // Set-up: binds the ring, sets its level from the logger's, starts the thread. Every
  // line reads "<source> t=<tick s> s: <text>". logger: null = spdlog's default logger.
  void start(rt::LogRing& ring, std::string source, std::shared_ptr<spdlog::logger> logger = nullptr,
             int64_t poll_ns = 10'000'000);
  // Drains what is left, reports drops and joins. Idempotent.
  void stop();
  // Formats everything in the ring now; returns the number of records. On the drain
  // thread, or on the caller's when no thread runs (start() then stop(), or tests).
  size_t drain();

  uint64_t records() const { return records_; }  // formatted so far
  uint64_t drops_reported() const { return drops_reported_; }
  uint64_t format_errors() const { return format_errors_; }

 private:
  void run();

  rt::LogRing* ring_ = nullptr;
  std::string source_;
  std::shared_ptr<spdlog::logger> logger_;
  int64_t poll_ns_ = 0;
  std::thread thread_;
  std::mutex mutex_;        // the stop flag (never taken by the loop)
  std::mutex drain_mutex_;  // one consumer at a time: the thread, or stop()'s caller
  std::condition_variable wake_;
  bool stopping_ = false;
  uint64_t records_ = 0;
  uint64_t drops_reported_ = 0;
  uint64_t format_errors_ = 0;
};

}  // namespace ahead::firmware
