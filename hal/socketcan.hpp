// SocketCanBus: hal::CanBus on a Linux SocketCAN raw socket (can0, vcan0), or on any
// datagram descriptor that carries 16-byte struct can_frame (tests inject one end of a
// socketpair). Set-up (open, adopt_fd, close) may allocate and block; send() and
// receive() are one non-blocking syscall each, allocate nothing and log nothing.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>

#include "hal/can.hpp"
#include "rt/status.hpp"

struct msghdr;

namespace ahead::hal {

class SocketCanBus final : public CanBus {
 public:
  SocketCanBus() = default;
  ~SocketCanBus() override;
  SocketCanBus(const SocketCanBus&) = delete;
  SocketCanBus& operator=(const SocketCanBus&) = delete;

  // Opens a raw CAN socket on ifname (which must exist and be up). Filters go to the
  // kernel (CAN_RAW_FILTER; none: every frame); error frames for bus-off, controller
  // state, missing ACK, tx timeout and restart are requested; receive stamps come from
  // the kernel (SO_TIMESTAMPNS) and kernel queue overflows are counted (SO_RXQ_OVFL).
  // On failure *error (if not null) says why in one line and the bus stays closed.
  rt::Status open(const char* ifname, std::span<const CanFilter> filters, std::string* error);

  // Takes ownership of fd (closed by close()/the destructor, also when this fails): a
  // datagram or seqpacket descriptor carrying struct can_frame. The CAN-specific options
  // are tried and may fail (an AF_UNIX socketpair); the filters then run in software
  // (counted in rx_filtered). The descriptor is made non-blocking.
  rt::Status adopt_fd(int fd, std::span<const CanFilter> filters, const char* name);

  void close() noexcept;
  bool is_open() const noexcept { return fd_ >= 0; }
  int fd() const noexcept { return fd_; }  // for poll() by a non-RT reader
  // true when the filters run here rather than in the kernel.
  bool software_filter() const noexcept { return software_filter_; }

  // deadline_ns is CLOCK_MONOTONIC. Queue full (ENOBUFS/EAGAIN) or deadline passed:
  // kCapacity, counted, frame dropped. Only a full queue counts towards
  // consecutive_tx_drops (the bus not taking frames); a late caller is not a bus fault.
  rt::Status send(const CanFrame& frame, int64_t deadline_ns) noexcept override;
  // Reads at most kMaxReadsPerReceive datagrams (error frames, filtered and malformed
  // ones are consumed on the way), so a flood cannot hold the loop; kUnavailable then.
  rt::Status receive(CanRxFrame& out) noexcept override;
  bool bus_off() const noexcept override { return bus_off_; }
  const CanBusStats& stats() const noexcept override { return stats_; }
  const char* name() const noexcept override { return name_.data(); }

  // true when this kernel can open PF_CAN sockets (tests skip otherwise).
  static bool kernel_has_can() noexcept;

  static constexpr int kMaxReadsPerReceive = 64;
  static constexpr size_t kControlBytes = 128;  // ancillary data: a timestamp and a drop count

 private:
  void set_name(const char* name) noexcept;

  int fd_ = -1;
  bool software_filter_ = false;
  bool bus_off_ = false;
  bool have_kernel_drops_ = false;  // kernel_drops_ holds the last SO_RXQ_OVFL count
  uint32_t kernel_drops_ = 0;
  CanFilterSet filters_;
  CanBusStats stats_;
  std::array<char, 40> name_{};
  // recvmsg's control buffer, a member so that receive() allocates nothing.
  alignas(8) std::array<char, kControlBytes> control_{};
};

namespace detail {

// Shared by the socket backends (SocketCAN, UDP).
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

}  // namespace detail

}  // namespace ahead::hal
