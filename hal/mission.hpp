// hal::Mission: what the operator asks of the robot: an instruction and, optionally, a
// route hint (ordered sub-goals in the odometry frame). Agents read the route only
// through this interface, so instruction grounding can later replace the hint.
#pragma once

#include "rt/fixed_string.hpp"
#include "rt/fixed_vector.hpp"

namespace ahead::hal {

struct Waypoint2D {
  double x_m = 0.0;
  double y_m = 0.0;
};

struct Mission {
  static constexpr size_t kMaxRouteWaypoints = 32;
  rt::FixedString<1023> instruction;
  bool route_hint_enabled = true;
  using RouteStorage = rt::FixedVector<Waypoint2D, kMaxRouteWaypoints>;
  RouteStorage route;  // last one is the goal
};

class MissionSource {
 public:
  virtual ~MissionSource() = default;
  virtual const Mission& mission() const noexcept = 0;
};

}  // namespace ahead::hal
