#include "hal/can_udp.hpp"

#include <netdb.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>

namespace ahead::hal {

static_assert(UdpCanBus::kControlBytes >= detail::kRxControlBytes);

namespace cannelloni {

namespace {

void put_u32_be(uint8_t* p, uint32_t v) {
  p[0] = static_cast<uint8_t>(v >> 24);
  p[1] = static_cast<uint8_t>(v >> 16);
  p[2] = static_cast<uint8_t>(v >> 8);
  p[3] = static_cast<uint8_t>(v);
}

uint32_t get_u32_be(const uint8_t* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | uint32_t{p[3]};
}

size_t payload_bytes(const CanFrame& f) { return f.remote() ? 0 : f.dlc; }

}  // namespace

size_t encode_packet(std::span<const CanFrame> frames, uint8_t seq_no, std::span<uint8_t> out) noexcept {
  if (frames.size() > 0xFFFF || out.size() < kHeaderBytes) return 0;
  size_t at = kHeaderBytes;
  for (const CanFrame& f : frames) {
    if (f.dlc > 8) return 0;
    const size_t payload = payload_bytes(f);
    if (at + kFrameBaseBytes + payload > out.size()) return 0;
    put_u32_be(&out[at], f.id);
    out[at + 4] = f.dlc;  // classic CAN: no kCanFdLenFlag, no flags byte
    std::memcpy(&out[at + kFrameBaseBytes], f.data.data(), payload);
    at += kFrameBaseBytes + payload;
  }
  out[0] = kVersion;
  out[1] = kOpData;
  out[2] = seq_no;
  out[3] = static_cast<uint8_t>(frames.size() >> 8);
  out[4] = static_cast<uint8_t>(frames.size());
  return at;
}

bool validate_packet(std::span<const uint8_t> datagram, uint16_t& count) noexcept {
  if (datagram.size() < kHeaderBytes || datagram[0] != kVersion || datagram[1] != kOpData) return false;
  const auto n = static_cast<uint16_t>((datagram[3] << 8) | datagram[4]);
  size_t at = kHeaderBytes;
  for (uint16_t i = 0; i < n; ++i) {
    if (at + kFrameBaseBytes > datagram.size()) return false;
    const uint32_t id = get_u32_be(&datagram[at]);
    const uint8_t len = datagram[at + 4];
    if ((len & kCanFdLenFlag) != 0 || len > 8) return false;  // CAN FD, or a classic dlc beyond 8
    const size_t payload = (id & CanFrame::kRemoteFlag) != 0 ? 0 : len;
    if (at + kFrameBaseBytes + payload > datagram.size()) return false;
    at += kFrameBaseBytes + payload;
  }
  if (at != datagram.size()) return false;  // more bytes than count frames: the count is wrong
  count = n;
  return true;
}

size_t decode_frame(std::span<const uint8_t> datagram, size_t offset, CanFrame& out) noexcept {
  out = CanFrame{};
  out.id = get_u32_be(&datagram[offset]);
  out.dlc = datagram[offset + 4];
  const size_t payload = payload_bytes(out);
  std::memcpy(out.data.data(), &datagram[offset + kFrameBaseBytes], payload);
  return offset + kFrameBaseBytes + payload;
}

}  // namespace cannelloni

namespace {

using detail::set_error;

struct AddrinfoFree {
  void operator()(addrinfo* a) const noexcept { freeaddrinfo(a); }
};
using Addrinfo = std::unique_ptr<addrinfo, AddrinfoFree>;

// Resolves host:port for a UDP socket of family (AF_UNSPEC: any); the first address.
// null with *gai_error set when it cannot.
Addrinfo resolve_udp(const char* host, uint16_t port, int family, int* gai_error) {
  addrinfo hints{};
  hints.ai_family = family;
  hints.ai_socktype = SOCK_DGRAM;
  hints.ai_protocol = IPPROTO_UDP;
  addrinfo* found = nullptr;
  const int gai = getaddrinfo(host, std::to_string(port).c_str(), &hints, &found);
  Addrinfo owned(found);
  *gai_error = gai;
  if (gai != 0 || owned == nullptr) return nullptr;
  return owned;
}

bool valid_peer(const char* host, uint16_t remote_port) {
  return host != nullptr && host[0] != '\0' && remote_port != 0;
}

}  // namespace

UdpCanBus::~UdpCanBus() { close(); }

void UdpCanBus::close() noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  family_ = 0;
  local_port_ = 0;
  remote_port_ = 0;
  peer_unreachable_ = false;
  bus_off_ = false;
  kernel_drops_.reset();
  rx_len_ = rx_offset_ = 0;
  rx_left_ = 0;
}

