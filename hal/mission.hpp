// hal::Mission: what the operator asks of the robot: an instruction and, optionally, a
// route hint (ordered sub-goals in the odometry frame). Agents read the route only
// through this interface, so instruction grounding can later replace the hint.
#pragma once

#include "hal/types.hpp"
#include "rt/fixed_string.hpp"
#include "rt/fixed_vector.hpp"

namespace ahead::hal {

struct Mission {
  static constexpr size_t kMaxRouteWaypoints = 32;
  rt::FixedString<1023> instruction;
  bool route_hint_enabled = true;
  using RouteStorage = rt::FixedVector<Point2, kMaxRouteWaypoints>;
  RouteStorage route;  // last one is the goal
};

class MissionSource {
 public:
  virtual ~MissionSource() = default;
  virtual const Mission& mission() const noexcept = 0;
};

}  // namespace ahead::hal
