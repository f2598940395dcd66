// Geometric waypoint predictor (no learning, no simulator truth): from the free range
// of static structure per 3 deg azimuth bin, a navigability heat map over 120 angle
// bins x 12 distance bins (0.25..3.0 m, the VLN-CE convention), non-maximum
// suppression (+-21 deg, +-1.25 m) and at most K = 5 candidate waypoints, each with a
// short direction text D_k.
//
// A cell (angle, distance) is navigable when the straight corridor of half-width
// clearance_m from the robot to it is free of structure returns; its heat prefers the
// preferred waypoint distance, directions with long free range (openings), and,
// slightly, directions ahead of the robot. Waypoints closer than min_distance_m are not
// proposed, and NMS also suppresses shorter waypoints in the same angular window (the
// path to the farther one passes them).
#pragma once

#include <array>

#include "perception/types.hpp"

namespace ahead::perception {

struct WaypointParams {
  double clearance_m = 0.18;        // half-width of the free corridor (robot radius + 8 cm)
  double openness_range_m = 6.0;    // free range at which a direction counts as fully open
  double preferred_distance_m = 2.5;
  double min_distance_m = 1.0;
  double distance_sigma_m = 0.6;
  double nms_angle_deg = 21.0;      // suppression half-window
  double nms_distance_m = 1.25;
  double min_heat = 0.15;           // weaker peaks are not candidates
  double forward_bias = 0.15;       // heat loss for a waypoint straight behind
};

struct Waypoint {
  double bearing_rad = 0.0;  // relative to the robot heading, counter-clockwise
  double distance_m = 0.0;
  double heat = 0.0;
  double free_range_m = 0.0;  // structure range along the bearing
  rt::FixedString<63> direction;
};

using HeatMap = std::array<std::array<float, kHeatDistanceBins>, kHeatAngleBins>;

class WaypointPredictor {
 public:
  explicit WaypointPredictor(const WaypointParams& params = {}) : params_(params) {}
  // structure_range_m: per azimuth bin (bin b centred on b * 3 deg) the range to the
  // nearest structure return. Returns the number of waypoints written.
  size_t predict(const std::array<float, kHeatAngleBins>& structure_range_m,
                 rt::FixedVector<Waypoint, kMaxPaths>& out) noexcept;
  const HeatMap& heat() const { return heat_; }
  // Free straight-line distance per angle bin for the corridor half-width (last call).
  const std::array<float, kHeatAngleBins>& free_distance_m() const { return free_distance_m_; }

  static double bin_angle_rad(size_t bin);
  static double distance_bin_m(size_t bin);
  // "forward-left, 1.8 m, towards an opening"
  static void describe(double bearing_rad, double distance_m, double beyond_m, double open_width_deg,
                       rt::FixedString<63>& out) noexcept;

 private:
  WaypointParams params_;
  HeatMap heat_{};
  std::array<float, kHeatAngleBins> free_distance_m_{};
  std::array<std::array<bool, kHeatDistanceBins>, kHeatAngleBins> suppressed_{};
};

}  // namespace ahead::perception
