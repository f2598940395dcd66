#include "perception/detector.hpp"

#include <algorithm>
#include <cmath>

namespace ahead::perception {

size_t PeopleDetector::detect(const DepthScan& scan, const StaticGrid* static_map, DetectionList& out) noexcept {
  out.clear();
  const GridIndex origin = scan.bev_origin();
  const bool have_map = static_map != nullptr && static_map->version > 0;
  for (size_t row = 0; row < kN; ++row) {
    for (size_t col = 0; col < kN; ++col) {
      bool seed = scan.candidate_cell(col, row);
      if (seed && have_map) {
        const float occ = static_map->occupancy.at_lattice(origin.ix + static_cast<int32_t>(col),
                                                           origin.iy + static_cast<int32_t>(row));
        seed = occ < params_.static_occupied;
      }
      seed_[row * kN + col] = seed ? 1 : 0;
    }
  }
  const hal::Pose2D& pose = scan.pose();
  for (size_t start = 0; start < kN * kN && !out.full(); ++start) {
    if (!seed_[start]) continue;
    // Flood fill one component.
    size_t top = 0;
    stack_[top++] = static_cast<uint16_t>(start);
    seed_[start] = 0;
    double wx = 0, wy = 0, weight = 0;
    size_t min_c = kN, max_c = 0, min_r = kN, max_r = 0, cells = 0;
    while (top > 0) {
      const size_t cell = stack_[--top];
      const size_t col = cell % kN, row = cell / kN;
      const Point2 sum = scan.candidate_sum(col, row);
      wx += sum.x_m;
      wy += sum.y_m;
      weight += scan.candidate_count(col, row);
      ++cells;
      min_c = std::min(min_c, col);
      max_c = std::max(max_c, col);
      min_r = std::min(min_r, row);
      max_r = std::max(max_r, row);
      for (int dr = -1; dr <= 1; ++dr) {
        for (int dc = -1; dc <= 1; ++dc) {
          const long rr = static_cast<long>(row) + dr, cc = static_cast<long>(col) + dc;
          if (rr < 0 || cc < 0 || rr >= static_cast<long>(kN) || cc >= static_cast<long>(kN)) continue;
          const size_t next = static_cast<size_t>(rr) * kN + static_cast<size_t>(cc);
          if (seed_[next]) {
            seed_[next] = 0;
            stack_[top++] = static_cast<uint16_t>(next);
          }
        }
      }
    }
    const double extent = static_cast<double>(std::max(max_c - min_c, max_r - min_r) + 1) * kSogmCellM;
    if (weight < params_.min_returns || extent > params_.max_extent_m) continue;
    Detection d;
    double x = wx / weight, y = wy / weight;
    const double dx = x - pose.x_m, dy = y - pose.y_m, range = std::hypot(dx, dy);
    if (range > 1e-6) {
      x += params_.surface_bias_m * dx / range;
      y += params_.surface_bias_m * dy / range;
    }
    d.position = {x, y};
    d.radius_m = std::max(params_.person_radius_m, 0.5 * extent);
    d.cells = static_cast<uint16_t>(cells);
    d.returns = static_cast<uint16_t>(std::min(weight, 65535.0));
    out.push_back(d);
  }
  return out.size();
}

}  // namespace ahead::perception
