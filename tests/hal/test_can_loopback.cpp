// CanLoopback: the in-process pair used by tests and the lockstep simulator.
#include <gtest/gtest.h>

#include <array>
#include <cstdint>

#include "hal/can_loopback.hpp"
#include "rt/clock.hpp"

namespace ahead::hal {
namespace {

using rt::StatusCode;

constexpr int64_t kFarDeadlineNs = INT64_MAX;

CanFrame frame_of(uint32_t id, uint8_t dlc, uint8_t first_byte = 0) {
  CanFrame f;
  f.id = id;
  f.dlc = dlc;
  for (uint8_t i = 0; i < dlc; ++i) f.data[i] = static_cast<uint8_t>(first_byte + i);
  return f;
}

TEST(CanLoopback, WhatOneSideSendsTheOtherReceivesInOrder) {
  CanLoopback loop;
  rt::SimulatedClock clock(1'000);
  loop.set_clock(&clock);
  ASSERT_TRUE(loop.a().send(frame_of(0x10, 2, 1), kFarDeadlineNs).is_ok());
  clock.advance_ns(500);
  ASSERT_TRUE(loop.a().send(frame_of(CanFrame::kExtendedFlag | 0x11, 8, 3), kFarDeadlineNs).is_ok());
  ASSERT_TRUE(loop.b().send(frame_of(0x20, 0), kFarDeadlineNs).is_ok());
  CanRxFrame in;
  EXPECT_EQ(loop.a().pending(), 1u);
  ASSERT_TRUE(loop.b().receive(in).is_ok());
  EXPECT_EQ(in.frame, frame_of(0x10, 2, 1));
  EXPECT_EQ(in.stamp_ns, 1'000);
  ASSERT_TRUE(loop.b().receive(in).is_ok());
  EXPECT_EQ(in.frame, frame_of(CanFrame::kExtendedFlag | 0x11, 8, 3));
  EXPECT_EQ(in.stamp_ns, 1'500);
  EXPECT_EQ(loop.b().receive(in).code(), StatusCode::kUnavailable);
  ASSERT_TRUE(loop.a().receive(in).is_ok());
  EXPECT_EQ(in.frame, frame_of(0x20, 0));
  EXPECT_EQ(loop.a().stats().tx_frames, 2u);
  EXPECT_EQ(loop.b().stats().rx_frames, 2u);
}

// hal/can.hpp: send() deadlines are CLOCK_MONOTONIC on every backend; the set clock is
// for receive stamps only, wherever it stands.
TEST(CanLoopback, DeadlinesAreMonotonicWhateverTheClock) {
  CanLoopback loop;
  rt::SimulatedClock clock(1'000);  // far behind CLOCK_MONOTONIC
  loop.set_clock(&clock);
  // Still ahead of the simulated time, long past on CLOCK_MONOTONIC: dropped.
  EXPECT_EQ(loop.a().send(frame_of(0x1, 0), 1'500).code(), StatusCode::kCapacity);
  EXPECT_EQ(loop.a().stats().tx_dropped, 1u);
  EXPECT_EQ(loop.a().stats().consecutive_tx_drops, 0u);  // a late caller is not a bus fault
  EXPECT_EQ(loop.b().pending(), 0u);
  // Simulated time far ahead, a deadline a second away on CLOCK_MONOTONIC: sent, stamped
  // on the simulated clock.
  clock.reset_ns(INT64_MAX / 2);
  ASSERT_TRUE(loop.a().send(frame_of(0x2, 0), rt::monotonic_now_ns() + 1'000'000'000).is_ok());
  CanRxFrame in;
  ASSERT_TRUE(loop.b().receive(in).is_ok());
  EXPECT_EQ(in.frame, frame_of(0x2, 0));
  EXPECT_EQ(in.stamp_ns, INT64_MAX / 2);
  // No clock set: the same rule.
  loop.set_clock(nullptr);
  EXPECT_EQ(loop.a().send(frame_of(0x3, 0), rt::monotonic_now_ns() - 1).code(), StatusCode::kCapacity);
  EXPECT_EQ(loop.a().stats().tx_dropped, 2u);
  EXPECT_EQ(loop.a().stats().tx_frames, 1u);
}

TEST(CanLoopback, FullQueueDropsLikeEnobufs) {
  CanLoopback loop;
  for (size_t i = 0; i < CanLoopback::kQueueCapacity; ++i) {
    ASSERT_TRUE(loop.a().send(frame_of(0x1, 1), kFarDeadlineNs).is_ok());
  }
  for (uint32_t i = 0; i < kCanTxDropsToFault; ++i) {
    EXPECT_EQ(loop.a().send(frame_of(0x1, 1), kFarDeadlineNs).code(), StatusCode::kCapacity);
  }
  EXPECT_EQ(loop.a().stats().consecutive_tx_drops, kCanTxDropsToFault);
  EXPECT_EQ(loop.a().stats().tx_enobufs, kCanTxDropsToFault);
  CanRxFrame in;
  ASSERT_TRUE(loop.b().receive(in).is_ok());
  ASSERT_TRUE(loop.a().send(frame_of(0x1, 1), kFarDeadlineNs).is_ok());
  EXPECT_EQ(loop.a().stats().consecutive_tx_drops, 0u);
}

TEST(CanLoopback, FiltersAndInjectedBusOff) {
  CanLoopback loop;
  const std::array<CanFilter, 1> only{CanFilter{0x50, CanFrame::kStandardMask}};
  ASSERT_TRUE(loop.b().set_filters(only));
  ASSERT_TRUE(loop.a().send(frame_of(0x51, 0), kFarDeadlineNs).is_ok());
  ASSERT_TRUE(loop.a().send(frame_of(CanFrame::kErrorFlag | kCanErrBusOff, 8), kFarDeadlineNs).is_ok());
  EXPECT_TRUE(loop.b().bus_off());
  EXPECT_EQ(loop.b().stats().bus_off_events, 1u);
  ASSERT_TRUE(loop.a().send(frame_of(0x50, 1, 9), kFarDeadlineNs).is_ok());
  EXPECT_FALSE(loop.b().bus_off());
  CanRxFrame in;
  ASSERT_TRUE(loop.b().receive(in).is_ok());
  EXPECT_EQ(in.frame, frame_of(0x50, 1, 9));
  EXPECT_EQ(loop.b().receive(in).code(), StatusCode::kUnavailable);
  EXPECT_EQ(loop.b().stats().rx_filtered, 1u);
  EXPECT_EQ(loop.b().stats().error_frames, 1u);
}

TEST(CanLoopback, OnlyThePayloadTravels) {
  CanLoopback loop;
  CanFrame f = frame_of(0x5, 2, 1);
  f.data[7] = 0xFF;  // past dlc
  ASSERT_TRUE(loop.a().send(f, kFarDeadlineNs).is_ok());
  CanRxFrame in;
  ASSERT_TRUE(loop.b().receive(in).is_ok());
  EXPECT_EQ(in.frame, frame_of(0x5, 2, 1));
}

}  // namespace
}  // namespace ahead::hal
