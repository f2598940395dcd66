// Internal to the CAN backends (hal/socketcan.cpp, hal/can_udp.cpp, hal/can_loopback.hpp,
// hal/candump_log.cpp): what they do the same way, in one place. Not an interface.
// Everything but set_error and enable_rx_stamps_and_drop_count (set-up) is for the
// real-time path: no allocation, no blocking.
#pragma once

#include <sys/types.h>

#include <cstddef>
#include <cstdint>
#include <string>

#include "hal/can.hpp"
#include "rt/clock.hpp"
#include "rt/status.hpp"

struct msghdr;

namespace ahead::hal::detail {

// Set-up only: *error = text when error is not null.
void set_error(std::string* error, const std::string& text);

// --- send ---------------------------------------------------------------------------

// The checks before a frame goes out: dlc <= 8 (else tx_errors, kInvalidArgument) and
// deadline_ns, on CLOCK_MONOTONIC as hal/can.hpp says, not passed (else tx_dropped,
// kCapacity; not a bus fault, so consecutive_tx_drops stays). ok: send it.
inline rt::Status check_send(const CanFrame& frame, int64_t deadline_ns, CanBusStats& stats) noexcept {
  if (frame.dlc > 8) {
    ++stats.tx_errors;
    return {rt::StatusCode::kInvalidArgument, "CAN frame dlc > 8"};
  }
  if (rt::monotonic_now_ns() > deadline_ns) {
    ++stats.tx_dropped;
    return {rt::StatusCode::kCapacity, "CAN send deadline passed; frame dropped"};
  }
  return rt::Status::ok();
}

// A frame handed to the driver / the network: counted, and the run of drops ends.
inline void count_tx_sent(CanBusStats& stats) noexcept {
  ++stats.tx_frames;
  stats.consecutive_tx_drops = 0;
}

// The driver's queue was full (ENOBUFS / EAGAIN, or a loopback peer's queue): dropped,
// and one more towards kCanTxDropsToFault.
inline void count_tx_queue_full(CanBusStats& stats) noexcept {
  ++stats.tx_dropped;
  ++stats.tx_enobufs;
  ++stats.consecutive_tx_drops;
}

enum class SendOutcome : uint8_t {
  kSent,       // the whole frame went (tx_frames)
  kQueueFull,  // ENOBUFS / EAGAIN / EWOULDBLOCK (tx_dropped, tx_enobufs, consecutive_tx_drops)
  kFailed,     // any other errno, or a short write (tx_errors); err says which
};
// Counts the result of one non-blocking send() of expected_bytes that returned sent
// (err: errno right after it) and says which case it was; the caller words the status.
SendOutcome account_send(ssize_t sent, size_t expected_bytes, int err, CanBusStats& stats) noexcept;

// --- receive ------------------------------------------------------------------------

// What every backend does with a frame it read, before handing it out: an error frame
// updates the statistics and bus-off (account_can_error_frame) and is consumed; a data
// frame clears bus-off (the bus carries traffic again), and is consumed, counted in
// rx_filtered, when filters (null: no software filter) rejects it. true: hand it out
// (the caller counts rx_frames when it does).
inline bool take_received_frame(const CanFrame& frame, const CanFilterSet* filters, CanBusStats& stats,
                                bool& bus_off) noexcept {
  if (frame.error()) {
    account_can_error_frame(frame, stats, bus_off);
    return false;
  }
  bus_off = false;
  if (filters != nullptr && !filters->accepts(frame)) {
    ++stats.rx_filtered;
    return false;
  }
  return true;
}

// recvmsg control space for what read_rx_ancillary reads (a timestamp and a drop
// count); the socket backends' buffers are at least this (checked in can_detail.cpp and
// by each backend).
inline constexpr size_t kRxControlBytes = 128;

struct RxAncillary {
  int64_t stamp_ns = 0;         // CLOCK_MONOTONIC; monotonic now when the kernel gave no stamp
  bool has_drop_count = false;  // SO_RXQ_OVFL present
  uint32_t drop_count = 0;      // the kernel's cumulative count of frames dropped on this socket
};
// Reads msg's control messages (SO_TIMESTAMPNS, SO_TIMESTAMP, SO_RXQ_OVFL). The kernel
// stamps on CLOCK_REALTIME; the stamp moves onto CLOCK_MONOTONIC by the offset between
// the two clocks sampled now (never later than now, should the wall clock have stepped).
RxAncillary read_rx_ancillary(const msghdr& msg) noexcept;
// CLOCK_REALTIME - CLOCK_MONOTONIC now, in ns.
int64_t realtime_minus_monotonic_ns() noexcept;
// Best effort (set-up): SO_TIMESTAMPNS, else SO_TIMESTAMP (without either, receive
// stamps are the read time), and SO_RXQ_OVFL (without it, rx_overflows stays 0).
void enable_rx_stamps_and_drop_count(int fd) noexcept;

// Turns the kernel's cumulative SO_RXQ_OVFL count into rx_overflows: adds what is new
// since the last datagram (modulo 2^32, as the kernel's counter wraps).
class KernelDropCounter {
 public:
  void account(const RxAncillary& ancillary, CanBusStats& stats) noexcept {
    if (!ancillary.has_drop_count) return;
    stats.rx_overflows += have_last_ ? static_cast<uint32_t>(ancillary.drop_count - last_) : ancillary.drop_count;
    last_ = ancillary.drop_count;
    have_last_ = true;
  }
  void reset() noexcept {
    have_last_ = false;
    last_ = 0;
  }

 private:
  bool have_last_ = false;  // last_ holds the last count seen
  uint32_t last_ = 0;
};

}  // namespace ahead::hal::detail
