#include "hal/socketcan.hpp"

#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstring>
#include <ctime>

#include "rt/clock.hpp"
#include "rt/time.hpp"

namespace ahead::hal {

// CanFrame mirrors struct can_frame's id word and hal/can.hpp's error classes mirror
// linux/can/error.h, so frames are copied without translation.
static_assert(CanFrame::kExtendedFlag == CAN_EFF_FLAG && CanFrame::kRemoteFlag == CAN_RTR_FLAG &&
              CanFrame::kErrorFlag == CAN_ERR_FLAG);
static_assert(CanFrame::kStandardMask == CAN_SFF_MASK && CanFrame::kExtendedMask == CAN_EFF_MASK);
static_assert(kCanErrTxTimeout == CAN_ERR_TX_TIMEOUT && kCanErrController == CAN_ERR_CRTL &&
              kCanErrNoAck == CAN_ERR_ACK && kCanErrBusOff == CAN_ERR_BUSOFF && kCanErrRestarted == CAN_ERR_RESTARTED);
static_assert(sizeof(can_frame) == 16 && CAN_MAX_DLEN == 8);
static_assert(SocketCanBus::kControlBytes >= CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(uint32_t)));
static_assert(alignof(cmsghdr) <= 8);

namespace {

int64_t to_ns(const timespec& ts) { return static_cast<int64_t>(ts.tv_sec) * rt::kNsPerS + ts.tv_nsec; }

void set_error(std::string* error, const std::string& text) {
  if (error != nullptr) *error = text;
}

std::string errno_text(const char* what, int err) { return std::string(what) + ": " + std::strerror(err); }

bool set_kernel_filters(int fd, std::span<const CanFilter> filters) {
  std::array<can_filter, kMaxCanFilters> raw{};
  for (size_t i = 0; i < filters.size(); ++i) raw[i] = can_filter{filters[i].id, filters[i].mask};
  return setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, raw.data(),
                    static_cast<socklen_t>(filters.size() * sizeof(can_filter))) == 0;
}

bool set_error_mask(int fd) {
  const can_err_mask_t mask = CAN_ERR_BUSOFF | CAN_ERR_CRTL | CAN_ERR_ACK | CAN_ERR_TX_TIMEOUT | CAN_ERR_RESTARTED;
  return setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &mask, sizeof mask) == 0;
}

}  // namespace

namespace detail {

void enable_rx_stamps_and_drop_count(int fd) noexcept {
  const int on = 1;
  if (setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on) != 0) {
    (void)setsockopt(fd, SOL_SOCKET, SO_TIMESTAMP, &on, sizeof on);  // best effort: stamps fall back to read time
  }
  (void)setsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof on);  // best effort: overflows then go uncounted
}

int64_t realtime_minus_monotonic_ns() noexcept {
  // Brackets the CLOCK_REALTIME read between two CLOCK_MONOTONIC reads and keeps the
  // tightest of a few tries: a preemption between two reads would otherwise shift the
  // offset (and every stamp converted with it) by the time the thread was away.
  constexpr int kTries = 4;
  constexpr int64_t kGoodWindowNs = 2'000;
  int64_t best_offset_ns = 0;
  int64_t best_window_ns = INT64_MAX;
  for (int i = 0; i < kTries && best_window_ns > kGoodWindowNs; ++i) {
    timespec before{};
    timespec real{};
    timespec after{};
    clock_gettime(CLOCK_MONOTONIC, &before);
    clock_gettime(CLOCK_REALTIME, &real);
    clock_gettime(CLOCK_MONOTONIC, &after);
    const int64_t window_ns = to_ns(after) - to_ns(before);
    if (window_ns < best_window_ns) {
      best_window_ns = window_ns;
      best_offset_ns = to_ns(real) - (to_ns(before) + window_ns / 2);
    }
  }
  return best_offset_ns;
}

