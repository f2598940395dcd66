// Plain data crossing the HAL: poses, velocity commands, odometry. REP-103 frames:
// metres, radians, x forward, y left, z up, yaw counter-clockwise from the world x axis.
#pragma once

#include <cmath>
#include <cstdint>
#include <numbers>

namespace ahead::hal {

struct Pose2D {
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
};

struct VelocityCommand {
  int64_t stamp_ns = 0;
  double linear_mps = 0.0;      // forward speed
  double angular_radps = 0.0;   // yaw rate, counter-clockwise positive
  bool stop_episode = false;    // the agent declares it has arrived (HA-VLN STOP)
};

struct OdometrySample {
  int64_t stamp_ns = 0;
  Pose2D pose;                 // odometry frame (the simulator's is the world frame)
  double linear_mps = 0.0;     // measured forward speed
  double angular_radps = 0.0;  // measured yaw rate
};

// What the base can do (the planners and the simulated plant both respect it).
struct BaseLimits {
  double radius_m = 0.1;                 // footprint disc (HA-VLN agent radius)
  double max_linear_mps = 0.5;
  double max_reverse_mps = 0.1;
  double max_angular_radps = 1.2;
  double max_linear_accel_mps2 = 1.0;
  double max_angular_accel_radps2 = 4.0;
};

// Wraps an angle to (-pi, pi].
inline double wrap_angle(double a_rad) {
  a_rad = std::remainder(a_rad, 2.0 * std::numbers::pi);
  return a_rad <= -std::numbers::pi ? a_rad + 2.0 * std::numbers::pi : a_rad;
}

}  // namespace ahead::hal
