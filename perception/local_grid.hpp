// LocalGrid: the free space of one scan on the robot-centred SOGM lattice window, for
// the waypoint predictor and the local paths. Free = seen free along each image column
// up to the structure it hits (people are looked past: they move); occupied = structure
// cells; unknown otherwise. Clearance = distance to the nearest structure cell; the
// geodesic distance from the robot runs through free cells with enough clearance
// (Dijkstra on a bucket queue, 8-connected). Fixed memory, no allocation, RT-safe.
#pragma once

#include <array>
#include <cstdint>

#include "perception/depth_scan.hpp"
#include "perception/grid.hpp"
#include "rt/fixed_vector.hpp"

namespace ahead::perception {

inline constexpr size_t kMaxPathVertices = 32;
using Polyline = rt::FixedVector<Point2, kMaxPathVertices>;

class LocalGrid {
 public:
  static constexpr size_t kN = kSogmCells;
  static constexpr size_t kCells = kN * kN;

  // clearance_m: the least clearance a traversable cell needs (robot radius + margin).
  void build(const DepthScan& scan, double clearance_m) noexcept;

  bool traversable(double x, double y) const noexcept;
  // Geodesic distance from the robot; infinity when unreachable or outside the window.
  double geodesic_m(double x, double y) const noexcept;
  double clearance_at_m(double x, double y) const noexcept;
  // The reachable cell with the most clearance within radius_m of (x, y) (narrow
  // passages are thinner than the sampling of the heat map); false if there is none.
  bool snap_to_reachable(double x, double y, double radius_m, Point2& out) const noexcept;
  // The geodesic path robot -> (x, y), shortened wherever a straight segment keeps the
  // clearance; world frame, starting at the robot and ending at (x, y). Empty if
  // unreachable.
  void path_to(double x, double y, Polyline& out) const noexcept;
  GridIndex origin() const { return origin_; }

 private:
  enum : uint8_t { kUnknown = 0, kFree = 1, kOccupied = 2 };
  static constexpr uint16_t kNone = 0xffff;
  int32_t cell_of(double x, double y) const noexcept;
  bool segment_clear(int32_t from, int32_t to) const noexcept;
  Point2 center(int32_t cell) const noexcept;

  GridIndex origin_;
  Point2 robot_;
  int32_t robot_cell_ = -1;
  double min_clearance_m_ = 0.15;
  std::array<uint8_t, kCells> state_{};
  std::array<float, kCells> clearance_{};
  std::array<float, kCells> geodesic_{};
  std::array<uint16_t, kCells> parent_{};
  // Dial's bucket queue for the geodesic search: a cell is in a bucket at most once.
  static constexpr int32_t kBuckets = 3, kNotQueued = -1, kSettled = -2;
  std::array<std::array<uint16_t, kCells>, kBuckets> buckets_{};
  std::array<size_t, kBuckets> bucket_size_{};
  std::array<int32_t, kCells> queued_bucket_{};  // bucket number, kNotQueued or kSettled
};

}  // namespace ahead::perception
