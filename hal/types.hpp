// Plain data crossing the HAL: points, poses, velocity commands, odometry. REP-103 frames:
// metres, radians, x forward, y left, z up, yaw counter-clockwise from the world x axis.
#pragma once

#include <cmath>
#include <cstdint>
#include <numbers>

namespace ahead::hal {

// The one 2-D point type of every layer: a position in metres (world or body frame), and
// also a 2-D vector (a difference of positions; a velocity where the member's name says
// _mps). The arithmetic below is component-wise in the order Eigen evaluates it for a
// Vector2d (the simulator's former point type), so it gives the same bits; the norm is
// sqrt(x^2 + y^2), which rounds differently from std::hypot: keep whichever a formula used.
struct Point2 {
  double x_m = 0.0;
  double y_m = 0.0;
  bool operator==(const Point2&) const = default;
};

constexpr Point2 operator+(const Point2& a, const Point2& b) { return {a.x_m + b.x_m, a.y_m + b.y_m}; }
constexpr Point2 operator-(const Point2& a, const Point2& b) { return {a.x_m - b.x_m, a.y_m - b.y_m}; }
constexpr Point2 operator-(const Point2& a) { return {-a.x_m, -a.y_m}; }
constexpr Point2 operator*(double s, const Point2& a) { return {s * a.x_m, s * a.y_m}; }
constexpr Point2 operator*(const Point2& a, double s) { return {a.x_m * s, a.y_m * s}; }
constexpr Point2 operator/(const Point2& a, double s) { return {a.x_m / s, a.y_m / s}; }
constexpr Point2& operator+=(Point2& a, const Point2& b) { return a = a + b; }
constexpr Point2& operator-=(Point2& a, const Point2& b) { return a = a - b; }
constexpr Point2& operator*=(Point2& a, double s) { return a = a * s; }
constexpr double dot(const Point2& a, const Point2& b) { return a.x_m * b.x_m + a.y_m * b.y_m; }
constexpr double squared_norm(const Point2& a) { return dot(a, a); }
inline double norm(const Point2& a) { return std::sqrt(squared_norm(a)); }
// a / |a|; a itself when it is zero.
inline Point2 normalized(const Point2& a) {
  const double n2 = squared_norm(a);
  return n2 > 0.0 ? a / std::sqrt(n2) : a;
}
// Component-wise minimum and maximum (corners of bounding boxes).
constexpr Point2 min_corner(const Point2& a, const Point2& b) {
  return {b.x_m < a.x_m ? b.x_m : a.x_m, b.y_m < a.y_m ? b.y_m : a.y_m};
}
constexpr Point2 max_corner(const Point2& a, const Point2& b) {
  return {a.x_m < b.x_m ? b.x_m : a.x_m, a.y_m < b.y_m ? b.y_m : a.y_m};
}

struct Pose2D {
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
};

struct VelocityCommand {
  int64_t stamp_ns = 0;
  double linear_mps = 0.0;     // forward speed
  double angular_radps = 0.0;  // yaw rate, counter-clockwise positive
  bool stop_episode = false;   // the agent declares it has arrived (HA-VLN STOP)
};

struct OdometrySample {
  int64_t stamp_ns = 0;
  Pose2D pose;                 // odometry frame (the simulator's is the world frame)
  double linear_mps = 0.0;     // measured forward speed
  double angular_radps = 0.0;  // measured yaw rate
};

// What the base can do (the planners and the simulated plant both respect it).
struct BaseLimits {
  double radius_m = 0.1;  // footprint disc (HA-VLN agent radius)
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
