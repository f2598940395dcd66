// candump's log format (can-utils `candump -L` / `candump -l`), which canplayer, log2asc,
// python-can (can.CanutilsLogReader) and Wireshark's importers read:
//   (1702839999.123456) can0 123#0102030405060708
//   (1702839999.123457) can0 12345678#R
// CLOCK_REALTIME seconds with 6 decimals (candump.c: "(%010llu.%06llu) "), the
// interface, then can-utils' snprintf_canframe (lib.c): uppercase hex, 3 digits for a
// standard id, 8 for an extended one (and for an error frame, which keeps CAN_ERR_FLAG),
// '#', then the payload as hex pairs, or 'R' and (when not 0) the dlc as one hex digit
// for a remote frame.
//
// CanLogRecorder writes such a log of a live bus: a CanBus decorator whose send() and
// receive() (the loop thread) only push into a lock-free ring; a writer thread (non-RT)
// drains it to the file every ~20 ms.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>

#include "hal/can.hpp"
#include "rt/spsc_ring.hpp"
#include "rt/status.hpp"

namespace ahead::hal {

// Enough for any classic CAN line with an interface name up to 15 characters.
inline constexpr size_t kCandumpLineMax = 80;

// Writes one log line (no newline, NUL-terminated) into out; returns its length, or 0
// when it does not fit in capacity (or dlc > 8). Times before 1970 are written as 0.
size_t format_candump_line(const CanFrame& frame, int64_t realtime_ns, const char* ifname, char* out,
                           size_t capacity) noexcept;

// Reads one line of candump -L (classic CAN; an optional " T"/" R" direction suffix of
// candump -x is accepted). false for CAN FD / XL frames and anything malformed.
// Fractions with 1 to 9 digits are read (candump -N... writes 9).
bool parse_candump_line(std::string_view line, CanFrame& frame, int64_t& realtime_ns, std::string& ifname);

class CanLogRecorder final : public CanBus {
 public:
  static constexpr size_t kRingCapacity = 4096;  // frames; ~4 s of a busy 1 Mbit/s bus
  static constexpr int64_t kDrainPeriodNs = 20'000'000;

  // inner must outlive this.
  explicit CanLogRecorder(CanBus& inner) : inner_(inner) {}
  ~CanLogRecorder() override { stop(); }
  CanLogRecorder(const CanLogRecorder&) = delete;
  CanLogRecorder& operator=(const CanLogRecorder&) = delete;

  // Set-up: creates/truncates path and starts the writer thread; lines name the bus
  // ifname_in_log (no spaces; e.g. "can0"). kInvalidArgument when already recording.
  rt::Status start(const std::string& path, const char* ifname_in_log, std::string* error);
  // Writes what is still queued and closes the file. Bounded (at most one ring's worth
  // of lines), idempotent; the destructor calls it. Not concurrently with start().
  void stop() noexcept;
  bool recording() const noexcept { return recording_.load(std::memory_order_relaxed); }

  // Frames that did not fit into the ring (not logged; the bus traffic is unaffected).
  uint64_t log_drops() const noexcept { return ring_.dropped(); }
  uint64_t lines_written() const noexcept { return lines_written_.load(std::memory_order_relaxed); }
  uint64_t write_errors() const noexcept { return write_errors_.load(std::memory_order_relaxed); }

  // Forwarded to inner; a frame sent successfully or received is queued for the log
  // (stamped CLOCK_REALTIME now for a sent frame; a received one keeps its receive
  // stamp, moved from CLOCK_MONOTONIC to CLOCK_REALTIME). send() and receive() are the
  // ring's single producer: call them from one thread (the loop).
  rt::Status send(const CanFrame& frame, int64_t deadline_ns) noexcept override;
  rt::Status receive(CanRxFrame& out) noexcept override;
  bool bus_off() const noexcept override { return inner_.bus_off(); }
  const CanBusStats& stats() const noexcept override { return inner_.stats(); }
  const char* name() const noexcept override { return inner_.name(); }

 private:
  struct Entry {
    CanFrame frame;
    int64_t realtime_ns = 0;
  };
  void writer_loop();
  void drain() noexcept;  // the consumer: the writer thread, or stop() after joining it

  CanBus& inner_;
  std::atomic<bool> recording_{false};
  std::atomic<uint64_t> lines_written_{0};
  std::atomic<uint64_t> write_errors_{0};
  std::FILE* file_ = nullptr;
  std::string ifname_;
  std::thread writer_;
  std::mutex wake_mutex_;  // writer thread and stop() only; never the loop thread
  std::condition_variable wake_;
  bool stop_requested_ = false;  // guarded by wake_mutex_
  rt::SpscRing<Entry, kRingCapacity> ring_;
};

}  // namespace ahead::hal
