// BaseFirmware: the emulated robot base's firmware core, written the way base firmware
// is: a fixed-rate loop, integer fixed-point arithmetic (mm, mm/s, mrad/s, pm), no
// allocation, frames in and frames out (hal/agilex_protocol.hpp). Behaviour:
//  - Starts in standby; the control-mode frame (0x421) switches CAN control on and off.
//    Motion commands in standby are ignored (counted).
//  - A motion command (0x111) is valid when its length and checksum are right and its
//    rolling counter differs from the last accepted one (a repeat is stale); bad frames
//    are ignored and counted.
//  - In CAN control, command_timeout_ms (500) without a valid command (one the state
//    ignores, in e-stop say, still counts as contact): the target speed goes to zero and
//    fault 0x0200 (lost contact) latches until the clear frame (0x441).
//  - A differential-drive plant: speed and yaw rate approach the target at the
//    acceleration limits (in um/s, so every step is exact); the wheels' travel integrates
//    exactly in pm, reported in mm.
//  - Sends system state (0x211) every 100 ms, motion state (0x221) and odometry (0x311)
//    every 20 ms.
// The process around it (sim_hal/base_emulator.hpp) owns the bus and the clock.
#pragma once

#include <cstdint>
#include <span>

#include "hal/agilex_protocol.hpp"
#include "hal/can.hpp"

namespace ahead::sim {

struct BaseFirmwareParams {
  int32_t loop_period_us = 10'000;  // 100 Hz; whole milliseconds dividing 20 ms
  int32_t command_timeout_ms = 500;
  int32_t max_linear_mmps = 500;
  int32_t max_reverse_mmps = 100;
  int32_t max_angular_mradps = 1200;
  int32_t linear_accel_mmps2 = 1000;
  int32_t angular_accel_mradps2 = 4000;
  int32_t wheel_track_mm = 180;
  uint16_t battery_dv = 252;  // 25.2 V
};

struct BaseFirmwareCounters {
  uint64_t frames = 0;              // every frame received
  uint64_t valid_commands = 0;      // motion commands followed
  uint64_t bad_checksum = 0;        // motion commands with a wrong b7
  uint64_t bad_length = 0;          // our ids with a wrong dlc, or out-of-range values
  uint64_t repeated_counter = 0;    // motion commands repeating the last counter
  uint64_t ignored_in_standby = 0;  // valid motion commands while not in CAN control
  uint64_t ignored_in_fault = 0;    // ... while faulted or in e-stop
  uint64_t other_ids = 0;           // frames that are not for the base
  uint64_t mode_changes = 0;
  uint64_t clears = 0;
  uint64_t lost_contact = 0;        // times the lost-contact fault latched
  int32_t max_abs_linear_mmps = 0;  // the fastest the plant went (runaway check)
  int32_t max_abs_angular_mradps = 0;
};

class BaseFirmware {
 public:
  // Most frames one tick sends (system state, motion state, odometry).
  static constexpr int kMaxFramesPerTick = 3;

  void configure(const BaseFirmwareParams& params) noexcept;
  void on_frame(const hal::CanFrame& frame) noexcept;
  // One loop period: watchdog, plant, periodic frames. Returns how many frames of out to send.
  int tick(std::span<hal::CanFrame, kMaxFramesPerTick> out) noexcept;
  // The e-stop button: the base brakes and ignores motion commands until the button is
  // released and a clear frame (0x441) arrives.
  void set_estop(bool pressed) noexcept;

  int64_t time_ms() const noexcept { return time_us_ / 1000; }
  hal::agilex::ControlMode mode() const noexcept { return mode_; }
  hal::agilex::VehicleState vehicle_state() const noexcept;
  uint16_t fault_bits() const noexcept { return fault_bits_; }
  int32_t target_linear_mmps() const noexcept { return target_linear_mmps_; }  // what the motors are told
  int32_t target_angular_mradps() const noexcept { return target_angular_mradps_; }
  int32_t linear_mmps() const noexcept { return static_cast<int32_t>(linear_umps_ / 1000); }  // what the plant does
  int32_t angular_mradps() const noexcept { return static_cast<int32_t>(angular_uradps_ / 1000); }
  int64_t left_pm() const noexcept { return left_pm_; }  // wheel travel, picometres (exact)
  int64_t right_pm() const noexcept { return right_pm_; }
  // The last valid command (contact with the host); -1: none yet.
  int64_t last_valid_command_ms() const noexcept { return last_command_us_ < 0 ? -1 : last_command_us_ / 1000; }
  const BaseFirmwareCounters& counters() const noexcept { return counters_; }

 private:
  bool may_move() const noexcept;

  BaseFirmwareParams params_;
  BaseFirmwareCounters counters_;
  int64_t time_us_ = 0;
  hal::agilex::ControlMode mode_ = hal::agilex::ControlMode::kStandby;
  bool estop_ = false;          // the button is pressed
  bool estop_latched_ = false;  // ... was pressed: e-stop until released and cleared
  uint16_t fault_bits_ = 0;
  bool have_counter_ = false;
  uint8_t last_counter_ = 0;
  int64_t last_command_us_ = -1;
  int64_t watchdog_from_us_ = 0;  // the timeout counts from the last valid command or the switch to CAN control
  int32_t target_linear_mmps_ = 0, target_angular_mradps_ = 0;
  // The plant's speeds one unit finer than the protocol's, so any acceleration limit and
  // loop period give a non-zero step per tick.
  int64_t linear_umps_ = 0, angular_uradps_ = 0;
  int64_t left_pm_ = 0, right_pm_ = 0;  // um/s times us: exact integer travel
  uint8_t state_counter_ = 0;
};

}  // namespace ahead::sim
