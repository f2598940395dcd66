// The robot base's CAN protocol (AgileX Scout/Tracer "v2" style; CAN 2.0B, 500 kbit/s,
// standard 11-bit identifiers, big-endian signals). Pure codec: frames in, values out,
// shared by the host driver (hal/can_base.hpp) and the emulated base firmware
// (sim_hal/base_firmware.hpp). hal/agilex_base.dbc describes the same frames for CAN tools.
//
//   0x421 control mode   host->base  on demand   b0 mode: 0 standby, 1 CAN control
//   0x111 motion command host->base  every tick  b0-1 int16 linear (mm/s), b2-3 int16 angular
//                                                (mrad/s), b4-5 0, b6 counter, b7 checksum
//   0x211 system state   base->host  100 ms      b0 state (0 normal, 1 e-stop, 2 fault), b1 mode,
//                                                b2-3 uint16 battery (0.1 V), b4-5 uint16 fault
//                                                bits, b6 0, b7 counter
//   0x221 motion state   base->host  20 ms       b0-1 int16 linear (mm/s), b2-3 int16 angular (mrad/s)
//   0x311 odometry       base->host  20 ms       b0-3 int32 left wheel, b4-7 int32 right wheel (mm)
//   0x441 clear faults   host->base  on demand   b0 0: clear all (a latched lost contact too)
#pragma once

#include <cstdint>

#include "hal/can.hpp"

namespace ahead::hal::agilex {

inline constexpr uint32_t kControlModeId = 0x421;
inline constexpr uint32_t kMotionCommandId = 0x111;
inline constexpr uint32_t kSystemStateId = 0x211;
inline constexpr uint32_t kMotionStateId = 0x221;
inline constexpr uint32_t kOdometryId = 0x311;
inline constexpr uint32_t kClearFaultsId = 0x441;

inline constexpr int64_t kSystemStatePeriodNs = 100'000'000;
inline constexpr int64_t kMotionStatePeriodNs = 20'000'000;
inline constexpr int64_t kOdometryPeriodNs = 20'000'000;

enum class ControlMode : uint8_t { kStandby = 0, kCan = 1 };
enum class VehicleState : uint8_t { kNormal = 0, kEStop = 1, kFault = 2 };

// Fault bits of 0x211 (the AgileX layout where it defines one).
inline constexpr uint16_t kFaultLostContact = 0x0200;  // no valid motion command for 500 ms (latched)

struct ControlModeFrame {
  ControlMode mode = ControlMode::kStandby;
};
struct MotionCommandFrame {
  int16_t linear_mmps = 0;
  int16_t angular_mradps = 0;
  uint8_t counter = 0;
};
struct SystemStateFrame {
  VehicleState state = VehicleState::kNormal;
  ControlMode mode = ControlMode::kStandby;
  uint16_t battery_dv = 0;  // 0.1 V
  uint16_t fault_bits = 0;
  uint8_t counter = 0;
};
struct MotionStateFrame {
  int16_t linear_mmps = 0;
  int16_t angular_mradps = 0;
};
struct OdometryFrame {
  int32_t left_mm = 0;
  int32_t right_mm = 0;
};
struct ClearFaultsFrame {
  uint8_t which = 0;  // 0: all
};

// ((id & 0xFF) + (id >> 8) + dlc + sum(data[0 .. dlc-2])) mod 256: the motion command's b7.
uint8_t checksum(const CanFrame& frame) noexcept;

CanFrame encode(const ControlModeFrame& f) noexcept;
CanFrame encode(const MotionCommandFrame& f) noexcept;  // fills the checksum
CanFrame encode(const SystemStateFrame& f) noexcept;
CanFrame encode(const MotionStateFrame& f) noexcept;
CanFrame encode(const OdometryFrame& f) noexcept;
CanFrame encode(const ClearFaultsFrame& f) noexcept;

enum class DecodeError : uint8_t {
  kNone,
  kWrongId,      // not this frame (or an extended / remote / error frame)
  kWrongLength,  // dlc other than the frame's
  kBadChecksum,  // the motion command's b7
  kBadValue,     // an enumeration out of range
};
const char* decode_error_name(DecodeError error);

DecodeError decode(const CanFrame& frame, ControlModeFrame& out) noexcept;
DecodeError decode(const CanFrame& frame, MotionCommandFrame& out) noexcept;
DecodeError decode(const CanFrame& frame, SystemStateFrame& out) noexcept;
DecodeError decode(const CanFrame& frame, MotionStateFrame& out) noexcept;
DecodeError decode(const CanFrame& frame, OdometryFrame& out) noexcept;
DecodeError decode(const CanFrame& frame, ClearFaultsFrame& out) noexcept;

// SI value -> the protocol's milli-units, rounded to nearest and saturated to int16
// (non-finite -> 0, so a NaN can never become a speed).
int16_t to_milli(double value) noexcept;
constexpr double from_milli(int32_t milli) { return static_cast<double>(milli) * 1e-3; }

}  // namespace ahead::hal::agilex
