// hal::Base: the mobile base. Velocity commands in, odometry out; non-blocking.
#pragma once

#include "hal/types.hpp"
#include "rt/status.hpp"

namespace ahead::hal {

class Base {
 public:
  virtual ~Base() = default;
  virtual const BaseLimits& limits() const noexcept = 0;
  // Sets the velocity setpoint; the base applies its own limits.
  virtual rt::Status send_velocity(const VelocityCommand& command) noexcept = 0;
  virtual rt::Status read_odometry(OdometrySample& out) noexcept = 0;
};

}  // namespace ahead::hal
