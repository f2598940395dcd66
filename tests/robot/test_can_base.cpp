// The CAN base driver (hal::Base over CAN) against the emulated base firmware, both
// stepped in one thread over an in-process loopback bus on a simulated clock.
#include <gtest/gtest.h>

#include <sys/socket.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include "hal/agilex_protocol.hpp"
#include "hal/can_base.hpp"
#include "hal/can_loopback.hpp"
#include "hal/socketcan.hpp"
#include "rt/clock.hpp"
#include "sim_hal/base_firmware.hpp"

namespace ahead::hal {
namespace {

constexpr int64_t kMs = 1'000'000;

// The bus stamps frames on the simulated clock, and the driver judges ages on it.
struct Rig {
  CanLoopback bus;
  rt::SimulatedClock clock{0};
  CanBase base{bus.a(), CanBaseParams{}, &clock, &clock};
  sim::BaseFirmware firmware;
  bool base_alive = true;
  bool deliver_to_base = true;  // false: frames to the base are lost

  Rig() {
    bus.set_clock(&clock);
    firmware.configure(sim::BaseFirmwareParams{});
  }
  // The base's 10 ms loop, n times, on the shared simulated time.
  void base_ticks(int n) {
    for (int i = 0; i < n; ++i) {
      clock.advance_ns(10 * kMs);
      CanRxFrame rx;
      while (bus.b().receive(rx)) {
        if (base_alive && deliver_to_base) firmware.on_frame(rx.frame);
      }
      if (!base_alive) continue;
      std::array<CanFrame, sim::BaseFirmware::kMaxFramesPerTick> out;
      const int k = firmware.tick(out);
      for (int j = 0; j < k; ++j) (void)bus.b().send(out[static_cast<size_t>(j)], std::numeric_limits<int64_t>::max());
    }
  }
  // enable(), then until the base's next state frame says CAN control (up to 100 ms).
  void enable_and_wait() {
    ASSERT_TRUE(base.enable());
    base_ticks(11);
    ASSERT_EQ(status().state, BaseState::kEnabled);
  }
  BaseStatus status() {
    BaseStatus s;
    EXPECT_TRUE(base.read_status(s));
    return s;
  }
  // The controller's 50 ms tick: the base runs, then the host reads and commands.
  rt::Status control_tick(double linear_mps, double angular_radps) {
    base_ticks(5);
    BaseStatus s;
    (void)base.read_status(s);
    return base.send_velocity(VelocityCommand{clock.now_ns(), linear_mps, angular_radps, false});
  }
};

TEST(CanBase, IsLostUntilTheBaseSpeaksThenDisabledUntilEnabled) {
  Rig r;
  EXPECT_EQ(r.status().state, BaseState::kLost);
  EXPECT_FALSE(r.base.enable());
  EXPECT_EQ(r.base.send_velocity(VelocityCommand{0, 0.2, 0, false}).code(), rt::StatusCode::kUnavailable);
  r.base_ticks(10);
  EXPECT_EQ(r.status().state, BaseState::kDisabled);
  ASSERT_TRUE(r.base.enable());
  r.base_ticks(10);
  EXPECT_EQ(r.firmware.mode(), agilex::ControlMode::kCan);
  EXPECT_EQ(r.status().state, BaseState::kEnabled);
  EXPECT_EQ(r.base.stats().mode_requests, 1u);
}

TEST(CanBase, DrivesTheBaseAndIntegratesItsOdometry) {
  Rig r;
  r.base_ticks(10);
  r.base.set_odometry_origin(Pose2D{1.0, 2.0, 0.5});
  r.enable_and_wait();
  for (int i = 0; i < 60; ++i) ASSERT_TRUE(r.control_tick(0.3, 0.0));  // 3 s
  OdometrySample odo;
  ASSERT_TRUE(r.base.read_odometry(odo));
  EXPECT_NEAR(odo.linear_mps, 0.3, 1e-9);
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(r.control_tick(0.0, 0.0));  // stopped: the travel stays put
  ASSERT_TRUE(r.base.read_odometry(odo));
  EXPECT_EQ(odo.linear_mps, 0.0);
  // The driver's pose: along yaw 0.5 from (1, 2) by the wheels' travel (mm resolution).
  const double travelled_m = static_cast<double>(r.firmware.left_pm()) * 1e-12;
  EXPECT_GT(travelled_m, 0.8);
  EXPECT_NEAR(odo.pose.x_m, 1.0 + travelled_m * std::cos(0.5), 1e-3);
  EXPECT_NEAR(odo.pose.y_m, 2.0 + travelled_m * std::sin(0.5), 1e-3);
  EXPECT_NEAR(odo.pose.yaw_rad, 0.5, 1e-9);
  // Stamped on the loop's clock: at most a frame period old.
  EXPECT_LE(r.clock.now_ns() - odo.stamp_ns, 20 * kMs);
  EXPECT_GE(r.clock.now_ns() - odo.stamp_ns, 0);
  EXPECT_EQ(r.base.stats().bad_frames, 0u);
}

TEST(CanBase, TurnsTheWayTheBaseTurns) {
  Rig r;
  r.base_ticks(10);
  r.enable_and_wait();
  for (int i = 0; i < 40; ++i) ASSERT_TRUE(r.control_tick(0.0, 1.0));
  r.base_ticks(2);
  OdometrySample odo;
  ASSERT_TRUE(r.base.read_odometry(odo));
  const double yaw_rad = static_cast<double>(r.firmware.right_pm() - r.firmware.left_pm()) * 1e-12 / 0.18;
  EXPECT_NEAR(odo.pose.yaw_rad, wrap_angle(yaw_rad), 0.02);  // mm wheel resolution over a 0.18 m track
  EXPECT_NEAR(odo.angular_radps, 1.0, 1e-9);
}

TEST(CanBase, ClampsCommandsAndNeverSendsANonFiniteOne) {
  Rig r;
  r.base_ticks(10);
  r.enable_and_wait();
  EXPECT_TRUE(r.control_tick(5.0, -9.0));
  r.base_ticks(1);
  EXPECT_EQ(r.firmware.target_linear_mmps(), 500);
  EXPECT_EQ(r.firmware.target_angular_mradps(), -1200);
  EXPECT_EQ(r.control_tick(std::nan(""), 0.2).code(), rt::StatusCode::kInvalidArgument);
  r.base_ticks(1);
  EXPECT_EQ(r.firmware.target_linear_mmps(), 0);
  EXPECT_EQ(r.firmware.target_angular_mradps(), 0);
}

TEST(CanBase, ResendsTheModeSwitchWhileTheBaseStaysInStandby) {
  Rig r;
  r.base_ticks(10);
  r.deliver_to_base = false;  // the first mode frame is lost
  ASSERT_TRUE(r.base.enable());
  r.base_ticks(1);
  r.deliver_to_base = true;
  EXPECT_EQ(r.control_tick(0.2, 0.0).code(), rt::StatusCode::kUnavailable);  // not in CAN control yet
  for (int i = 0; i < 4; ++i) (void)r.control_tick(0.2, 0.0);
  EXPECT_EQ(r.firmware.mode(), agilex::ControlMode::kCan);
  EXPECT_GE(r.base.stats().mode_requests, 2u);
  EXPECT_TRUE(r.control_tick(0.2, 0.0));
}

TEST(CanBase, ReportsTheLostContactFaultAndClearsOnlyWhenTold) {
  Rig r;
  r.base_ticks(10);
  r.enable_and_wait();
  for (int i = 0; i < 20; ++i) ASSERT_TRUE(r.control_tick(0.3, 0.0));
  r.base_ticks(60);  // the host goes silent for 600 ms: the base latches lost contact
  BaseStatus s = r.status();
  EXPECT_EQ(s.state, BaseState::kFault);
  EXPECT_EQ(s.fault_bits, kBaseFaultLostContact);
  EXPECT_EQ(r.control_tick(0.3, 0.0).code(), rt::StatusCode::kUnavailable);
  EXPECT_TRUE(r.control_tick(0.0, 0.0));  // zero is fine in any state
  for (int i = 0; i < 20; ++i) (void)r.control_tick(0.0, 0.0);
  EXPECT_EQ(r.status().state, BaseState::kFault);  // latched: the driver never clears by itself
  EXPECT_EQ(r.base.stats().clear_requests, 0u);
  ASSERT_TRUE(r.base.clear_faults());
  (void)r.control_tick(0.0, 0.0);
  (void)r.control_tick(0.0, 0.0);
  EXPECT_EQ(r.status().state, BaseState::kEnabled);
  EXPECT_TRUE(r.control_tick(0.3, 0.0));
}

TEST(CanBase, ASilentBaseIsLostAfterTheStatusTimeout) {
  Rig r;
  r.base_ticks(10);
  r.enable_and_wait();
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(r.control_tick(0.2, 0.0));
  r.base_alive = false;
  const int64_t last_state_ns = r.base.stats().last_state_ns;
  int64_t lost_at = -1;
  for (int i = 0; i < 50 && lost_at < 0; ++i) {
    r.base_ticks(1);
    if (r.status().state == BaseState::kLost) lost_at = r.clock.now_ns();
  }
  ASSERT_GE(lost_at, 0);
  EXPECT_GT(lost_at - last_state_ns, 300 * kMs);
  EXPECT_LE(lost_at - last_state_ns, 310 * kMs);
  EXPECT_EQ(r.base.stats().lost_events, 1u);
  EXPECT_EQ(r.base.stats().lost_detected_ns, lost_at);
  EXPECT_EQ(r.base.send_velocity(VelocityCommand{0, 0.2, 0, false}).code(), rt::StatusCode::kUnavailable);
}

TEST(CanBase, ABusThatRefusesOurFramesIsAHostFault) {
  Rig r;
  r.base_ticks(10);
  r.enable_and_wait();
  // Nobody drains the base's side: the loopback queue fills, sends are dropped.
  int refused = 0;
  for (int i = 0; i < 1000 && r.status().state != BaseState::kFault; ++i) {
    if (!r.base.send_velocity(VelocityCommand{0, 0.1, 0, false})) ++refused;
  }
  const BaseStatus s = r.status();
  EXPECT_EQ(s.state, BaseState::kFault);
  EXPECT_EQ(s.fault_bits & kBaseFaultCanBus, kBaseFaultCanBus);
  EXPECT_GE(r.base.stats().commands_dropped, static_cast<uint64_t>(kCanTxDropsToFault));
  EXPECT_GE(refused, static_cast<int>(kCanTxDropsToFault));
}

// The fault matrix's figures (README): how long a bus-off and a transmit queue that stays
// full (ENOBUFS on SocketCAN) take to become the host fault that stops the loop
// (SAFE_STOP base_fault in the same tick: Supervisor.DeadWorkersAndBaseFaults...).
TEST(CanBase, ABusOffIsAHostFaultAtTheNextCommand) {
  Rig r;
  r.base_ticks(10);
  r.enable_and_wait();
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(r.control_tick(0.3, 0.0));
  r.base_alive = false;  // a data frame read after the error frame would end the bus-off
  const int64_t at_ns = r.clock.now_ns();
  CanFrame bus_off;
  bus_off.id = CanFrame::kErrorFlag | kCanErrBusOff;
  bus_off.dlc = 8;
  ASSERT_TRUE(r.bus.b().send(bus_off, std::numeric_limits<int64_t>::max()));
  (void)r.control_tick(0.3, 0.0);  // reads the error frame; the command's send sees the bus off
  const BaseStatus s = r.status();
  EXPECT_EQ(s.state, BaseState::kFault);
  EXPECT_EQ(s.fault_bits & kBaseFaultCanBus, kBaseFaultCanBus);
  EXPECT_LE(r.clock.now_ns() - at_ns, 50 * kMs) << "within one 50 ms control tick";
  EXPECT_EQ(r.base.send_velocity(VelocityCommand{0, 0.3, 0, false}).code(), rt::StatusCode::kUnavailable);
  std::printf("bus-off: host fault 0x%04x %lld ms after the error frame\n", static_cast<unsigned>(s.fault_bits),
              static_cast<long long>((r.clock.now_ns() - at_ns) / kMs));
}

TEST(CanBase, ATransmitQueueThatStaysFullIsAHostFaultAfterFiveDropsInARow) {
  Rig r;
  r.base_ticks(10);
  r.enable_and_wait();
  // Nobody drains the base's side: fill the queue until the first command is dropped.
  int sent = 0;
  while (r.base.send_velocity(VelocityCommand{r.clock.now_ns(), 0.1, 0, false}) && sent < 100000) ++sent;
  const int64_t first_drop_ns = r.clock.now_ns();
  int ticks = 0;
  BaseStatus s = r.status();
  while (s.state != BaseState::kFault && ticks < 20) {  // then one command per 50 ms tick
    r.clock.advance_ns(50 * kMs);
    ++ticks;
    (void)r.base.send_velocity(VelocityCommand{r.clock.now_ns(), 0.1, 0, false});
    s = r.status();
  }
  EXPECT_EQ(s.state, BaseState::kFault);
  EXPECT_EQ(s.fault_bits & kBaseFaultCanBus, kBaseFaultCanBus);
  EXPECT_EQ(r.base.stats().commands_dropped, static_cast<uint64_t>(kCanTxDropsToFault));
  EXPECT_EQ(ticks, static_cast<int>(kCanTxDropsToFault) - 1) << "the fifth drop in a row";
  std::printf("full transmit queue: %d commands queued, host fault %lld ms after the first drop (%u drops in a row)\n",
              sent, static_cast<long long>((r.clock.now_ns() - first_drop_ns) / kMs),
              static_cast<unsigned>(kCanTxDropsToFault));
}

TEST(CanBase, DisableSendsZeroThenStandby) {
  Rig r;
  r.base_ticks(10);
  r.enable_and_wait();
  for (int i = 0; i < 20; ++i) ASSERT_TRUE(r.control_tick(0.3, 0.0));
  ASSERT_TRUE(r.base.disable());
  r.base_ticks(1);
  EXPECT_EQ(r.firmware.mode(), agilex::ControlMode::kStandby);
  EXPECT_EQ(r.firmware.target_linear_mmps(), 0);
  EXPECT_EQ(r.base.send_velocity(VelocityCommand{0, 0.2, 0, false}).code(), rt::StatusCode::kUnavailable);
}

TEST(CanBase, ABaseThatLeavesCanControlIsNotTakenBack) {
  Rig r;
  r.base_ticks(10);
  r.enable_and_wait();
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(r.control_tick(0.3, 0.0));
  // Someone else (an operator, the base's remote) switches it to standby.
  r.firmware.on_frame(agilex::encode(agilex::ControlModeFrame{agilex::ControlMode::kStandby}));
  for (int i = 0; i < 10; ++i) (void)r.control_tick(0.3, 0.0);
  EXPECT_EQ(r.firmware.mode(), agilex::ControlMode::kStandby);  // the driver did not switch it back
  const BaseStatus s = r.status();
  EXPECT_EQ(s.state, BaseState::kFault);
  EXPECT_EQ(s.fault_bits & kBaseFaultLeftCanControl, kBaseFaultLeftCanControl);
  EXPECT_EQ(r.control_tick(0.3, 0.0).code(), rt::StatusCode::kUnavailable);
  ASSERT_TRUE(r.base.clear_faults());  // the operator's explicit request takes control again
  for (int i = 0; i < 5; ++i) (void)r.control_tick(0.0, 0.0);
  EXPECT_EQ(r.firmware.mode(), agilex::ControlMode::kCan);
  EXPECT_EQ(r.status().state, BaseState::kEnabled);
}

TEST(CanBase, AgesAreJudgedOnTheBusClockWhateverTheLoopClockSays) {
  // The set-up runs before the loop's clock exists; the loop's clock then starts at 50 ms
  // while the bus's reads much later: a silent base is still lost after 300 ms.
  rt::SimulatedClock bus_clock{3'000'000'000'000};
  rt::SimulatedClock loop_clock{50 * kMs};
  CanLoopback bus;
  bus.set_clock(&bus_clock);
  CanBase base(bus.a(), CanBaseParams{}, nullptr, &bus_clock);
  (void)bus.b().send(agilex::encode(agilex::SystemStateFrame{}), INT64_MAX);
  std::string error;
  ASSERT_TRUE(base.wait_for_base(100 * kMs, error)) << error;
  base.set_clock(&loop_clock);
  BaseStatus s;
  ASSERT_TRUE(base.read_status(s));
  EXPECT_EQ(s.state, BaseState::kDisabled);
  EXPECT_EQ(s.stamp_ns, 50 * kMs);  // reported on the loop's clock
  bus_clock.advance_ns(290 * kMs);
  loop_clock.advance_ns(290 * kMs);
  ASSERT_TRUE(base.read_status(s));
  EXPECT_EQ(s.state, BaseState::kDisabled);
  bus_clock.advance_ns(20 * kMs);
  loop_clock.advance_ns(20 * kMs);
  ASSERT_TRUE(base.read_status(s));
  EXPECT_EQ(s.state, BaseState::kLost);
  EXPECT_EQ(base.stats().lost_detected_ns, 360 * kMs);
  EXPECT_EQ(base.stats().lost_last_state_ns, 50 * kMs);
  EXPECT_FALSE(base.enable());
}

TEST(CanBase, WheelCountersWrapWithoutAJump) {
  rt::SimulatedClock clock{0};
  CanLoopback bus;
  bus.set_clock(&clock);
  CanBase base(bus.a(), CanBaseParams{}, &clock, &clock);
  constexpr int32_t kMax = std::numeric_limits<int32_t>::max();
  constexpr int32_t kMin = std::numeric_limits<int32_t>::min();
  // Both wheels forward 10 mm per frame across the int32 wrap: 5 frames, 40 mm.
  for (int32_t left : {kMax - 20, kMax - 10, kMax, kMin + 9, kMin + 19}) {
    const int32_t right = left;
    (void)bus.b().send(agilex::encode(agilex::OdometryFrame{left, right}), INT64_MAX);
  }
  OdometrySample odo;
  ASSERT_TRUE(base.read_odometry(odo));
  EXPECT_NEAR(odo.pose.x_m, 0.040, 1e-12);
  EXPECT_NEAR(odo.pose.y_m, 0.0, 1e-12);
  EXPECT_NEAR(odo.pose.yaw_rad, 0.0, 1e-12);
}

// The same driver over the SocketCAN backend: a socketpair carries 16-byte can_frames
// between it and the firmware (what the kernel's AF_CAN would), with the host's filters.
TEST(CanBase, DrivesTheBaseOverASocketCanDescriptor) {
  int fds[2];
  ASSERT_EQ(socketpair(AF_UNIX, SOCK_SEQPACKET, 0, fds), 0);
  constexpr uint32_t kMask = CanFrame::kStandardMask | CanFrame::kExtendedFlag | CanFrame::kRemoteFlag;
  const CanFilter host_filters[] = {
      {agilex::kSystemStateId, kMask}, {agilex::kMotionStateId, kMask}, {agilex::kOdometryId, kMask}};
  SocketCanBus host, base_side;
  ASSERT_TRUE(host.adopt_fd(fds[0], host_filters, "can0"));
  ASSERT_TRUE(base_side.adopt_fd(fds[1], {}, "base"));
  rt::SimulatedClock clock{0};
  CanBase base(host, CanBaseParams{}, &clock);
  sim::BaseFirmware firmware;
  firmware.configure(sim::BaseFirmwareParams{});
  const auto base_ticks = [&](int n) {
    for (int i = 0; i < n; ++i) {
      clock.advance_ns(10 * kMs);
      CanRxFrame rx;
      while (base_side.receive(rx)) firmware.on_frame(rx.frame);
      std::array<CanFrame, sim::BaseFirmware::kMaxFramesPerTick> out;
      const int k = firmware.tick(out);
      for (int j = 0; j < k; ++j) ASSERT_TRUE(base_side.send(out[static_cast<size_t>(j)], INT64_MAX));
    }
  };
  base_ticks(11);
  ASSERT_TRUE(base.enable());
  base_ticks(11);
  BaseStatus status;
  ASSERT_TRUE(base.read_status(status));
  ASSERT_EQ(status.state, BaseState::kEnabled);
  for (int i = 0; i < 40; ++i) {
    base_ticks(5);
    ASSERT_TRUE(base.send_velocity(VelocityCommand{clock.now_ns(), 0.25, 0.0, false}));
  }
  base_ticks(2);
  OdometrySample odo;
  ASSERT_TRUE(base.read_odometry(odo));
  EXPECT_NEAR(odo.linear_mps, 0.25, 1e-9);
  EXPECT_GT(odo.pose.x_m, 0.3);
  EXPECT_EQ(firmware.counters().bad_checksum, 0u);
  EXPECT_EQ(firmware.counters().valid_commands, 40u);
  EXPECT_EQ(base.stats().bad_frames + base.stats().other_frames, 0u);
}

}  // namespace
}  // namespace ahead::hal
