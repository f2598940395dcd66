// The one table of fixed capacities and forecast geometry of the system (DESIGN.md
// section 5: fixed capacities everywhere, set in one place). Everything that crosses
// the loop is sized from these constants at compile time.
#pragma once

#include <cstddef>

namespace ahead {

// Candidate paths and their keypoints (VLN-CE: K <= 5 waypoints; the paper: L = 8).
inline constexpr size_t kMaxPaths = 5;
inline constexpr size_t kKeypoints = 8;

// Waypoint heat map (VLN-CE convention): 120 angle bins of 3 deg x 12 distance bins.
inline constexpr size_t kHeatAngleBins = 120;
inline constexpr size_t kHeatDistanceBins = 12;
inline constexpr double kHeatMinDistanceM = 0.25;
inline constexpr double kHeatMaxDistanceM = 3.0;

// People tracking.
inline constexpr size_t kMaxTracks = 32;
inline constexpr size_t kMaxDetections = 32;

// Spatio-temporal occupancy grid map (SOGM): C channels x T steps x H x W cells.
inline constexpr size_t kSogmChannels = 3;  // static, movable, dynamic
inline constexpr size_t kSogmSteps = 8;     // T
inline constexpr double kSogmStepS = 0.5;   // dt: steps at 0.5, 1.0, ..., 4.0 s ahead
inline constexpr size_t kSogmCells = 96;    // H = W
inline constexpr double kSogmCellM = 0.12;  // 11.5 m square around the robot

// Structure points per scan handed to the mapping thread.
inline constexpr size_t kMaxMapPoints = 2048;

// The static map published by the mapping thread: the same lattice, a larger window.
inline constexpr size_t kStaticGridCells = 192;

// Risk events per path (PRA) and primitives per action script (Cerebellum).
inline constexpr size_t kMaxEventsPerPath = 8;
inline constexpr size_t kMaxScriptPrimitives = 16;

}  // namespace ahead
