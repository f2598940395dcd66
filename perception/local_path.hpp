// Local paths: for each waypoint, its geodesic path through free space (a polyline the
// differential base follows by turning in place at the vertices and driving straight,
// so it is kinematically feasible), resampled to L = 8 keypoints at equal arc length,
// each with its nominal arrival time: the turns at the rotation limit plus the straight
// runs at the planned speed (acceleration-limited from the current speed).
#pragma once

#include "hal/types.hpp"
#include "perception/local_grid.hpp"
#include "perception/types.hpp"
#include "perception/waypoint_predictor.hpp"

namespace ahead::perception {

struct PathParams {
  double planned_speed_mps = 0.5;
  double planned_turn_radps = 1.0;
};

class LocalPlanner {
 public:
  LocalPlanner() = default;
  LocalPlanner(const PathParams& params, const hal::BaseLimits& limits) : params_(params), limits_(limits) {}
  // Fills out (world frame) from the waypoint's path, the base at pose moving at speed_mps.
  void plan(const hal::Pose2D& pose, double speed_mps, const Waypoint& waypoint, CandidatePath& out) const noexcept;
  // Time to cover s_m from speed v0 accelerating to the planned speed.
  double travel_time_s(double s_m, double v0_mps) const noexcept;

 private:
  PathParams params_;
  hal::BaseLimits limits_;
};

// The path's unit direction at keypoint l: from the keypoint before to the one after
// (itself at either end); along fallback_yaw_rad where they coincide.
Point2 path_direction(const CandidatePath& path, size_t l, double fallback_yaw_rad) noexcept;

// Fills each keypoint's free_left_m / free_right_m from the grid (half-cell steps), to
// the left and right of path_direction().
void measure_lateral_free_space(const LocalGrid& grid, const hal::Pose2D& pose, CandidatePath& path) noexcept;

// Builds the path set for a frame: one path per waypoint, ids 0..K-1.
void build_path_set(const LocalPlanner& planner, const hal::Pose2D& pose, double speed_mps, int64_t stamp_ns,
                    uint64_t frame_sequence, const rt::FixedVector<Waypoint, kMaxPaths>& waypoints,
                    PathSet& out) noexcept;

}  // namespace ahead::perception
