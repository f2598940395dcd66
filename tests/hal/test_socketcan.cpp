// SocketCanBus through an injected socketpair (the "kernel side" is the test's end, so
// every path runs without AF_CAN), plus a real vcan0 test where the kernel has one.
#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <net/if.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <thread>

#include "hal/socketcan.hpp"
#include "rt/clock.hpp"
#include "rt/time.hpp"

namespace ahead::hal {
namespace {

using rt::StatusCode;

constexpr int64_t kFarDeadlineNs = INT64_MAX;

// A bus on one end of a socketpair; peer is the test's end.
struct Pair {
  explicit Pair(int type = SOCK_DGRAM, std::span<const CanFilter> filters = {}) {
    int fds[2] = {-1, -1};
    EXPECT_EQ(socketpair(AF_UNIX, type | SOCK_CLOEXEC, 0, fds), 0) << std::strerror(errno);
    peer = fds[1];
    EXPECT_TRUE(bus.adopt_fd(fds[0], filters, "test0").is_ok());
  }
  ~Pair() {
    if (peer >= 0) ::close(peer);
  }
  Pair(const Pair&) = delete;
  Pair& operator=(const Pair&) = delete;

  void inject(const can_frame& raw) const {
    ASSERT_EQ(::send(peer, &raw, sizeof raw, 0), static_cast<ssize_t>(sizeof raw));
  }
  void inject_bytes(const void* bytes, size_t n) const {
    ASSERT_EQ(::send(peer, bytes, n, 0), static_cast<ssize_t>(n));
  }
  // The frame the bus wrote, or false when none is waiting.
  bool take(can_frame& raw) const {
    return ::recv(peer, &raw, sizeof raw, MSG_DONTWAIT) == static_cast<ssize_t>(sizeof raw);
  }

