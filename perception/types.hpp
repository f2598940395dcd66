// Data the perception stages produce for forecasting, PRA and the planners. All fixed
// size and trivially copyable (they are published across threads as they are).
#pragma once

#include <array>
#include <cstdint>

#include "hal/types.hpp"
#include "rt/capacities.hpp"
#include "rt/fixed_string.hpp"
#include "rt/fixed_vector.hpp"

namespace ahead::perception {

using hal::Point2;  // the one 2-D point type (hal/types.hpp)

// One keypoint of a candidate path: world position and nominal arrival time from now.
struct Keypoint {
  Point2 position;
  double arrival_s = 0.0;  // at the planned speed, from the path's start
  double s_m = 0.0;        // arc length along the path
  // How far the robot's centre could move sideways from the keypoint (perpendicular to
  // the path there; left positive) and stay in the scan's traversable free space, up to
  // kLateralFreeMaxM: the room a detour has (people are not counted: they move).
  double free_left_m = 0.0, free_right_m = 0.0;
};
inline constexpr double kLateralFreeMaxM = 1.5;

// A candidate path toward one waypoint (the option D_k the Brain chooses among).
struct CandidatePath {
  uint8_t id = 0;             // index in the path set
  Point2 waypoint;            // world frame
  double bearing_rad = 0.0;   // waypoint direction relative to the robot heading
  double distance_m = 0.0;    // straight-line distance to the waypoint
  double heat = 0.0;          // predictor score in [0, 1]
  double free_range_m = 0.0;  // free space seen beyond the robot in that direction
  double length_m = 0.0;      // path length
  std::array<Keypoint, kKeypoints> keypoints{};
  rt::FixedString<63> direction;  // D_k, e.g. "forward-left, 1.8 m, towards an opening"
};

struct PathSet {
  int64_t stamp_ns = 0;
  uint64_t frame_sequence = 0;
  hal::Pose2D origin;  // robot pose the paths start from
  rt::FixedVector<CandidatePath, kMaxPaths> paths;
};

// A tracked person (world frame), constant-velocity Kalman filter state.
struct Track {
  uint16_t id = 0;
  Point2 position;
  Point2 velocity_mps;
  double position_var_m2 = 0.0;  // isotropic summary of the position covariance
  double velocity_var_m2ps2 = 0.0;
  double radius_m = 0.25;  // estimated footprint (a group reads as one larger blob)
  int64_t last_update_ns = 0;
  uint16_t hits = 0;
  bool confirmed = false;
  bool moving = false;  // speed above the stationary threshold: dynamic, else movable
};

struct TrackSet {
  int64_t stamp_ns = 0;
  rt::FixedVector<Track, kMaxTracks> tracks;
};

}  // namespace ahead::perception