rt::Status UdpCanBus::open(uint16_t local_port, const char* host, uint16_t remote_port,
                           std::span<const CanFilter> filters, std::string* error) {
  close();
  stats_ = {};
  tx_seq_no_ = 0;
  if (!filters_.assign(filters)) {
    set_error(error, "CAN over UDP: more than " + std::to_string(kMaxCanFilters) + " filters");
    return {rt::StatusCode::kInvalidArgument, "too many CAN filters"};
  }
  if (!valid_peer(host, remote_port)) {
    set_error(error, "CAN over UDP: the peer needs a host and a port (1..65535)");
    return {rt::StatusCode::kInvalidArgument, "bad CAN over UDP peer"};
  }
  // Resolve first (once): the peer's address family decides the socket's, and the same
  // address is then connected to.
  int gai = 0;
  const Addrinfo peer = resolve_udp(host, remote_port, AF_UNSPEC, &gai);
  if (peer == nullptr) {
    set_error(error, std::string("CAN over UDP: cannot resolve '") + host + "': " + gai_strerror(gai));
    return {rt::StatusCode::kIoError, "cannot resolve CAN over UDP peer"};
  }
  const int family = peer->ai_family;

  const int fd = socket(family, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, IPPROTO_UDP);
  if (fd < 0) {
    set_error(error, std::string("CAN over UDP: socket: ") + std::strerror(errno));
    return {rt::StatusCode::kIoError, "cannot open a UDP socket"};
  }
  sockaddr_storage local{};
  socklen_t local_len = 0;
  if (family == AF_INET6) {
    auto* a = reinterpret_cast<sockaddr_in6*>(&local);
    a->sin6_family = AF_INET6;
    a->sin6_addr = in6addr_any;
    a->sin6_port = htons(local_port);
    local_len = sizeof(sockaddr_in6);
  } else {
    auto* a = reinterpret_cast<sockaddr_in*>(&local);
    a->sin_family = AF_INET;
    a->sin_addr.s_addr = htonl(INADDR_ANY);
    a->sin_port = htons(local_port);
    local_len = sizeof(sockaddr_in);
  }
  if (bind(fd, reinterpret_cast<const sockaddr*>(&local), local_len) != 0) {
    set_error(error,
              "CAN over UDP: cannot bind local port " + std::to_string(local_port) + ": " + std::strerror(errno));
    ::close(fd);
    return {rt::StatusCode::kIoError, "cannot bind the UDP port"};
  }
  local_len = sizeof local;
  if (getsockname(fd, reinterpret_cast<sockaddr*>(&local), &local_len) != 0) {
    set_error(error, std::string("CAN over UDP: getsockname: ") + std::strerror(errno));
    ::close(fd);
    return {rt::StatusCode::kIoError, "cannot read the UDP port"};
  }
  local_port_ = ntohs(family == AF_INET6 ? reinterpret_cast<const sockaddr_in6*>(&local)->sin6_port
                                         : reinterpret_cast<const sockaddr_in*>(&local)->sin_port);
  detail::enable_rx_stamps_and_drop_count(fd);
  fd_ = fd;
  family_ = family;
  const rt::Status connected = connect_resolved(*peer, host, remote_port, error);
  if (!connected) close();
  return connected;
}

rt::Status UdpCanBus::connect_to(const char* host, uint16_t remote_port, std::string* error) {
  if (fd_ < 0) {
    set_error(error, "CAN over UDP: connect_to before open");
    return {rt::StatusCode::kInvalidArgument, "CAN bus not open"};
  }
  if (!valid_peer(host, remote_port)) {
    set_error(error, "CAN over UDP: the peer needs a host and a port (1..65535)");
    return {rt::StatusCode::kInvalidArgument, "bad CAN over UDP peer"};
  }
  int gai = 0;
  const Addrinfo peer = resolve_udp(host, remote_port, family_, &gai);
  if (peer == nullptr) {
    set_error(error, std::string("CAN over UDP: cannot resolve '") + host +
                         "' for this socket's address family: " + gai_strerror(gai));
    return {rt::StatusCode::kIoError, "cannot resolve CAN over UDP peer"};
  }
  return connect_resolved(*peer, host, remote_port, error);
}

