#include "hal/can_detail.hpp"

#include <sys/socket.h>
#include <sys/time.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cstring>
#include <ctime>

#include "rt/time.hpp"

namespace ahead::hal::detail {

static_assert(kRxControlBytes >= CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(uint32_t)));
static_assert(alignof(cmsghdr) <= 8);  // the backends' control buffers are alignas(8)

namespace {

int64_t to_ns(const timespec& ts) { return static_cast<int64_t>(ts.tv_sec) * rt::kNsPerS + ts.tv_nsec; }

}  // namespace

void set_error(std::string* error, const std::string& text) {
  if (error != nullptr) *error = text;
}

SendOutcome account_send(ssize_t sent, size_t expected_bytes, int err, CanBusStats& stats) noexcept {
  if (sent == static_cast<ssize_t>(expected_bytes)) {
    count_tx_sent(stats);
    return SendOutcome::kSent;
  }
  if (sent < 0 && (err == ENOBUFS || err == EAGAIN || err == EWOULDBLOCK)) {
    count_tx_queue_full(stats);
    return SendOutcome::kQueueFull;
  }
  ++stats.tx_errors;
  return SendOutcome::kFailed;
}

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

}  // namespace ahead::hal::detail
