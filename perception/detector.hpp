// People detector: person-like BEV cells of the depth scan that the static map does not
// explain, grouped by 8-connected components (fixed-size flood fill, no allocation);
// each component is one detection at the centroid of its returns, pushed away from the
// robot because only the near surface is seen: for a cylinder of radius r the visible
// returns average r * pi / 4 in front of its axis (returns are denser where the surface
// faces the camera).
#pragma once

#include <array>

#include "perception/depth_scan.hpp"
#include "perception/grid.hpp"

namespace ahead::perception {

struct Detection {
  Point2 position;  // world frame, estimated centre
  double radius_m = 0.25;
  uint16_t cells = 0;
  uint16_t returns = 0;
};

struct DetectorParams {
  double surface_bias_m = 0.196;  // pi / 4 * the person radius: axis behind the returns' centroid
  double person_radius_m = 0.25;
  double max_extent_m = 2.5;  // larger components are not people
  int min_returns = 4;
  float static_occupied = 0.5f;  // map cells at or above this explain the returns
};

using DetectionList = rt::FixedVector<Detection, kMaxDetections>;

class PeopleDetector {
 public:
  explicit PeopleDetector(const DetectorParams& params = {}) : params_(params) {}
  // static_map may be null (no map yet).
  size_t detect(const DepthScan& scan, const StaticGrid* static_map, DetectionList& out) noexcept;

 private:
  static constexpr size_t kN = DepthScan::kBevCells;
  DetectorParams params_;
  std::array<uint8_t, kN * kN> seed_{};    // candidate cells not explained by the map
  std::array<uint16_t, kN * kN> stack_{};  // flood-fill stack
};

}  // namespace ahead::perception