rt::Status UdpCanBus::connect_resolved(const addrinfo& peer, const char* host, uint16_t remote_port,
                                       std::string* error) {
  if (connect(fd_, peer.ai_addr, peer.ai_addrlen) != 0) {
    const int err = errno;
    set_error(error, std::string("CAN over UDP: connect to ") + host + ":" + std::to_string(remote_port) + ": " +
                         std::strerror(err));
    return {rt::StatusCode::kIoError, "cannot connect the UDP socket"};
  }
  remote_port_ = remote_port;
  peer_unreachable_ = false;
  rx_len_ = rx_offset_ = 0;
  rx_left_ = 0;
  std::snprintf(name_.data(), name_.size(), "udp:%u->%s:%u", unsigned{local_port_}, host, unsigned{remote_port});
  return rt::Status::ok();
}

rt::Status UdpCanBus::send(const CanFrame& frame, int64_t deadline_ns) noexcept {
  if (fd_ < 0) return {rt::StatusCode::kInvalidArgument, "CAN bus not open"};
  if (const rt::Status checked = detail::check_send(frame, deadline_ns, stats_); !checked) return checked;
  const size_t bytes = cannelloni::encode_packet({&frame, 1}, tx_seq_no_, tx_buf_);
  const ssize_t n = ::send(fd_, tx_buf_.data(), bytes, MSG_DONTWAIT | MSG_NOSIGNAL);
  const int err = errno;
  switch (detail::account_send(n, bytes, err, stats_)) {
    case detail::SendOutcome::kSent: ++tx_seq_no_; return rt::Status::ok();
    case detail::SendOutcome::kQueueFull:
      return {rt::StatusCode::kCapacity, "UDP socket buffer full; CAN frame dropped"};
    case detail::SendOutcome::kFailed: break;
  }
  if (n < 0 && err == ECONNREFUSED) {
    peer_unreachable_ = true;
    return {rt::StatusCode::kIoError, "CAN over UDP: nobody listens on the peer's port"};
  }
  return {rt::StatusCode::kIoError, "CAN over UDP send failed"};
}

rt::Status UdpCanBus::receive(CanRxFrame& out) noexcept {
  if (fd_ < 0) return {rt::StatusCode::kInvalidArgument, "CAN bus not open"};
  for (int reads = 0; reads < kMaxReadsPerReceive;) {
    // First hand out what the last datagram still holds.
    while (rx_left_ > 0) {
      CanFrame frame;
      rx_offset_ = cannelloni::decode_frame({rx_buf_.data(), rx_len_}, rx_offset_, frame);
      --rx_left_;
      if (!detail::take_received_frame(frame, &filters_, stats_, bus_off_)) continue;  // filters: always here
      ++stats_.rx_frames;
      out.frame = frame;
      out.stamp_ns = rx_stamp_ns_;
      return rt::Status::ok();
    }
    iovec iov{rx_buf_.data(), rx_buf_.size()};
    msghdr msg{};
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control_.data();
    msg.msg_controllen = control_.size();
    const ssize_t n = recvmsg(fd_, &msg, MSG_DONTWAIT);
    if (n < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK) return {rt::StatusCode::kUnavailable, "no CAN frame"};
      if (errno == EINTR) continue;
      ++stats_.rx_errors;
      if (errno == ECONNREFUSED) {
        peer_unreachable_ = true;
        return {rt::StatusCode::kIoError, "CAN over UDP: nobody listens on the peer's port"};
      }
      return {rt::StatusCode::kIoError, "CAN over UDP receive failed"};
    }
    ++reads;
    peer_unreachable_ = false;  // only the connected peer's datagrams get here
    const detail::RxAncillary anc = detail::read_rx_ancillary(msg);
    kernel_drops_.account(anc, stats_);
    uint16_t count = 0;
    const auto len = static_cast<size_t>(n);
    if ((msg.msg_flags & MSG_TRUNC) != 0 || !cannelloni::validate_packet({rx_buf_.data(), len}, count)) {
      ++stats_.rx_errors;  // dropped whole: a half-trusted datagram yields nothing
      continue;
    }
    rx_len_ = len;
    rx_offset_ = cannelloni::kHeaderBytes;
    rx_left_ = count;
    rx_stamp_ns_ = anc.stamp_ns;
  }
  return {rt::StatusCode::kUnavailable, "no CAN frame (read limit per call reached)"};
}

}  // namespace ahead::hal
