// hal::Base: the mobile base. Velocity commands in, odometry out; non-blocking.
#pragma once

#include "hal/types.hpp"
#include "rt/status.hpp"

namespace ahead::hal {

struct BaseLimits {
  double radius_m = 0.1;                 // footprint disc (HA-VLN agent radius)
  double max_linear_mps = 0.5;
  double max_reverse_mps = 0.1;
  double max_angular_radps = 1.2;
  double max_linear_accel_mps2 = 1.0;
  double max_angular_accel_radps2 = 4.0;
};

class Base {
 public:
  virtual ~Base() = default;
  virtual const BaseLimits& limits() const noexcept = 0;
  // Sets the velocity setpoint; the base applies its own limits.
  virtual rt::Status send_velocity(const VelocityCommand& command) noexcept = 0;
  virtual rt::Status read_odometry(OdometrySample& out) noexcept = 0;
};

}  // namespace ahead::hal
