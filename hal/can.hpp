// hal::CanBus: one CAN 2.0 bus, modelled on ArduPilot's AP_HAL::CANIface. Every call is
// non-blocking (the control loop calls them): send() either hands the frame to the
// driver before its deadline or drops it and counts why, never queueing a stale frame;
// receive() returns the oldest received frame with its receive time on CLOCK_MONOTONIC.
// Backends: SocketCAN (hal/socketcan.hpp), CAN over UDP in cannelloni's wire format
// (hal/can_udp.hpp), an in-process loopback pair (hal/can_loopback.hpp).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "rt/status.hpp"

namespace ahead::hal {

struct CanFrame {
  // Identifier and flags, laid out as Linux's can_frame.can_id (so SocketCAN copies it).
  static constexpr uint32_t kExtendedFlag = 0x80000000u;  // 29-bit identifier
  static constexpr uint32_t kRemoteFlag = 0x40000000u;    // remote transmission request
  static constexpr uint32_t kErrorFlag = 0x20000000u;     // an error frame (SocketCAN only)
  static constexpr uint32_t kStandardMask = 0x000007FFu;
  static constexpr uint32_t kExtendedMask = 0x1FFFFFFFu;

  uint32_t id = 0;  // identifier | flags
  uint8_t dlc = 0;  // 0..8 data bytes
  std::array<uint8_t, 8> data{};

  uint32_t identifier() const { return id & ((id & kExtendedFlag) ? kExtendedMask : kStandardMask); }
  bool extended() const { return (id & kExtendedFlag) != 0; }
  bool remote() const { return (id & kRemoteFlag) != 0; }
  bool error() const { return (id & kErrorFlag) != 0; }
  bool operator==(const CanFrame&) const = default;
};

struct CanRxFrame {
  CanFrame frame;
  int64_t stamp_ns = 0;  // receive time, CLOCK_MONOTONIC (the kernel's stamp where it gives one)
};

// Counters since open(); all monotonic.
struct CanBusStats {
  uint64_t tx_frames = 0;       // handed to the driver / the network
  uint64_t rx_frames = 0;       // data frames returned by receive()
  uint64_t tx_dropped = 0;      // not sent: the driver's queue was full (ENOBUFS/EAGAIN) or deadline passed
                                // (sim::LossyCanBus: also frames its simulated loss threw away)
  uint64_t tx_enobufs = 0;      // ... of them: the driver said ENOBUFS / EAGAIN
  uint64_t tx_errors = 0;       // the OS refused for another reason (errno)
  uint64_t rx_errors = 0;       // reads that failed, malformed datagrams
  uint64_t rx_filtered = 0;     // frames received that no filter accepted (software filter)
  uint64_t rx_overflows = 0;    // frames the kernel dropped because our receive queue was full (SO_RXQ_OVFL)
  uint64_t error_frames = 0;    // error frames from the controller (bus-off, passive, ack, tx timeout)
  uint64_t bus_off_events = 0;  // transitions into bus-off
  uint32_t consecutive_tx_drops = 0;
  uint64_t rx_lost = 0;  // received frames thrown away by simulated loss (sim::LossyCanBus)
};

class CanBus {
 public:
  virtual ~CanBus() = default;
  // Queues one frame unless deadline_ns (CLOCK_MONOTONIC) has passed or the driver's
  // queue is full: then it is dropped and counted (kCapacity), never retried later.
  virtual rt::Status send(const CanFrame& frame, int64_t deadline_ns) noexcept = 0;
  // The oldest received data frame (error frames update the statistics and the bus
  // state instead); kUnavailable when none is waiting.
  virtual rt::Status receive(CanRxFrame& out) noexcept = 0;
  // true while the controller reports bus-off (cleared by the next frame received).
  virtual bool bus_off() const noexcept = 0;
  virtual const CanBusStats& stats() const noexcept = 0;
  // The bus's name for logs ("can0", "udp:20000->127.0.0.1:20001", "loopback").
  virtual const char* name() const noexcept = 0;
};

// Accept rule for receive(): (frame.id & mask) == (id & mask), SocketCAN's CAN_RAW_FILTER.
struct CanFilter {
  uint32_t id = 0;
  uint32_t mask = 0;
};
inline constexpr int kMaxCanFilters = 8;

// A backend's copy of its filters, for the software filter (fixed capacity, no
// allocation). No filters accept every frame, as an unfiltered SocketCAN socket does.
class CanFilterSet {
 public:
  // false (and no change) when there are more than kMaxCanFilters.
  bool assign(std::span<const CanFilter> filters) noexcept {
    if (filters.size() > static_cast<size_t>(kMaxCanFilters)) return false;
    count_ = 0;
    for (const CanFilter& f : filters) filters_[count_++] = f;
    return true;
  }
  bool accepts(const CanFrame& frame) const noexcept {
    if (count_ == 0) return true;
    for (size_t i = 0; i < count_; ++i) {
      if ((frame.id & filters_[i].mask) == (filters_[i].id & filters_[i].mask)) return true;
    }
    return false;
  }
  std::span<const CanFilter> filters() const noexcept { return {filters_.data(), count_}; }

 private:
  std::array<CanFilter, kMaxCanFilters> filters_{};
  size_t count_ = 0;
};

// Error classes in an error frame's id (SocketCAN's linux/can/error.h values, checked
// against the kernel header in hal/socketcan.cpp). Only the ones the backends act on.
inline constexpr uint32_t kCanErrTxTimeout = 0x001u;   // the driver timed out sending
inline constexpr uint32_t kCanErrController = 0x004u;  // controller state (data[1]): warning, passive...
inline constexpr uint32_t kCanErrNoAck = 0x020u;       // nobody acknowledged our frame
inline constexpr uint32_t kCanErrBusOff = 0x040u;
inline constexpr uint32_t kCanErrRestarted = 0x100u;  // the controller left bus-off

// What every backend does with an error frame: count it, and track bus-off (entered on
// kCanErrBusOff, counted once per transition; left on kCanErrRestarted).
inline void account_can_error_frame(const CanFrame& frame, CanBusStats& stats, bool& bus_off) noexcept {
  ++stats.error_frames;
  if ((frame.id & kCanErrBusOff) != 0) {
    if (!bus_off) ++stats.bus_off_events;
    bus_off = true;
  } else if ((frame.id & kCanErrRestarted) != 0) {
    bus_off = false;
  }
}

// Consecutive drops that a driver treats as a fault (the bus is not taking our frames).
inline constexpr uint32_t kCanTxDropsToFault = 5;

}  // namespace ahead::hal
