// sim::LossyCanBus: simulated frame loss over a hal::CanBus (here the in-process
// loopback, so every run sees the same traffic): the fraction lost, the same frames for
// a seed, counted as the statistics say, and everything else the inner bus's.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "hal/can_loopback.hpp"
#include "rt/clock.hpp"
#include "sim_hal/lossy_can_bus.hpp"

namespace ahead::sim {
namespace {

using hal::CanFrame;
using hal::CanRxFrame;
using rt::StatusCode;

constexpr int64_t kFarDeadlineNs = INT64_MAX;
constexpr int kFrames = 5000;

CanFrame frame_of(uint32_t id, uint8_t dlc = 1) {
  CanFrame f;
  f.id = id;
  f.dlc = dlc;
  return f;
}

// Sends n frames (ids 0, 1, ...) from `from` and returns the ids `to` received, in
// order; in batches, so that the loopback's queue never fills.
std::vector<uint32_t> run_traffic(hal::CanBus& from, hal::CanBus& to, int n) {
  std::vector<uint32_t> got;
  constexpr int kBatch = 50;
  for (int i = 0; i < n; i += kBatch) {
    for (int k = i; k < i + kBatch && k < n; ++k) {
      EXPECT_TRUE(from.send(frame_of(static_cast<uint32_t>(k) & CanFrame::kStandardMask), kFarDeadlineNs).is_ok());
    }
    CanRxFrame in;
    while (to.receive(in).is_ok()) got.push_back(in.frame.id);
  }
  return got;
}

TEST(LossyCanBus, SendLossDropsAboutTheFractionAndIsDeterministic) {
  std::vector<uint32_t> first;
  for (int run = 0; run < 2; ++run) {
    hal::CanLoopback loop;
    LossyCanBus lossy(loop.a(), 0.2, 1234);
    const std::vector<uint32_t> got = run_traffic(lossy, loop.b(), kFrames);
    const uint64_t lost = lossy.stats().tx_dropped;
    EXPECT_GE(lost, 850u);
    EXPECT_LE(lost, 1150u);
    EXPECT_EQ(lossy.tx_lost(), lost);
    EXPECT_EQ(got.size() + lost, static_cast<size_t>(kFrames));
    EXPECT_EQ(lossy.stats().tx_frames, got.size());
    EXPECT_EQ(lossy.stats().tx_enobufs, 0u);
    EXPECT_EQ(lossy.stats().consecutive_tx_drops, 0u);  // network loss is not a refusing bus
    EXPECT_EQ(loop.a().stats().tx_dropped, 0u);         // the inner bus never saw the lost frames
    EXPECT_EQ(lossy.rx_lost(), 0u);
    if (run == 0) {
      first = got;
    } else {
      EXPECT_EQ(got, first);  // same seed, same frames lost
    }
  }
  hal::CanLoopback other;
  LossyCanBus other_seed(other.a(), 0.2, 99);
  EXPECT_NE(run_traffic(other_seed, other.b(), kFrames), first);
}

TEST(LossyCanBus, ReceiveLossDropsAboutTheFractionAndIsDeterministic) {
  std::vector<uint32_t> first;
  for (int run = 0; run < 2; ++run) {
    hal::CanLoopback loop;
    LossyCanBus lossy(loop.b(), 0.2, 77);
    const std::vector<uint32_t> got = run_traffic(loop.a(), lossy, kFrames);
    const hal::CanBusStats& stats = lossy.stats();
    EXPECT_GE(stats.rx_lost, 850u);
    EXPECT_LE(stats.rx_lost, 1150u);
    EXPECT_EQ(stats.rx_lost, lossy.rx_lost());
    EXPECT_EQ(stats.rx_frames, got.size());  // what receive() returned here
    EXPECT_EQ(stats.rx_lost + stats.rx_frames, static_cast<uint64_t>(kFrames));
    EXPECT_EQ(loop.b().stats().rx_frames, static_cast<uint64_t>(kFrames));  // the inner bus's own count
    EXPECT_EQ(stats.tx_dropped, 0u);
    if (run == 0) {
      first = got;
    } else {
      EXPECT_EQ(got, first);
    }
  }
}

TEST(LossyCanBus, OneDirectionsTrafficDoesNotMoveTheOthersLosses) {
  // The same seed loses the same received frames whether or not frames are sent too.
  hal::CanLoopback quiet;
  LossyCanBus receive_only(quiet.b(), 0.3, 5);
  const std::vector<uint32_t> alone = run_traffic(quiet.a(), receive_only, 1000);
  hal::CanLoopback busy;
  LossyCanBus both_ways(busy.b(), 0.3, 5);
  std::vector<uint32_t> got;
  for (int i = 0; i < 1000; i += 50) {
    for (int k = i; k < i + 50; ++k) {
      ASSERT_TRUE(busy.a().send(frame_of(static_cast<uint32_t>(k) & CanFrame::kStandardMask), kFarDeadlineNs).is_ok());
      ASSERT_TRUE(both_ways.send(frame_of(0x7FF), kFarDeadlineNs).is_ok());
    }
    CanRxFrame in;
    while (both_ways.receive(in).is_ok()) got.push_back(in.frame.id);
    while (busy.a().receive(in).is_ok()) {
    }
  }
  EXPECT_EQ(got, alone);
  EXPECT_GT(both_ways.tx_lost(), 0u);
}

TEST(LossyCanBus, ProbabilityIsClampedAndZeroOrNanLosesNothing) {
  for (const double p : {0.0, -1.0, std::numeric_limits<double>::quiet_NaN()}) {
    hal::CanLoopback loop;
    LossyCanBus tx(loop.a(), p, 1);
    LossyCanBus rx(loop.b(), p, 1);
    EXPECT_EQ(tx.loss_probability(), 0.0);
    EXPECT_EQ(run_traffic(tx, rx, 500).size(), 500u) << p;
    EXPECT_EQ(tx.stats().tx_dropped, 0u);
    EXPECT_EQ(rx.stats().rx_lost, 0u);
  }
  for (const double p : {1.0, 7.0, std::numeric_limits<double>::infinity()}) {
    hal::CanLoopback loop;
    LossyCanBus tx(loop.a(), p, 1);
    EXPECT_EQ(tx.loss_probability(), 1.0);
    EXPECT_TRUE(run_traffic(tx, loop.b(), 100).empty()) << p;
    EXPECT_EQ(tx.stats().tx_dropped, 100u);
    EXPECT_EQ(tx.stats().tx_frames, 0u);
  }
}

TEST(LossyCanBus, ReceiveLosesAtMostItsLimitPerCall) {
  hal::CanLoopback loop;
  LossyCanBus rx(loop.b(), 1.0, 1);
  constexpr int kSent = LossyCanBus::kMaxLossesPerReceive + 10;
  for (int i = 0; i < kSent; ++i) ASSERT_TRUE(loop.a().send(frame_of(0x10), kFarDeadlineNs).is_ok());
  CanRxFrame in;
  EXPECT_EQ(rx.receive(in).code(), StatusCode::kUnavailable);
  EXPECT_EQ(rx.rx_lost(), static_cast<uint64_t>(LossyCanBus::kMaxLossesPerReceive));
  EXPECT_EQ(rx.receive(in).code(), StatusCode::kUnavailable);
  EXPECT_EQ(rx.rx_lost(), static_cast<uint64_t>(kSent));
  EXPECT_EQ(rx.stats().rx_frames, 0u);
}

TEST(LossyCanBus, RefusalsAreTheInnerBusesAndDrawNothing) {
  // A refused frame draws no loss: the frames after it are lost exactly as without it.
  hal::CanLoopback plain_loop;
  LossyCanBus plain(plain_loop.a(), 0.5, 42);
  const std::vector<uint32_t> expected = run_traffic(plain, plain_loop.b(), 200);

  hal::CanLoopback loop;
  LossyCanBus lossy(loop.a(), 0.5, 42);
  for (int i = 0; i < 20; ++i) {
    EXPECT_EQ(lossy.send(frame_of(0x1, 9), kFarDeadlineNs).code(), StatusCode::kInvalidArgument);
    EXPECT_EQ(lossy.send(frame_of(0x1), rt::monotonic_now_ns() - 1).code(), StatusCode::kCapacity);
  }
  EXPECT_EQ(lossy.stats().tx_errors, 20u);
  EXPECT_EQ(lossy.stats().tx_dropped, 20u);  // the late ones, counted by the inner bus
  EXPECT_EQ(lossy.tx_lost(), 0u);
  EXPECT_EQ(run_traffic(lossy, loop.b(), 200), expected);
}

TEST(LossyCanBus, ForwardsBusOffNameAndTheInnerCounts) {
  hal::CanLoopback loop;
  LossyCanBus lossy(loop.b(), 0.0, 1);
  EXPECT_STREQ(lossy.name(), loop.b().name());
  EXPECT_EQ(&lossy.inner(), &loop.b());
  ASSERT_TRUE(loop.a().send(frame_of(CanFrame::kErrorFlag | hal::kCanErrBusOff, 8), kFarDeadlineNs).is_ok());
  EXPECT_TRUE(lossy.bus_off());
  EXPECT_EQ(lossy.stats().bus_off_events, 1u);
  EXPECT_EQ(lossy.stats().error_frames, 1u);
  ASSERT_TRUE(loop.a().send(frame_of(0x5), kFarDeadlineNs).is_ok());
  EXPECT_FALSE(lossy.bus_off());
  // The inner bus's queue full: its drop, counted towards a fault as ever.
  hal::CanLoopback full;
  LossyCanBus sender(full.a(), 0.0, 1);
  for (size_t i = 0; i < hal::CanLoopback::kQueueCapacity; ++i) {
    ASSERT_TRUE(sender.send(frame_of(0x1), kFarDeadlineNs).is_ok());
  }
  for (uint32_t i = 0; i < hal::kCanTxDropsToFault; ++i) {
    EXPECT_EQ(sender.send(frame_of(0x1), kFarDeadlineNs).code(), StatusCode::kCapacity);
  }
  EXPECT_EQ(sender.stats().consecutive_tx_drops, hal::kCanTxDropsToFault);
  EXPECT_EQ(sender.stats().tx_enobufs, hal::kCanTxDropsToFault);
}

}  // namespace
}  // namespace ahead::sim
