// RouteFollower: the simplest agent: drives through the route hint's sub-goals in order
// with a heading controller and calls STOP at the last one. No human awareness at all:
// the reference that shows what the human-aware agents add.
#pragma once

#include "hal/mission.hpp"
#include "hal/types.hpp"

namespace ahead::planning {

struct RouteFollowerParams {
  double cruise_mps = 0.5;
  double max_angular_radps = 1.2;
  double heading_gain = 2.0;        // yaw rate per rad of heading error
  double turn_in_place_rad = 0.8;   // rotate without translating above this error
  double waypoint_reached_m = 0.6;  // advance to the next sub-goal within this distance
  double stop_distance_m = 0.4;     // STOP this close to the last sub-goal
};

class RouteFollower {
 public:
  explicit RouteFollower(const RouteFollowerParams& params = {}) : params_(params) {}
  void reset(const hal::Mission& mission) noexcept;
  hal::VelocityCommand step(const hal::OdometrySample& odometry) noexcept;
  size_t route_index() const noexcept { return index_; }

 private:
  RouteFollowerParams params_;
  hal::Mission::RouteStorage route_;
  size_t index_ = 0;
};

}  // namespace ahead::planning
