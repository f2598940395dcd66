// Local paths: for each waypoint, a kinematically feasible path for the differential
// base from the current pose, resampled to L = 8 keypoints at equal arc length, each
// with its nominal arrival time at the planned speed (acceleration-limited, from the
// current speed, after any turn in place).
//
// Shape: a quadratic Bezier curve leaving along the current heading (continuous
// heading, bounded curvature) for waypoints within +-turn_in_place_rad; beyond that the
// base turns in place toward the waypoint and drives straight.
#pragma once

#include "hal/types.hpp"
#include "perception/types.hpp"
#include "perception/waypoint_predictor.hpp"

namespace ahead::perception {

struct PathParams {
  double planned_speed_mps = 0.5;
  double turn_in_place_rad = M_PI / 3;  // 60 deg
  double heading_handle = 0.4;          // Bezier control point at this fraction of the distance
};

class LocalPlanner {
 public:
  LocalPlanner() = default;
  LocalPlanner(const PathParams& params, const hal::BaseLimits& limits) : params_(params), limits_(limits) {}
  // Fills out (world frame) for a waypoint seen from pose, the base moving at speed_mps.
  void plan(const hal::Pose2D& pose, double speed_mps, const Waypoint& waypoint, CandidatePath& out) const noexcept;
  // Time to cover s_m from speed v0 accelerating to the planned speed.
  double travel_time_s(double s_m, double v0_mps) const noexcept;

 private:
  PathParams params_;
  hal::BaseLimits limits_;
};

// Builds the path set for a frame: one path per waypoint, ids 0..K-1.
void build_path_set(const LocalPlanner& planner, const hal::Pose2D& pose, double speed_mps, int64_t stamp_ns,
                    uint64_t frame_sequence, const rt::FixedVector<Waypoint, kMaxPaths>& waypoints, PathSet& out) noexcept;

}  // namespace ahead::perception
