// The emulated base firmware core: standby, valid and invalid commands, limits, the
// lost-contact latch and its clear, the plant and its odometry, the frame rates.
#include <gtest/gtest.h>

#include <array>
#include <cstdlib>
#include <vector>

#include "hal/agilex_protocol.hpp"
#include "sim_hal/base_firmware.hpp"

namespace ahead::sim {
namespace {

namespace agilex = hal::agilex;

struct Bench {
  BaseFirmware fw;
  std::vector<hal::CanFrame> sent;  // every frame the firmware sent
  uint8_t counter = 0;

  Bench() { fw.configure(BaseFirmwareParams{}); }
  void ticks(int n) {
    std::array<hal::CanFrame, BaseFirmware::kMaxFramesPerTick> out;
    for (int i = 0; i < n; ++i) {
      const int k = fw.tick(out);
      sent.insert(sent.end(), out.begin(), out.begin() + k);
    }
  }
  void can_mode() { fw.on_frame(agilex::encode(agilex::ControlModeFrame{agilex::ControlMode::kCan})); }
  void command(int16_t linear_mmps, int16_t angular_mradps) {
    fw.on_frame(agilex::encode(agilex::MotionCommandFrame{linear_mmps, angular_mradps, ++counter}));
  }
  // Commands every 50 ms (the controller's tick) for ms milliseconds.
  void drive(int16_t linear_mmps, int16_t angular_mradps, int ms) {
    for (int t = 0; t < ms; t += 50) {
      command(linear_mmps, angular_mradps);
      ticks(5);
    }
  }
  agilex::SystemStateFrame last_state() const {
    for (auto it = sent.rbegin(); it != sent.rend(); ++it) {
      agilex::SystemStateFrame s;
      if (agilex::decode(*it, s) == agilex::DecodeError::kNone) return s;
    }
    ADD_FAILURE() << "no state frame";
    return {};
  }
};

TEST(BaseFirmware, StandbyIgnoresMotionCommands) {
  Bench b;
  b.drive(300, 0, 500);
  EXPECT_EQ(b.fw.linear_mmps(), 0);
  EXPECT_EQ(b.fw.counters().ignored_in_standby, 10u);
  EXPECT_EQ(b.fw.counters().valid_commands, 0u);
  EXPECT_EQ(b.fw.fault_bits(), 0);  // no watchdog in standby
  EXPECT_EQ(b.last_state().mode, agilex::ControlMode::kStandby);
}

TEST(BaseFirmware, FollowsValidCommandsAtItsAccelerationAndReportsOdometry) {
  Bench b;
  b.can_mode();
  b.drive(300, 0, 150);  // 1 m/s^2: 10 mm/s per 10 ms tick -> 300 mm/s after 300 ms
  EXPECT_EQ(b.fw.linear_mmps(), 150);
  b.drive(300, 0, 1850);  // 2 s in all
  EXPECT_EQ(b.fw.linear_mmps(), 300);
  // Travel: ramp 0..300 over 30 ticks (sum of 10..300 mm/s * 10 ms = 46.5 mm), then
  // 170 ticks at 300 mm/s (510 mm): 556.5 mm on both wheels.
  EXPECT_EQ(b.fw.left_pm(), 556'500'000'000);
  EXPECT_EQ(b.fw.right_pm(), b.fw.left_pm());
  agilex::OdometryFrame odo;
  ASSERT_EQ(agilex::decode(b.sent[b.sent.size() - 1], odo), agilex::DecodeError::kNone);
  EXPECT_EQ(odo.left_mm, 556);
  EXPECT_EQ(b.last_state().mode, agilex::ControlMode::kCan);
  EXPECT_EQ(b.last_state().state, agilex::VehicleState::kNormal);
}

TEST(BaseFirmware, TurnsWithTheWheelsApartByTheTrack) {
  Bench b;
  b.can_mode();
  b.drive(0, 1000, 2000);  // 1 rad/s after 250 ms (4 rad/s^2)
  EXPECT_EQ(b.fw.angular_mradps(), 1000);
  // right - left = yaw * track: each wheel moves +-w * 90 mm.
  EXPECT_EQ(b.fw.right_pm(), -b.fw.left_pm());
  const double yaw_rad = static_cast<double>(b.fw.right_pm() - b.fw.left_pm()) * 1e-12 / 0.180;
  // 25 ramp ticks (40..1000 mrad/s) then 175 ticks at 1 rad/s: 0.13 + 1.75 rad.
  EXPECT_NEAR(yaw_rad, 0.13 + 1.75, 1e-9);
}

TEST(BaseFirmware, ClampsToItsOwnLimits) {
  Bench b;
  b.can_mode();
  b.drive(5000, -9000, 2000);
  EXPECT_EQ(b.fw.target_linear_mmps(), 500);
  EXPECT_EQ(b.fw.target_angular_mradps(), -1200);
  b.drive(-5000, 0, 2000);
  EXPECT_EQ(b.fw.target_linear_mmps(), -100);
  EXPECT_LE(b.fw.counters().max_abs_linear_mmps, 500);
  EXPECT_LE(b.fw.counters().max_abs_angular_mradps, 1200);
}

TEST(BaseFirmware, IgnoresAndCountsBadFrames) {
  Bench b;
  b.can_mode();
  hal::CanFrame f = agilex::encode(agilex::MotionCommandFrame{400, 0, 1});
  f.data[7] ^= 0xFF;
  b.fw.on_frame(f);
  EXPECT_EQ(b.fw.counters().bad_checksum, 1u);
  f = agilex::encode(agilex::MotionCommandFrame{400, 0, 1});
  f.dlc = 6;
  b.fw.on_frame(f);
  EXPECT_EQ(b.fw.counters().bad_length, 1u);
  b.fw.on_frame(agilex::encode(agilex::MotionCommandFrame{200, 0, 5}));
  b.fw.on_frame(agilex::encode(agilex::MotionCommandFrame{400, 0, 5}));  // the same counter: stale
  EXPECT_EQ(b.fw.counters().repeated_counter, 1u);
  EXPECT_EQ(b.fw.counters().valid_commands, 1u);
  EXPECT_EQ(b.fw.target_linear_mmps(), 200);
  hal::CanFrame other;
  other.id = 0x123;
  other.dlc = 2;
  b.fw.on_frame(other);
  EXPECT_EQ(b.fw.counters().other_ids, 1u);
}

TEST(BaseFirmware, LostContactRampsToZeroAndLatchesUntilCleared) {
  Bench b;
  b.can_mode();
  b.drive(400, 0, 1000);
  ASSERT_EQ(b.fw.linear_mmps(), 400);
  const int64_t last_command_ms = b.fw.last_valid_command_ms();
  int ticks_to_latch = 0;
  while (b.fw.fault_bits() == 0 && ticks_to_latch < 100) {
    b.ticks(1);
    ++ticks_to_latch;
  }
  EXPECT_EQ(b.fw.fault_bits(), agilex::kFaultLostContact);
  EXPECT_EQ(b.fw.time_ms() - last_command_ms, 500);  // on the tick the timeout ends
  EXPECT_EQ(b.fw.target_linear_mmps(), 0);
  b.ticks(40);  // 400 mm/s at 1 m/s^2: 400 ms
  EXPECT_EQ(b.fw.linear_mmps(), 0);
  b.ticks(10);
  EXPECT_EQ(b.last_state().fault_bits, agilex::kFaultLostContact);
  EXPECT_EQ(b.last_state().state, agilex::VehicleState::kFault);
  b.drive(400, 0, 500);  // commands after the latch do nothing
  EXPECT_EQ(b.fw.linear_mmps(), 0);
  EXPECT_GT(b.fw.counters().ignored_in_fault, 0u);
  b.fw.on_frame(agilex::encode(agilex::ClearFaultsFrame{0}));
  EXPECT_EQ(b.fw.fault_bits(), 0);
  b.drive(400, 0, 200);
  EXPECT_GT(b.fw.linear_mmps(), 0);
  EXPECT_EQ(b.fw.counters().lost_contact, 1u);
}

TEST(BaseFirmware, TheWatchdogStartsWithCanControl) {
  Bench b;
  b.ticks(100);
  b.can_mode();  // and no command ever
  b.ticks(49);
  EXPECT_EQ(b.fw.fault_bits(), 0);
  b.ticks(1);
  EXPECT_EQ(b.fw.fault_bits(), agilex::kFaultLostContact);
}

TEST(BaseFirmware, SendsStateEvery100MsAndMotionAndOdometryEvery20Ms) {
  Bench b;
  b.ticks(100);  // 1 s
  int state = 0, motion = 0, odometry = 0;
  for (const hal::CanFrame& f : b.sent) {
    state += f.identifier() == agilex::kSystemStateId;
    motion += f.identifier() == agilex::kMotionStateId;
    odometry += f.identifier() == agilex::kOdometryId;
  }
  EXPECT_EQ(state, 10);
  EXPECT_EQ(motion, 50);
  EXPECT_EQ(odometry, 50);
  // The state frame's rolling counter counts.
  agilex::SystemStateFrame first;
  for (const hal::CanFrame& f : b.sent) {
    if (agilex::decode(f, first) == agilex::DecodeError::kNone) break;
  }
  EXPECT_EQ(b.last_state().counter, static_cast<uint8_t>(first.counter + 9));
}

TEST(BaseFirmware, EStopBrakesAndNeedsAClearAfterRelease) {
  Bench b;
  b.can_mode();
  b.drive(300, 0, 1000);
  b.fw.set_estop(true);
  b.drive(300, 0, 500);
  EXPECT_EQ(b.fw.linear_mmps(), 0);
  EXPECT_EQ(b.last_state().state, agilex::VehicleState::kEStop);
  b.fw.on_frame(agilex::encode(agilex::ClearFaultsFrame{0}));  // pressed: a clear does nothing
  b.drive(300, 0, 200);
  EXPECT_EQ(b.last_state().state, agilex::VehicleState::kEStop);
  b.fw.set_estop(false);
  b.drive(300, 0, 200);
  EXPECT_EQ(b.last_state().state, agilex::VehicleState::kEStop);  // released, not cleared
  EXPECT_EQ(b.fw.linear_mmps(), 0);
  b.fw.on_frame(agilex::encode(agilex::ClearFaultsFrame{0}));
  b.drive(300, 0, 200);
  EXPECT_EQ(b.last_state().state, agilex::VehicleState::kNormal);
  EXPECT_GT(b.fw.linear_mmps(), 0);
}

TEST(BaseFirmware, SlowAccelerationsOnAFastLoopStillRamp) {
  BaseFirmwareParams p;
  p.loop_period_us = 1000;
  p.linear_accel_mmps2 = 500;  // 0.5 mm/s per 1 ms tick: below the protocol's unit
  Bench b;
  b.fw.configure(p);
  b.can_mode();
  const auto drive_ms = [&](int ms) {
    for (int t = 0; t < ms; t += 50) {  // commands every 50 ms, the loop every 1 ms
      b.command(400, 0);
      b.ticks(50);
    }
  };
  drive_ms(400);
  EXPECT_EQ(b.fw.linear_mmps(), 200);  // 0.5 m/s^2 for 0.4 s
  drive_ms(600);
  EXPECT_EQ(b.fw.linear_mmps(), 400);  // reached at 0.8 s
}

}  // namespace
}  // namespace ahead::sim