RxAncillary read_rx_ancillary(const msghdr& msg) noexcept {
  RxAncillary out;
  bool have_realtime_stamp = false;
  int64_t realtime_stamp_ns = 0;
  // CMSG_NXTHDR takes a non-const msghdr but only reads it.
  auto* m = const_cast<msghdr*>(&msg);
  for (cmsghdr* c = CMSG_FIRSTHDR(m); c != nullptr; c = CMSG_NXTHDR(m, c)) {
    if (c->cmsg_level != SOL_SOCKET) continue;
    if (c->cmsg_type == SCM_TIMESTAMPNS && c->cmsg_len >= CMSG_LEN(sizeof(timespec))) {
      timespec ts{};
      std::memcpy(&ts, CMSG_DATA(c), sizeof ts);  // memcpy: CMSG_DATA need not be aligned for timespec
      realtime_stamp_ns = to_ns(ts);
      have_realtime_stamp = true;
    } else if (c->cmsg_type == SCM_TIMESTAMP && c->cmsg_len >= CMSG_LEN(sizeof(timeval))) {
      timeval tv{};
      std::memcpy(&tv, CMSG_DATA(c), sizeof tv);
      realtime_stamp_ns = static_cast<int64_t>(tv.tv_sec) * rt::kNsPerS + static_cast<int64_t>(tv.tv_usec) * 1000;
      have_realtime_stamp = true;
    } else if (c->cmsg_type == SO_RXQ_OVFL && c->cmsg_len >= CMSG_LEN(sizeof(uint32_t))) {
      std::memcpy(&out.drop_count, CMSG_DATA(c), sizeof out.drop_count);
      out.has_drop_count = true;
    }
  }
  timespec mono{};
  clock_gettime(CLOCK_MONOTONIC, &mono);
  const int64_t now_ns = to_ns(mono);
  out.stamp_ns = now_ns;
  if (have_realtime_stamp) {
    // Not after now: guards against a wall clock stepped back since the frame arrived.
    out.stamp_ns = std::min(now_ns, realtime_stamp_ns - realtime_minus_monotonic_ns());
  }
  return out;
}

}  // namespace detail

SocketCanBus::~SocketCanBus() { close(); }

void SocketCanBus::close() noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  software_filter_ = false;
  bus_off_ = false;
  have_kernel_drops_ = false;
  kernel_drops_ = 0;
}

void SocketCanBus::set_name(const char* name) noexcept {
  std::snprintf(name_.data(), name_.size(), "%s", name != nullptr ? name : "");
}

bool SocketCanBus::kernel_has_can() noexcept {
  const int fd = socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) return false;
  ::close(fd);
  return true;
}

rt::Status SocketCanBus::open(const char* ifname, std::span<const CanFilter> filters, std::string* error) {
  close();
  stats_ = {};
  if (ifname == nullptr || ifname[0] == '\0' || std::strlen(ifname) >= IFNAMSIZ) {
    set_error(error, "SocketCAN: bad interface name '" + std::string(ifname != nullptr ? ifname : "") + "'");
    return {rt::StatusCode::kInvalidArgument, "bad CAN interface name"};
  }
  const std::string where = std::string("SocketCAN ") + ifname;
  if (!filters_.assign(filters)) {
    set_error(error, where + ": more than " + std::to_string(kMaxCanFilters) + " filters");
    return {rt::StatusCode::kInvalidArgument, "too many CAN filters"};
  }
  const int fd = socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    const int err = errno;
    set_error(error, where + ": " + errno_text("socket(PF_CAN)", err) +
                         (err == EAFNOSUPPORT ? " (this kernel has no SocketCAN)" : ""));
    return {rt::StatusCode::kIoError, "cannot open a CAN socket"};
  }
  auto fail = [&](const std::string& text, rt::Status status) {
    set_error(error, where + ": " + text);
    ::close(fd);
    return status;
  };
  // Filters before bind, so that no unfiltered frame is queued in between.
  if (!filters.empty() && !set_kernel_filters(fd, filters)) {
    return fail(errno_text("setsockopt(CAN_RAW_FILTER)", errno), {rt::StatusCode::kIoError, "CAN filter refused"});
  }
  if (!set_error_mask(fd)) {
    return fail(errno_text("setsockopt(CAN_RAW_ERR_FILTER)", errno),
                {rt::StatusCode::kIoError, "CAN error filter refused"});
  }
  detail::enable_rx_stamps_and_drop_count(fd);

  ifreq ifr{};
  std::snprintf(ifr.ifr_name, sizeof ifr.ifr_name, "%s", ifname);
  if (ioctl(fd, SIOCGIFINDEX, &ifr) != 0) {
    return fail(errno_text("no such interface (SIOCGIFINDEX)", errno),
                {rt::StatusCode::kIoError, "no such CAN interface"});
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifr.ifr_ifindex;
  if (bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    return fail(errno_text("bind (is it a CAN interface?)", errno),
                {rt::StatusCode::kIoError, "cannot bind CAN socket"});
  }
  // A down interface would accept the socket but fail every send: say so now.
  if (ioctl(fd, SIOCGIFFLAGS, &ifr) == 0 && (ifr.ifr_flags & IFF_UP) == 0) {
    return fail("interface is down (ip link set " + std::string(ifname) + " up)",
                {rt::StatusCode::kIoError, "CAN interface is down"});
  }
  fd_ = fd;
  software_filter_ = false;
  set_name(ifname);
  return rt::Status::ok();
}

