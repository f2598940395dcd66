#include "hal/socketcan.hpp"

#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "hal/can_detail.hpp"

namespace ahead::hal {

// CanFrame mirrors struct can_frame's id word and hal/can.hpp's error classes mirror
// linux/can/error.h, so frames are copied without translation.
static_assert(CanFrame::kExtendedFlag == CAN_EFF_FLAG && CanFrame::kRemoteFlag == CAN_RTR_FLAG &&
              CanFrame::kErrorFlag == CAN_ERR_FLAG);
static_assert(CanFrame::kStandardMask == CAN_SFF_MASK && CanFrame::kExtendedMask == CAN_EFF_MASK);
static_assert(kCanErrTxTimeout == CAN_ERR_TX_TIMEOUT && kCanErrController == CAN_ERR_CRTL &&
              kCanErrNoAck == CAN_ERR_ACK && kCanErrBusOff == CAN_ERR_BUSOFF && kCanErrRestarted == CAN_ERR_RESTARTED);
static_assert(sizeof(can_frame) == 16 && CAN_MAX_DLEN == 8);
static_assert(SocketCanBus::kControlBytes >= detail::kRxControlBytes);

namespace {

using detail::set_error;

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

SocketCanBus::~SocketCanBus() { close(); }

void SocketCanBus::close() noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  software_filter_ = false;
  bus_off_ = false;
  kernel_drops_.reset();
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
  if (const rt::Status checked = detail::check_send(frame, deadline_ns, stats_); !checked) return checked;
  can_frame raw{};
  raw.can_id = frame.id;
  raw.len = frame.dlc;
  // Only the payload travels (none for a remote frame): bytes past dlc are always zero.
  std::memcpy(raw.data, frame.data.data(), frame.remote() ? 0 : frame.dlc);
  const ssize_t n = ::send(fd_, &raw, sizeof raw, MSG_DONTWAIT | MSG_NOSIGNAL);
  switch (detail::account_send(n, sizeof raw, errno, stats_)) {
    case detail::SendOutcome::kSent: return rt::Status::ok();
    case detail::SendOutcome::kQueueFull: return {rt::StatusCode::kCapacity, "CAN driver queue full; frame dropped"};
    case detail::SendOutcome::kFailed: break;
  }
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
    kernel_drops_.account(anc, stats_);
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
    // The kernel ran the filters unless it refused them (software_filter_).
    if (!detail::take_received_frame(frame, software_filter_ ? &filters_ : nullptr, stats_, bus_off_)) continue;
    ++stats_.rx_frames;
    out.frame = frame;
    out.stamp_ns = anc.stamp_ns;
    return rt::Status::ok();
  }
  return {rt::StatusCode::kUnavailable, "no CAN frame (read limit per call reached)"};
}

}  // namespace ahead::hal
