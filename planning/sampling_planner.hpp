// The two baselines' local planner: DWA-style velocity sampling (Fox et al. 1997) over
// the same perception and route guidance as AHead, differing only in how people enter
// the cost:
//   reactive     - people where they are now (the newest detections), inflated; the
//                  paper's reactive baseline (Figure 1 top).
//   anticipatory - the SOGM as a time-varying cost field: each sampled trajectory is
//                  costed against the forecast occupancy at the time it passes each
//                  point (cost-integrated sampling), including the option to stand still;
//                  before the first forecast step, the people seen now as in reactive.
// Static structure comes from the scan's free-space grid in both. Pure, RT-safe.
#pragma once

#include "hal/types.hpp"
#include "perception/detector.hpp"
#include "perception/local_grid.hpp"
#include "perception/sogm.hpp"
#include "perception/types.hpp"

namespace ahead::planning {

enum class PeopleCost : uint8_t { kReactive, kAnticipatory };

struct SamplingParams {
  int linear_samples = 7;    // 0 .. max speed
  int angular_samples = 15;  // -max .. +max yaw rate
  double window_s = 0.5;     // reachable velocities within this at the accelerations
  double horizon_s = 2.0;    // simulated ahead (reactive)
  double anticipatory_horizon_s = 3.0;
  double step_s = 0.1;
  double goal_weight = 1.0;       // per metre of progress toward the guidance point
  double clearance_weight = 0.3;  // per metre of clearance (capped at 0.5 m)
  double speed_weight = 0.2;      // per m/s
  double people_weight = 6.0;     // per person-share (anticipatory) or per unit of proximity (reactive)
  double inflation_m = 0.45;      // reactive: keep this much more than contact from people
  double robot_radius_m = 0.1;
  double person_radius_m = 0.25;
  double min_clearance_m = 0.12;  // closer to structure is a collision
  // Anticipatory: a sample that enters at least this expected share of a person within
  // this time is rejected like a collision with a person seen now.
  double forecast_collision_share = 0.2;
  double forecast_collision_horizon_s = 1.5;
};

class SamplingPlanner {
 public:
  SamplingPlanner(PeopleCost mode, const SamplingParams& params, const hal::BaseLimits& limits)
      : mode_(mode), params_(params), limits_(limits) {}
  // The best velocity toward `guide` (a point to make progress to), or zero when every
  // sample collides. sogm is used by the anticipatory mode only.
  hal::VelocityCommand plan(const hal::OdometrySample& odometry, const hal::Point2& guide,
                            const perception::LocalGrid& grid, const perception::DetectionList& people,
                            const perception::Sogm& sogm) const noexcept;
  PeopleCost mode() const { return mode_; }

 private:
  PeopleCost mode_;
  SamplingParams params_;
  hal::BaseLimits limits_;
};

}  // namespace ahead::planning
