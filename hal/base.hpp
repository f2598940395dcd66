// hal::Base: the mobile base. Velocity commands in, odometry and status out; every call
// non-blocking. The contract every backend (simulated, CAN) keeps:
//  - Motion only while enabled: a base starts disabled, and send_velocity() is refused
//    (kUnavailable) unless enable() succeeded and the base is neither in e-stop nor in
//    fault. disable() commands zero first.
//  - The base enforces its own command timeout: with no valid command for
//    command_timeout_ns() it ramps to zero by itself and latches kLostContact, so a dead
//    controller cannot leave it moving. clear_faults() clears latched faults.
//  - read_status() tells the loop the base's state (enabled, e-stop, fault, or lost when
//    the base stopped answering) each tick.
#pragma once

#include <cstdint>

#include "hal/types.hpp"
#include "rt/status.hpp"

namespace ahead::hal {

enum class BaseState : uint8_t {
  kDisabled,  // accepts no motion command (start-up, after disable())
  kEnabled,   // follows send_velocity()
  kEStop,     // the base's emergency stop: it brakes and ignores commands until released and cleared
  kFault,     // a latched fault (fault_bits): stopped until clear_faults()
  kLost,      // the host hears nothing from the base (CAN: no state frame within its timeout)
};
const char* base_state_name(BaseState state);

// Fault bits (the AgileX protocol's layout where it has one).
inline constexpr uint16_t kBaseFaultLostContact = 0x0200;  // no valid command within the timeout

struct BaseStatus {
  int64_t stamp_ns = 0;
  BaseState state = BaseState::kDisabled;
  uint16_t fault_bits = 0;
  // What a real base reports besides (telemetry only; the loop does not read them).
  uint8_t control_mode = 0;  // AgileX: 0 standby, 1 CAN, 2 remote control
  float battery_v = -1.0f;   // -1: not reported (the simulated base)
};

class Base {
 public:
  virtual ~Base() = default;
  virtual const BaseLimits& limits() const noexcept = 0;
  virtual rt::Status enable() noexcept = 0;
  virtual rt::Status disable() noexcept = 0;
  virtual rt::Status clear_faults() noexcept = 0;
  virtual int64_t command_timeout_ns() const noexcept = 0;
  // Sets the velocity setpoint; the base applies its own limits. Refused unless enabled.
  virtual rt::Status send_velocity(const VelocityCommand& command) noexcept = 0;
  virtual rt::Status read_odometry(OdometrySample& out) noexcept = 0;
  virtual rt::Status read_status(BaseStatus& out) noexcept = 0;
};

inline const char* base_state_name(BaseState state) {
  switch (state) {
    case BaseState::kDisabled: return "disabled";
    case BaseState::kEnabled: return "enabled";
    case BaseState::kEStop: return "e-stop";
    case BaseState::kFault: return "fault";
    case BaseState::kLost: return "lost";
  }
  return "?";
}

}  // namespace ahead::hal
