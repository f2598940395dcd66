// Safety reflex: if people will be inside the disc the robot sweeps over the next
// horizon_s at its commanded velocity, the robot waits this tick instead. "Will be": a
// person seen in the newest frame comes within the contact distance plus a margin, or
// the forecast's first step (0.5 s) puts a person's worth of occupancy in the disc; or
// a tracked person, at constant velocity, comes that close before the robot could
// stop (it brakes at the base's deceleration); or (near_contact)
// the disc touches what the newest scan sees right next to the robot.
// Deterministic, RT-safe; the loop counts every reflex stop. Static structure is left to
// the paths (they keep clearance): the static channel's cells are coarser than the
// margins in a doorway, and a reflex on them would hold the robot at every door.
#pragma once

#include "hal/types.hpp"
#include "perception/depth_scan.hpp"
#include "perception/detector.hpp"
#include "perception/sogm.hpp"
#include "perception/types.hpp"

namespace ahead::planning {

struct ReflexParams {
  double horizon_s = 0.5;
  int samples = 4;  // positions checked along the swept path
  double robot_radius_m = 0.1;
  double person_radius_m = 0.25;
  double people_threshold = 0.5;  // expected share of a person inside the swept disc
  double track_margin_m = 0.15;   // kept between the robot and a tracked person
  double brake_mps2 = 1.0;        // the base's deceleration (BaseLimits::max_linear_accel_mps2)
  double reaction_s = 0.05;       // the command runs this long before a hold takes effect (a tick)
  double track_lag_s = 0.15;      // tracked positions are this old (a camera frame + filtering)
  double min_speed_mps = 0.005;   // slower, either way (turning in place), never sweeps into anyone
  // near_contact: a bumper, not a planner — it only stops motion that touches a return
  // of the newest scan within the next few ticks (walls are the paths' business).
  double near_margin_m = 0.02;
  double near_horizon_s = 0.15;
};

class SafetyReflex {
 public:
  explicit SafetyReflex(const ReflexParams& params = {}) : params_(params) {}
  // True: stop this tick. detections: the newest frame's people (where they are, not
  // where the filters believe they are: close to the robot that is what counts).
  bool should_stop(const perception::Sogm& sogm, const perception::TrackSet& tracks,
                   const perception::DetectionList& detections, const hal::Pose2D& pose,
                   const hal::VelocityCommand& command) const noexcept;
  // True: stop this tick because the disc swept over near_horizon_s comes within
  // near_margin_m of a return of the newest scan (structure or person-like) or of a
  // blind bearing. This is the last
  // guard for what the filters cannot see: a person touching the robot is closer than the
  // camera's minimum depth, or so close that it fills the image to the top and reads as
  // structure. Only motion that brings the robot closer to the return counts.
  bool near_contact(const perception::DepthScan& scan, const hal::Pose2D& pose,
                    const hal::VelocityCommand& command) const noexcept;

 private:
  ReflexParams params_;
};

}  // namespace ahead::planning