  SocketCanBus bus;
  int peer = -1;
};

can_frame raw_frame(uint32_t id, uint8_t dlc, uint8_t first_byte) {
  can_frame raw{};
  raw.can_id = id;
  raw.len = dlc;
  for (uint8_t i = 0; i < dlc; ++i) raw.data[i] = static_cast<uint8_t>(first_byte + i);
  return raw;
}

CanFrame frame_of(uint32_t id, uint8_t dlc, uint8_t first_byte) {
  CanFrame f;
  f.id = id;
  f.dlc = dlc;
  for (uint8_t i = 0; i < dlc; ++i) f.data[i] = static_cast<uint8_t>(first_byte + i);
  return f;
}

TEST(SocketCanAdopted, FramesBothWaysAreBitIdentical) {
  Pair p;
  ASSERT_TRUE(p.bus.is_open());
  EXPECT_STREQ(p.bus.name(), "test0");
  for (const uint32_t id : {0x000u, 0x123u, 0x7FFu, 0x12345678u | CAN_EFF_FLAG, 0x1FFFFFFFu | CAN_EFF_FLAG}) {
    for (uint8_t dlc = 0; dlc <= 8; ++dlc) {
      const CanFrame out = frame_of(id, dlc, static_cast<uint8_t>(0xA0 + dlc));
      ASSERT_TRUE(p.bus.send(out, kFarDeadlineNs).is_ok());
      can_frame wire{};
      ASSERT_TRUE(p.take(wire));
      const can_frame expected = raw_frame(id, dlc, static_cast<uint8_t>(0xA0 + dlc));
      EXPECT_EQ(std::memcmp(&wire, &expected, sizeof wire), 0) << "id " << id << " dlc " << int{dlc};

      p.inject(raw_frame(id, dlc, static_cast<uint8_t>(0x10 + dlc)));
      CanRxFrame in;
      ASSERT_TRUE(p.bus.receive(in).is_ok());
      EXPECT_EQ(in.frame, frame_of(id, dlc, static_cast<uint8_t>(0x10 + dlc)));
    }
  }
  CanRxFrame none;
  EXPECT_EQ(p.bus.receive(none).code(), StatusCode::kUnavailable);
  EXPECT_EQ(p.bus.stats().tx_frames, 45u);
  EXPECT_EQ(p.bus.stats().rx_frames, 45u);
  EXPECT_EQ(p.bus.stats().rx_errors, 0u);
}

TEST(SocketCanAdopted, RemoteFrameKeepsDlcAndCarriesNoPayload) {
  Pair p;
  CanFrame rtr = frame_of(0x321 | CAN_RTR_FLAG, 4, 0x55);  // payload bytes must not travel
  ASSERT_TRUE(p.bus.send(rtr, kFarDeadlineNs).is_ok());
  can_frame wire{};
  ASSERT_TRUE(p.take(wire));
  EXPECT_EQ(wire.can_id, 0x321u | CAN_RTR_FLAG);
  EXPECT_EQ(wire.len, 4);
  EXPECT_EQ(wire.data[0], 0);
}

TEST(SocketCanAdopted, SoftwareFilterDropsOthersAndCounts) {
  // Exactly standard 0x100, and any extended id whose low byte is 0x42.
  const std::array<CanFilter, 2> filters{CanFilter{0x100, CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_SFF_MASK},
                                         CanFilter{CAN_EFF_FLAG | 0x42, CAN_EFF_FLAG | 0xFF}};
  Pair p(SOCK_DGRAM, filters);
  EXPECT_TRUE(p.bus.software_filter());  // AF_UNIX refuses CAN_RAW_FILTER
  p.inject(raw_frame(0x101, 1, 1));
  p.inject(raw_frame(0x100 | CAN_EFF_FLAG, 1, 2));  // extended 0x100 is not standard 0x100
  p.inject(raw_frame(0x100, 1, 3));
  p.inject(raw_frame(0x42, 1, 4));  // standard 0x42: the second filter wants extended
  p.inject(raw_frame(0xABC42 | CAN_EFF_FLAG, 1, 5));
  CanRxFrame in;
  ASSERT_TRUE(p.bus.receive(in).is_ok());
  EXPECT_EQ(in.frame.id, 0x100u);
  ASSERT_TRUE(p.bus.receive(in).is_ok());
  EXPECT_EQ(in.frame.id, 0xABC42u | CAN_EFF_FLAG);
  EXPECT_EQ(p.bus.receive(in).code(), StatusCode::kUnavailable);
  EXPECT_EQ(p.bus.stats().rx_filtered, 3u);
  EXPECT_EQ(p.bus.stats().rx_frames, 2u);
}

TEST(SocketCanAdopted, ReceiveStampIsTheKernelsOnMonotonicTime) {
  Pair p;
  int64_t previous_ns = 0;
  for (int i = 0; i < 5; ++i) {
    const int64_t before_ns = rt::monotonic_now_ns();
    p.inject(raw_frame(0x10, 1, static_cast<uint8_t>(i)));
    const int64_t after_ns = rt::monotonic_now_ns();
    // Read later: a kernel stamp still says when the frame arrived, not when it was read.
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    CanRxFrame in;
    ASSERT_TRUE(p.bus.receive(in).is_ok());
    const int64_t tolerance_ns = rt::ms_to_ns(2);  // the two clocks are sampled apart
    EXPECT_GE(in.stamp_ns, before_ns - tolerance_ns);
    EXPECT_LE(in.stamp_ns, after_ns + tolerance_ns);
    EXPECT_LE(in.stamp_ns, rt::monotonic_now_ns());
    EXPECT_GE(in.stamp_ns, previous_ns);
    previous_ns = in.stamp_ns;
  }
}

TEST(SocketCanAdopted, BusOffFromErrorFramesAndClearedByTraffic) {
  Pair p;
  CanRxFrame in;
  p.inject(raw_frame(CAN_ERR_FLAG | CAN_ERR_BUSOFF, CAN_ERR_DLC, 0));
  EXPECT_EQ(p.bus.receive(in).code(), StatusCode::kUnavailable);  // error frames are not returned
  EXPECT_TRUE(p.bus.bus_off());
  EXPECT_EQ(p.bus.stats().error_frames, 1u);
  EXPECT_EQ(p.bus.stats().bus_off_events, 1u);

  p.inject(raw_frame(CAN_ERR_FLAG | CAN_ERR_BUSOFF, CAN_ERR_DLC, 0));  // still off: no new transition
  p.inject(raw_frame(CAN_ERR_FLAG | CAN_ERR_CRTL, CAN_ERR_DLC, 0));
  EXPECT_EQ(p.bus.receive(in).code(), StatusCode::kUnavailable);
  EXPECT_TRUE(p.bus.bus_off());
  EXPECT_EQ(p.bus.stats().error_frames, 3u);
  EXPECT_EQ(p.bus.stats().bus_off_events, 1u);

  p.inject(raw_frame(0x200, 2, 7));  // a data frame: the bus is back
  ASSERT_TRUE(p.bus.receive(in).is_ok());
  EXPECT_EQ(in.frame.id, 0x200u);
  EXPECT_FALSE(p.bus.bus_off());

  p.inject(raw_frame(CAN_ERR_FLAG | CAN_ERR_BUSOFF, CAN_ERR_DLC, 0));
  EXPECT_EQ(p.bus.receive(in).code(), StatusCode::kUnavailable);
  EXPECT_TRUE(p.bus.bus_off());
  EXPECT_EQ(p.bus.stats().bus_off_events, 2u);
  p.inject(raw_frame(CAN_ERR_FLAG | CAN_ERR_RESTARTED, CAN_ERR_DLC, 0));
  EXPECT_EQ(p.bus.receive(in).code(), StatusCode::kUnavailable);
  EXPECT_FALSE(p.bus.bus_off());
  EXPECT_EQ(p.bus.stats().error_frames, 5u);
  EXPECT_EQ(p.bus.stats().rx_frames, 1u);
}

TEST(SocketCanAdopted, FullQueueDropsCountsAndReachesTheFaultThreshold) {
  Pair p;
  const CanFrame f = frame_of(0x300, 8, 0);
  int sent = 0;
  rt::Status status;
  while ((status = p.bus.send(f, kFarDeadlineNs)).is_ok() && sent < 100000) ++sent;
  ASSERT_EQ(status.code(), StatusCode::kCapacity) << "the peer's queue never filled";
  ASSERT_GT(sent, 0);
  for (uint32_t i = 1; i < kCanTxDropsToFault; ++i)
    EXPECT_EQ(p.bus.send(f, kFarDeadlineNs).code(), StatusCode::kCapacity);
  const CanBusStats& s = p.bus.stats();
  EXPECT_EQ(s.consecutive_tx_drops, kCanTxDropsToFault);
  EXPECT_EQ(s.tx_dropped, kCanTxDropsToFault);
  EXPECT_EQ(s.tx_enobufs, kCanTxDropsToFault);
  EXPECT_EQ(s.tx_frames, static_cast<uint64_t>(sent));
  EXPECT_EQ(s.tx_errors, 0u);

  can_frame wire{};
  while (p.take(wire)) {
  }
  ASSERT_TRUE(p.bus.send(f, kFarDeadlineNs).is_ok());
  EXPECT_EQ(p.bus.stats().consecutive_tx_drops, 0u);
  EXPECT_EQ(p.bus.stats().tx_dropped, kCanTxDropsToFault);
}

TEST(SocketCanAdopted, PassedDeadlineDropsWithoutSending) {
  Pair p;
  const int64_t past_ns = rt::monotonic_now_ns() - rt::ms_to_ns(1);
  EXPECT_EQ(p.bus.send(frame_of(0x1, 1, 1), past_ns).code(), StatusCode::kCapacity);
  can_frame wire{};
  EXPECT_FALSE(p.take(wire));
  EXPECT_EQ(p.bus.stats().tx_dropped, 1u);
  EXPECT_EQ(p.bus.stats().tx_enobufs, 0u);
  EXPECT_EQ(p.bus.stats().consecutive_tx_drops, 0u);  // a late caller is not a bus fault
  EXPECT_EQ(p.bus.stats().tx_frames, 0u);
}

TEST(SocketCanAdopted, ShortLongAndBadDlcReadsCountRxErrors) {
  Pair p;
  const std::array<uint8_t, 3> short_bytes{1, 2, 3};
  p.inject_bytes(short_bytes.data(), short_bytes.size());
  std::array<uint8_t, 24> long_bytes{};
  p.inject_bytes(long_bytes.data(), long_bytes.size());
  can_frame bad_dlc = raw_frame(0x5, 0, 0);
  bad_dlc.len = 9;
  p.inject(bad_dlc);
  p.inject(raw_frame(0x6, 2, 9));
  CanRxFrame in;
  ASSERT_TRUE(p.bus.receive(in).is_ok());  // the good frame behind the garbage still arrives
  EXPECT_EQ(in.frame, frame_of(0x6, 2, 9));
  EXPECT_EQ(p.bus.stats().rx_errors, 3u);
  EXPECT_EQ(p.bus.stats().rx_frames, 1u);
}

TEST(SocketCanAdopted, SeqpacketPeerWorksAndItsCloseIsReported) {
  Pair p(SOCK_SEQPACKET);
  ASSERT_TRUE(p.bus.send(frame_of(0x7, 3, 3), kFarDeadlineNs).is_ok());
  can_frame wire{};
  ASSERT_TRUE(p.take(wire));
  EXPECT_EQ(wire.can_id, 0x7u);
  p.inject(raw_frame(0x8, 1, 1));
  CanRxFrame in;
  ASSERT_TRUE(p.bus.receive(in).is_ok());
  ::close(p.peer);
  p.peer = -1;
  EXPECT_EQ(p.bus.receive(in).code(), StatusCode::kIoError);
  EXPECT_EQ(p.bus.stats().rx_errors, 1u);
}

TEST(SocketCanAdopted, AdoptMakesTheDescriptorNonBlockingAndCloseReleasesIt) {
  int fds[2];
  ASSERT_EQ(socketpair(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0, fds), 0);
  {
    SocketCanBus bus;
    ASSERT_TRUE(bus.adopt_fd(fds[0], {}, "t").is_ok());
    EXPECT_NE(fcntl(fds[0], F_GETFL) & O_NONBLOCK, 0);
    CanRxFrame in;
    EXPECT_EQ(bus.receive(in).code(), StatusCode::kUnavailable);  // would block: does not
  }
  EXPECT_EQ(fcntl(fds[0], F_GETFD), -1);  // the destructor closed the adopted descriptor
  ::close(fds[1]);
}

TEST(SocketCanAdopted, RejectsTooManyFiltersAndClosedUse) {
  SocketCanBus bus;
  CanRxFrame in;
  EXPECT_EQ(bus.send(CanFrame{}, kFarDeadlineNs).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(bus.receive(in).code(), StatusCode::kInvalidArgument);
  const std::array<CanFilter, kMaxCanFilters + 1> many{};
  int fds[2];
  ASSERT_EQ(socketpair(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0, fds), 0);
  EXPECT_EQ(bus.adopt_fd(fds[0], many, "t").code(), StatusCode::kInvalidArgument);
  EXPECT_FALSE(bus.is_open());
  ::close(fds[1]);
  std::string error;
  EXPECT_EQ(bus.open("", {}, &error).code(), StatusCode::kInvalidArgument);
  EXPECT_NE(error.find("interface name"), std::string::npos) << error;
}

// Real SocketCAN: needs AF_CAN and a vcan0 that is up
// (modprobe vcan; ip link add dev vcan0 type vcan; ip link set up vcan0).
TEST(SocketCanKernel, Vcan0RoundTripWithKernelFilter) {
  if (!SocketCanBus::kernel_has_can()) GTEST_SKIP() << "this kernel has no SocketCAN (AF_CAN)";
  if (if_nametoindex("vcan0") == 0) GTEST_SKIP() << "no interface vcan0 (ip link add dev vcan0 type vcan)";
  SocketCanBus tx;
  SocketCanBus rx;
  const std::array<CanFilter, 1> only_0x123{CanFilter{0x123, CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_SFF_MASK}};
  std::string error;
  ASSERT_TRUE(tx.open("vcan0", {}, &error).is_ok()) << error;
  ASSERT_TRUE(rx.open("vcan0", only_0x123, &error).is_ok()) << error;
  EXPECT_FALSE(rx.software_filter());
  ASSERT_TRUE(tx.send(frame_of(0x124, 1, 1), kFarDeadlineNs).is_ok());  // filtered by the kernel
  const int64_t before_ns = rt::monotonic_now_ns();
  ASSERT_TRUE(tx.send(frame_of(0x123, 8, 0xF0), kFarDeadlineNs).is_ok());
  CanRxFrame in;
  rt::Status status;
  for (int i = 0; i < 1000 && (status = rx.receive(in)).code() == StatusCode::kUnavailable; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_TRUE(status.is_ok()) << status.message();
  EXPECT_EQ(in.frame, frame_of(0x123, 8, 0xF0));
  EXPECT_GE(in.stamp_ns, before_ns - rt::ms_to_ns(2));
  EXPECT_LE(in.stamp_ns, rt::monotonic_now_ns());
  EXPECT_EQ(rx.stats().rx_filtered, 0u);
}

TEST(SocketCanKernel, OpenNamesAMissingInterface) {
  if (!SocketCanBus::kernel_has_can()) GTEST_SKIP() << "this kernel has no SocketCAN (AF_CAN)";
  SocketCanBus bus;
  std::string error;
  EXPECT_FALSE(bus.open("nosuchcan7", {}, &error).is_ok());
  EXPECT_NE(error.find("nosuchcan7"), std::string::npos) << error;
}

TEST(SocketCanKernel, OpenWithoutAfCanSaysSo) {
  if (SocketCanBus::kernel_has_can()) GTEST_SKIP() << "this kernel has SocketCAN";
  SocketCanBus bus;
  std::string error;
  EXPECT_EQ(bus.open("can0", {}, &error).code(), StatusCode::kIoError);
  EXPECT_NE(error.find("no SocketCAN"), std::string::npos) << error;
}

}  // namespace
}  // namespace ahead::hal
