#include "sim_hal/base_plant.hpp"

#include <algorithm>
#include <cmath>

namespace ahead::sim {
namespace {
double approach(double current, double target, double max_step) {
  return current + std::clamp(target - current, -max_step, max_step);
}
constexpr double kBlockedEpsilonM = 1e-6;

// Largest t in [0, 1] such that start + t (end - start) stays at least `contact` from c.
double contact_fraction(const Point2& start, const Point2& end, const Point2& c, double contact) {
  const Point2 d = end - start, f = start - c;
  const double a = squared_norm(d), b = dot(f, d), k = squared_norm(f) - contact * contact;
  if (a < 1e-18 || k <= 0) return 0.0;  // no motion, or already touching
  const double disc = b * b - a * k;
  if (disc < 0) return 1.0;
  return std::clamp((-b - std::sqrt(disc)) / a, 0.0, 1.0);
}
}  // namespace

void BasePlant::set_command(double linear_mps, double angular_radps) noexcept {
  command_linear_mps_ = std::clamp(linear_mps, -limits_.max_reverse_mps, limits_.max_linear_mps);
  command_angular_radps_ = std::clamp(angular_radps, -limits_.max_angular_radps, limits_.max_angular_radps);
}

MotionOutcome BasePlant::translate_to(const Point2& target, const WorldMap& map,
                                      std::span<const PersonState> people) noexcept {
  MotionOutcome out;
  const Point2 start{pose_.x_m, pose_.y_m};
  out.commanded_m = norm(target - start);
  const double r = limits_.radius_m;
  Point2 next = target;
  // Walls: slide along them (drop the component into the wall), else stay.
  if (map.clearance_m(next) < r) {
    const Point2 g = map.clearance_gradient(next);
    Point2 delta = next - start;
    delta -= std::min(0.0, dot(delta, g)) * g;
    next = start + delta;
    if (map.clearance_m(next) < std::min(r, map.clearance_m(start))) next = start;
    out.blocked_by_wall = true;
  }
  // People: the translation stops at contact unless it moves away from them.
  for (const PersonState& person : people) {
    const double contact = r + person.radius_m;
    const double d_next = norm(next - person.position_m);
    if (d_next < contact && d_next < norm(start - person.position_m)) {
      next = start + contact_fraction(start, next, person.position_m, contact) * (next - start);
      out.blocked_by_person = true;
      out.blocking_person = person.id;
    }
  }
  out.actual_m = norm(next - start);
  if (out.actual_m >= out.commanded_m - kBlockedEpsilonM) out.blocked_by_wall = out.blocked_by_person = false;
  pose_.x_m = next.x_m;
  pose_.y_m = next.y_m;
  return out;
}

MotionOutcome BasePlant::step(double dt_s, const WorldMap& map, std::span<const PersonState> people) noexcept {
  linear_mps_ = approach(linear_mps_, command_linear_mps_, limits_.max_linear_accel_mps2 * dt_s);
  angular_radps_ = approach(angular_radps_, command_angular_radps_, limits_.max_angular_accel_radps2 * dt_s);
  // Exact unicycle integration over the step (arc of constant v and w).
  const double yaw0 = pose_.yaw_rad;
  const double dyaw = angular_radps_ * dt_s;
  Point2 delta;
  if (std::abs(dyaw) < 1e-9) {
    delta = linear_mps_ * dt_s * Point2{std::cos(yaw0), std::sin(yaw0)};
  } else {
    const double radius = linear_mps_ / angular_radps_;
    delta = radius * Point2{std::sin(yaw0 + dyaw) - std::sin(yaw0), -std::cos(yaw0 + dyaw) + std::cos(yaw0)};
  }
  pose_.yaw_rad = hal::wrap_angle(yaw0 + dyaw);
  const MotionOutcome out = translate_to(Point2{pose_.x_m, pose_.y_m} + delta, map, people);
  // A bumper stop: a blocked base loses its forward speed.
  if (out.blocked_by_person || (out.blocked_by_wall && out.actual_m < 0.5 * out.commanded_m)) {
    linear_mps_ = out.actual_m / dt_s * (linear_mps_ < 0 ? -1.0 : 1.0);
  }
  return out;
}

MotionOutcome BasePlant::follow(const hal::OdometrySample& measured, const WorldMap& map,
                                std::span<const PersonState> people) noexcept {
  pose_.yaw_rad = measured.pose.yaw_rad;
  const MotionOutcome out = translate_to(Point2{measured.pose.x_m, measured.pose.y_m}, map, people);
  pose_ = measured.pose;
  linear_mps_ = measured.linear_mps;
  angular_radps_ = measured.angular_radps;
  return out;
}

MotionOutcome BasePlant::move_straight(double forward_m, const WorldMap& map,
                                       std::span<const PersonState> people) noexcept {
  MotionOutcome total;
  const int increments = std::max(1, static_cast<int>(std::ceil(std::abs(forward_m) / 0.025)));
  const double step_m = forward_m / increments;
  const Point2 dir{std::cos(pose_.yaw_rad), std::sin(pose_.yaw_rad)};
  for (int i = 0; i < increments; ++i) {
    const MotionOutcome out = translate_to(Point2{pose_.x_m, pose_.y_m} + step_m * dir, map, people);
    total.commanded_m += out.commanded_m;
    total.actual_m += out.actual_m;
    total.blocked_by_wall |= out.blocked_by_wall;
    total.blocked_by_person |= out.blocked_by_person;
    if (out.blocking_person >= 0) total.blocking_person = out.blocking_person;
  }
  return total;
}

}  // namespace ahead::sim
