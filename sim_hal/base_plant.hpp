// BasePlant: the simulated differential-drive base, a disc of radius limits.radius_m.
// Each step it moves its velocity toward the command within the speed and acceleration
// limits, integrates the unicycle exactly, and resolves contacts: walls make it slide
// along them, people stop its translation. A step whose commanded motion was shortened
// is "blocked" (HA-VLN's collision), by a wall or by a person.
#pragma once

#include <span>

#include "hal/base.hpp"
#include "hal/types.hpp"
#include "sim_hal/people.hpp"
#include "sim_hal/world_map.hpp"

namespace ahead::sim {

struct MotionOutcome {
  double commanded_m = 0.0;  // translation the command asked for this step
  double actual_m = 0.0;     // translation that happened
  bool blocked_by_wall = false;
  bool blocked_by_person = false;
  int blocking_person = -1;
};

class BasePlant {
 public:
  void configure(const hal::BaseLimits& limits, const hal::Pose2D& start) {
    limits_ = limits;
    pose_ = start;
    linear_mps_ = angular_radps_ = 0.0;
  }
  void set_command(double linear_mps, double angular_radps) noexcept;
  MotionOutcome step(double dt_s, const WorldMap& map, std::span<const PersonState> people) noexcept;
  // HA-VLN discrete actions, executed as exact displacements (for comparison runs):
  // translate by forward_m (checked in small increments) or rotate.
  MotionOutcome move_straight(double forward_m, const WorldMap& map, std::span<const PersonState> people) noexcept;
  void rotate(double delta_yaw_rad) noexcept { pose_.yaw_rad = hal::wrap_angle(pose_.yaw_rad + delta_yaw_rad); }
  // Hardware in the loop: a real base's measured pose and speeds replace the simulation's.
  // The move there is judged as step() judges one (walls, people: a blocked step is a
  // collision), but the pose is the base's: the world cannot hold a real base back.
  MotionOutcome follow(const hal::OdometrySample& measured, const WorldMap& map,
                       std::span<const PersonState> people) noexcept;

  const hal::Pose2D& pose() const { return pose_; }
  double linear_mps() const { return linear_mps_; }
  double angular_radps() const { return angular_radps_; }
  double command_linear_mps() const { return command_linear_mps_; }  // the setpoint (after its limits)
  double command_angular_radps() const { return command_angular_radps_; }
  const hal::BaseLimits& limits() const { return limits_; }

 private:
  // Moves the disc from pose_ toward target position; returns what happened.
  MotionOutcome translate_to(const Point2& target, const WorldMap& map, std::span<const PersonState> people) noexcept;

  hal::BaseLimits limits_;
  hal::Pose2D pose_;
  double command_linear_mps_ = 0.0;
  double command_angular_radps_ = 0.0;
  double linear_mps_ = 0.0;
  double angular_radps_ = 0.0;
};

}  // namespace ahead::sim
