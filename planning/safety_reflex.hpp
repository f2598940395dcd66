// Safety reflex: if the forecast puts people (or static structure) inside the disc the
// robot sweeps over the next horizon_s at its commanded velocity, the robot waits this
// tick instead. Deterministic, RT-safe; the loop counts every reflex stop.
#pragma once

#include "hal/types.hpp"
#include "perception/sogm.hpp"

namespace ahead::planning {

struct ReflexParams {
  double horizon_s = 0.5;
  int samples = 4;                 // positions checked along the swept path
  double robot_radius_m = 0.1;
  double person_radius_m = 0.25;
  double people_threshold = 0.5;   // expected share of a person inside the swept disc
  double static_margin_m = 0.02;
  float static_threshold = 0.5f;
  double min_speed_mps = 0.02;     // slower (turning in place) never sweeps into anyone
};

class SafetyReflex {
 public:
  explicit SafetyReflex(const ReflexParams& params = {}) : params_(params) {}
  // True: stop this tick. The forecast's first step (0.5 s ahead) stands for "soon".
  bool should_stop(const perception::Sogm& sogm, const hal::Pose2D& pose, const hal::VelocityCommand& command) const noexcept;

 private:
  ReflexParams params_;
};

}  // namespace ahead::planning
