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
#include "hal/can_detail.hpp"
#include "rt/status.hpp"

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
  detail::KernelDropCounter kernel_drops_;  // SO_RXQ_OVFL -> rx_overflows
  CanFilterSet filters_;
  CanBusStats stats_;
  std::array<char, 40> name_{};
  // recvmsg's control buffer, a member so that receive() allocates nothing.
  alignas(8) std::array<char, kControlBytes> control_{};
};

}  // namespace ahead::hal