rt::Status SocketCanBus::adopt_fd(int fd, std::span<const CanFilter> filters, const char* name) {
  close();
  stats_ = {};
  if (fd < 0) return {rt::StatusCode::kInvalidArgument, "adopt_fd: bad descriptor"};
  if (!filters_.assign(filters)) {
    ::close(fd);
    return {rt::StatusCode::kInvalidArgument, "too many CAN filters"};
  }
  const int flags = fcntl(fd, F_GETFL);
  if (flags < 0 || fcntl(fd, F_SETFL, flags | O_NONBLOCK) != 0) {
    ::close(fd);
    return {rt::StatusCode::kIoError, "adopt_fd: cannot make the descriptor non-blocking"};
  }
  // A real CAN socket takes these; anything else refuses them and is filtered here.
  software_filter_ = !filters.empty() && !set_kernel_filters(fd, filters);
  (void)set_error_mask(fd);  // best effort: a non-CAN descriptor has no error frames to select
  detail::enable_rx_stamps_and_drop_count(fd);
  fd_ = fd;
  set_name(name);
  return rt::Status::ok();
}

rt::Status SocketCanBus::send(const CanFrame& frame, int64_t deadline_ns) noexcept {
  if (fd_ < 0) return {rt::StatusCode::kInvalidArgument, "CAN bus not open"};
  if (frame.dlc > CAN_MAX_DLEN) {
    ++stats_.tx_errors;
    return {rt::StatusCode::kInvalidArgument, "CAN frame dlc > 8"};
  }
  if (rt::monotonic_now_ns() > deadline_ns) {
    ++stats_.tx_dropped;
    return {rt::StatusCode::kCapacity, "CAN send deadline passed; frame dropped"};
  }
  can_frame raw{};
  raw.can_id = frame.id;
  raw.len = frame.dlc;
  // Only the payload travels (none for a remote frame): bytes past dlc are always zero.
  std::memcpy(raw.data, frame.data.data(), frame.remote() ? 0 : frame.dlc);
  const ssize_t n = ::send(fd_, &raw, sizeof raw, MSG_DONTWAIT | MSG_NOSIGNAL);
  if (n == static_cast<ssize_t>(sizeof raw)) {
    ++stats_.tx_frames;
    stats_.consecutive_tx_drops = 0;
    return rt::Status::ok();
  }
  if (n < 0 && (errno == ENOBUFS || errno == EAGAIN || errno == EWOULDBLOCK)) {
    ++stats_.tx_dropped;
    ++stats_.tx_enobufs;
    ++stats_.consecutive_tx_drops;
    return {rt::StatusCode::kCapacity, "CAN driver queue full; frame dropped"};
  }
  ++stats_.tx_errors;
  return {rt::StatusCode::kIoError, "CAN send failed"};
}

rt::Status SocketCanBus::receive(CanRxFrame& out) noexcept {
  if (fd_ < 0) return {rt::StatusCode::kInvalidArgument, "CAN bus not open"};
  for (int reads = 0; reads < kMaxReadsPerReceive; ++reads) {
    can_frame raw{};
    iovec iov{&raw, sizeof raw};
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
      return {rt::StatusCode::kIoError, "CAN receive failed"};
    }
    const detail::RxAncillary anc = detail::read_rx_ancillary(msg);
    if (anc.has_drop_count) {
      // Cumulative in the kernel: add what is new since the last frame (wraps modulo 2^32).
      if (have_kernel_drops_)
        stats_.rx_overflows += static_cast<uint32_t>(anc.drop_count - kernel_drops_);
      else
        stats_.rx_overflows += anc.drop_count;
      kernel_drops_ = anc.drop_count;
      have_kernel_drops_ = true;
    }
    if (n == 0) {  // a closed seqpacket peer reads as 0 every time: report, do not spin
      ++stats_.rx_errors;
      return {rt::StatusCode::kIoError, "CAN descriptor closed by its peer"};
    }
    if (n != static_cast<ssize_t>(sizeof raw) || (msg.msg_flags & MSG_TRUNC) != 0 || raw.len > CAN_MAX_DLEN) {
      ++stats_.rx_errors;
      continue;
    }
    CanFrame frame;
    frame.id = raw.can_id;
    frame.dlc = raw.len;
    std::memcpy(frame.data.data(), raw.data, frame.remote() ? 0 : frame.dlc);
    if (frame.error()) {
      account_can_error_frame(frame, stats_, bus_off_);
      continue;
    }
    bus_off_ = false;  // any data frame on the bus: the controller is back on it
    if (software_filter_ && !filters_.accepts(frame)) {
      ++stats_.rx_filtered;
      continue;
    }
    ++stats_.rx_frames;
    out.frame = frame;
    out.stamp_ns = anc.stamp_ns;
    return rt::Status::ok();
  }
  return {rt::StatusCode::kUnavailable, "no CAN frame (read limit per call reached)"};
}

}  // namespace ahead::hal
