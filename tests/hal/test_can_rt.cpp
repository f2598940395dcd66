// The CAN backends on the real-time path: after set-up, send() and receive() allocate
// nothing (malloc interposition counts every heap operation of this thread).
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <string>

#include "hal/can_loopback.hpp"
#include "hal/can_udp.hpp"
#include "hal/candump_log.hpp"
#include "hal/socketcan.hpp"
#include "sim_hal/lossy_can_bus.hpp"
#include "tests/support/alloc_counter.hpp"

namespace ahead::hal {
namespace {

constexpr int64_t kFarDeadlineNs = INT64_MAX;

// n rounds of: a sends, b receives, b sends, a receives; plus the failure paths
// (deadline passed, nothing waiting). Returns the heap operations counted.
test::HeapOps exchange(CanBus& a, CanBus& b, int n) {
  CanFrame f;
  f.id = 0x123;
  f.dlc = 8;
  CanRxFrame in;
  test::start_counting_heap_ops();
  for (int i = 0; i < n; ++i) {
    f.data[0] = static_cast<uint8_t>(i);
    (void)a.send(f, kFarDeadlineNs);  // results checked below by the frame counts
    for (int k = 0; k < 1000 && !b.receive(in).is_ok(); ++k) {
    }
    (void)b.send(f, kFarDeadlineNs);
    for (int k = 0; k < 1000 && !a.receive(in).is_ok(); ++k) {
    }
    (void)a.send(f, 0);   // deadline passed
    (void)a.receive(in);  // nothing waiting
  }
  return test::stop_counting_heap_ops();
}

TEST(CanRtRules, SocketCanSendReceiveAllocateNothing) {
  if (!test::allocation_counting_supported()) GTEST_SKIP() << "allocation counting needs a non-sanitizer build";
  int fds[2];
  ASSERT_EQ(socketpair(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0, fds), 0);
  SocketCanBus a;
  SocketCanBus b;
  ASSERT_TRUE(a.adopt_fd(fds[0], {}, "a").is_ok());
  ASSERT_TRUE(b.adopt_fd(fds[1], {}, "b").is_ok());
  const test::HeapOps ops = exchange(a, b, 200);
  EXPECT_EQ(ops.allocations, 0u);
  EXPECT_EQ(ops.frees, 0u);
  EXPECT_EQ(b.stats().rx_frames, 200u);
  EXPECT_EQ(a.stats().rx_frames, 200u);
}

// UDP with simulated loss (sim::LossyCanBus over a) on the way, as tools use it.
TEST(CanRtRules, UdpSendReceiveAllocateNothing) {
  if (!test::allocation_counting_supported()) GTEST_SKIP() << "allocation counting needs a non-sanitizer build";
  UdpCanBus a;
  UdpCanBus b;
  std::string error;
  ASSERT_TRUE(a.open(0, "127.0.0.1", 9, {}, &error).is_ok()) << error;
  ASSERT_TRUE(b.open(0, "127.0.0.1", a.local_port(), {}, &error).is_ok()) << error;
  ASSERT_TRUE(a.connect_to("127.0.0.1", b.local_port(), &error).is_ok()) << error;
  sim::LossyCanBus lossy_a(a, 0.1, 3);
  const test::HeapOps ops = exchange(lossy_a, b, 200);
  EXPECT_EQ(ops.allocations, 0u);
  EXPECT_EQ(ops.frees, 0u);
  EXPECT_GT(b.stats().rx_frames, 100u);
  EXPECT_GT(lossy_a.tx_lost() + lossy_a.rx_lost(), 0u);  // the loss paths ran too
}

TEST(CanRtRules, LoopbackAndRecorderAllocateNothing) {
  if (!test::allocation_counting_supported()) GTEST_SKIP() << "allocation counting needs a non-sanitizer build";
  CanLoopback loop;
  CanLogRecorder recorder(loop.a());
  const std::string path = "/tmp/ahead_can_rt_" + std::to_string(::getpid()) + ".log";
  ASSERT_TRUE(recorder.start(path, "can0", nullptr).is_ok());
  const test::HeapOps ops = exchange(recorder, loop.b(), 200);  // the writer thread is not counted
  recorder.stop();
  EXPECT_EQ(ops.allocations, 0u);
  EXPECT_EQ(ops.frees, 0u);
  EXPECT_EQ(recorder.lines_written(), 400u);
  ::unlink(path.c_str());
}

}  // namespace
}  // namespace ahead::hal
