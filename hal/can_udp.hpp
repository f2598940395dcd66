// UdpCanBus: hal::CanBus over UDP in cannelloni's wire format, so that cannelloni
// (github.com/mguentner/cannelloni) on the robot bridges its can0 to us:
//   robot:  cannelloni -I can0 -R <our address> -r <our LOCAL_PORT> -l <its port>
//   us:     udp:LOCAL_PORT:<robot address>:<its port>
// Format (cannelloni doc/udp_format.md, parser.cpp; version 2, big-endian throughout):
//   header  version u8 = 2 | op_code u8 = 0 (DATA) | seq_no u8 | count u16
//   frame   can_id u32 (with EFF/RTR/ERR flags) | len u8 (0x80: CAN FD, then flags u8)
//           | data[len], absent for remote (RTR) frames
// Set-up (open, connect_to, close) may allocate and block (name resolution happens
// there); send() and receive() are one non-blocking syscall at most and allocate nothing.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

#include "hal/can.hpp"
#include "hal/can_detail.hpp"
#include "rt/status.hpp"

struct addrinfo;

namespace ahead::hal {

// The pure codec (no I/O), used by UdpCanBus and by tests.
namespace cannelloni {

inline constexpr uint8_t kVersion = 2;          // CANNELLONI_FRAME_VERSION
inline constexpr uint8_t kOpData = 0;           // op_codes::DATA (ACK, NACK are not used over UDP)
inline constexpr size_t kHeaderBytes = 5;       // CANNELLONI_DATA_PACKET_BASE_SIZE
inline constexpr size_t kFrameBaseBytes = 5;    // CANNELLONI_FRAME_BASE_SIZE: can_id + len
inline constexpr uint8_t kCanFdLenFlag = 0x80;  // CANFD_FRAME, set in len
inline constexpr size_t kMaxClassicFrameBytes = kFrameBaseBytes + 8;

// Writes one DATA packet holding frames into out; returns its size, or 0 when it does
// not fit or a frame has dlc > 8.
size_t encode_packet(std::span<const CanFrame> frames, uint8_t seq_no, std::span<uint8_t> out) noexcept;

// Checks a whole datagram: version, op code, every frame complete, classic CAN only
// (dlc <= 8, no CAN FD), no bytes after the last frame. On success count holds the
// number of frames (0 is an empty packet, which cannelloni ignores too).
bool validate_packet(std::span<const uint8_t> datagram, uint16_t& count) noexcept;

// Reads the frame at offset of a datagram that validate_packet accepted; returns the
// offset of the next frame. Bytes past dlc, and all of a remote frame's, are zero.
size_t decode_frame(std::span<const uint8_t> datagram, size_t offset, CanFrame& out) noexcept;

}  // namespace cannelloni

class UdpCanBus final : public CanBus {
 public:
  // Largest datagram read whole (UDP's own limit), so that none is ever truncated.
  static constexpr size_t kMaxDatagramBytes = 65536;
  static constexpr int kMaxReadsPerReceive = 64;
  static constexpr size_t kControlBytes = 128;

  UdpCanBus() = default;
  ~UdpCanBus() override;
  UdpCanBus(const UdpCanBus&) = delete;
  UdpCanBus& operator=(const UdpCanBus&) = delete;

  // Binds a non-blocking UDP socket to the wildcard address (all interfaces, as
  // cannelloni does) on local_port (0: an ephemeral port, see local_port()) and
  // connects it to host:remote_port. Connected, the kernel delivers only datagrams from
  // that peer (address and port) and reports ICMP port unreachable (peer_unreachable()).
  // Filters run in software (rx_filtered). *error (if not null) says why on failure.
  rt::Status open(uint16_t local_port, const char* host, uint16_t remote_port, std::span<const CanFilter> filters,
                  std::string* error);
  // Points an open bus at another peer (set-up only; e.g. two buses on ephemeral ports
  // that learn each other's port after both are open).
  rt::Status connect_to(const char* host, uint16_t remote_port, std::string* error);
  void close() noexcept;
  bool is_open() const noexcept { return fd_ >= 0; }
  int fd() const noexcept { return fd_; }
  uint16_t local_port() const noexcept { return local_port_; }
  uint16_t remote_port() const noexcept { return remote_port_; }

  // true since a send or receive got ECONNREFUSED (nobody listens on the peer's port;
  // counted in tx_errors / rx_errors); false again once a datagram arrives from it.
  bool peer_unreachable() const noexcept { return peer_unreachable_; }

  // One datagram per frame (seq_no counts datagrams). deadline_ns is CLOCK_MONOTONIC.
  // Socket buffer full or deadline passed: kCapacity (only the former counts towards
  // consecutive_tx_drops); ECONNREFUSED: kIoError and peer_unreachable().
  rt::Status send(const CanFrame& frame, int64_t deadline_ns) noexcept override;
  // Returns the frames of a datagram one by one (the rest wait in the receive buffer).
  // Malformed datagrams count in rx_errors and yield nothing. Error frames (a peer may
  // forward them) update the statistics and bus-off. Stamp: the kernel's receive time
  // (SO_TIMESTAMPNS) on CLOCK_MONOTONIC, else the read time; shared by a datagram's frames.
  rt::Status receive(CanRxFrame& out) noexcept override;
  bool bus_off() const noexcept override { return bus_off_; }
  const CanBusStats& stats() const noexcept override { return stats_; }
  const char* name() const noexcept override { return name_.data(); }

 private:
  // Connects the socket to peer, the address that open() or connect_to() resolved.
  rt::Status connect_resolved(const addrinfo& peer, const char* host, uint16_t remote_port, std::string* error);

  int fd_ = -1;
  int family_ = 0;
  uint16_t local_port_ = 0;
  uint16_t remote_port_ = 0;
  bool peer_unreachable_ = false;
  bool bus_off_ = false;
  detail::KernelDropCounter kernel_drops_;  // SO_RXQ_OVFL -> rx_overflows
  uint8_t tx_seq_no_ = 0;
  CanFilterSet filters_;
  CanBusStats stats_;
  std::array<char, 96> name_{};

  // The datagram being handed out: rx_len_ bytes, next frame at rx_offset_, rx_left_
  // frames to go, all stamped rx_stamp_ns_. Members, so that receive() allocates nothing.
  size_t rx_len_ = 0;
  size_t rx_offset_ = 0;
  uint16_t rx_left_ = 0;
  int64_t rx_stamp_ns_ = 0;
  std::array<uint8_t, cannelloni::kHeaderBytes + cannelloni::kMaxClassicFrameBytes> tx_buf_{};
  alignas(8) std::array<char, kControlBytes> control_{};
  std::array<uint8_t, kMaxDatagramBytes> rx_buf_{};
};

}  // namespace ahead::hal
