// Geometric waypoint predictor (no learning, no simulator truth): over the free space
// of the scan (perception/local_grid.hpp), a navigability heat map of 120 angle bins x
// 12 distance bins (0.25..3.0 m, the VLN-CE convention), non-maximum suppression
// (+-21 deg, +-1.25 m) and at most K = 5 candidate waypoints, each with a short
// direction text D_k and its geodesic path from the robot.
//
// A cell (angle, distance) is navigable when the robot can reach it through free space
// with enough clearance, without a long detour (geodesic <= detour_factor * distance +
// detour_slack_m: it lies "in that direction"). Its heat prefers the preferred waypoint
// distance, a long free view along the bearing (a way on: corridors, doors, the rest of
// the room) and some clearance, and, slightly, directions ahead. Waypoints closer than min_distance_m are not proposed,
// and NMS also suppresses shorter waypoints in the same angular window.
#pragma once

#include <array>

#include "perception/depth_scan.hpp"
#include "perception/local_grid.hpp"
#include "perception/types.hpp"

namespace ahead::perception {

struct WaypointParams {
  double clearance_m = 0.16;      // least clearance of the robot's way (radius + 6 cm)
  double open_clearance_m = 0.6;  // clearance at which a place counts as fully open
  double openness_range_m = 6.0;  // free view along a bearing at which it counts as open
  double detour_factor = 1.6;
  double detour_slack_m = 0.6;
  double snap_radius_m = 0.25;  // a bin's point moves to the best reachable cell this close
  double preferred_distance_m = 2.5;
  double min_distance_m = 1.0;
  double distance_sigma_m = 0.6;
  double nms_angle_deg = 21.0;  // suppression half-window
  double nms_distance_m = 1.25;
  double min_heat = 0.15;      // weaker peaks are not candidates
  double forward_bias = 0.15;  // heat loss for a waypoint straight behind
};

struct Waypoint {
  double bearing_rad = 0.0;  // relative to the robot heading, counter-clockwise
  double distance_m = 0.0;
  double heat = 0.0;
  double free_range_m = 0.0;  // structure range along the bearing
  rt::FixedString<63> direction;
  Polyline path;  // world frame, robot -> waypoint, through free space
};

using HeatMap = std::array<std::array<float, kHeatDistanceBins>, kHeatAngleBins>;

class WaypointPredictor {
 public:
  explicit WaypointPredictor(const WaypointParams& params = {}) : params_(params) {}
  // Builds the free-space grid of the scan and proposes waypoints; returns how many.
  size_t predict(const DepthScan& scan, rt::FixedVector<Waypoint, kMaxPaths>& out) noexcept;
  const HeatMap& heat() const { return heat_; }
  const LocalGrid& grid() const { return grid_; }

  static double bin_angle_rad(size_t bin);
  static double distance_bin_m(size_t bin);
  // "forward-left, 1.8 m, towards an opening"
  static void describe(double bearing_rad, double distance_m, double beyond_m, double open_width_deg,
                       rt::FixedString<63>& out) noexcept;

 private:
  WaypointParams params_;
  HeatMap heat_{};
  std::array<std::array<Point2, kHeatDistanceBins>, kHeatAngleBins> point_{};  // the cell each bin stands for
  LocalGrid grid_;
  std::array<std::array<bool, kHeatDistanceBins>, kHeatAngleBins> suppressed_{};
};

}  // namespace ahead::perception
