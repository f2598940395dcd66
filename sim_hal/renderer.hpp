// PanoramaRenderer: the simulated RGB-D panorama, by ray casting against the walls of
// the WorldMap (full-height, up to the ceiling), its low boxes (furniture: a front face
// and a top), the floor, the ceiling and the people (upright cylinders). Per image column, one 2D grid ray and one
// circle test per person; per pixel, a few multiplies. Depth is z-depth along the view's optical axis. Fills
// preallocated frames in place; optional Gaussian depth noise and dropout.
#pragma once

#include <span>
#include <vector>

#include "hal/sensors.hpp"
#include "rt/random.hpp"
#include "sim_hal/people.hpp"
#include "sim_hal/world_map.hpp"

namespace ahead::sim {

struct DepthNoise {
  double stddev_per_m = 0.0;  // Gaussian noise sigma = stddev_per_m * depth
  double dropout_prob = 0.0;  // a pixel reads 0 (no return) with this probability
};

// What the renderer hit at a pixel (for ground-truth tests and benches).
enum class Surface : uint8_t { kNone, kWall, kFloor, kCeiling, kPerson, kFurniture };

class PanoramaRenderer {
 public:
  void configure(const hal::CameraSpec& camera, const DepthNoise& noise = {});
  void render(const WorldMap& map, std::span<const PersonState> people, const hal::Pose2D& pose,
              hal::PanoramaFrame& frame, rt::Rng& rng) noexcept;
  const hal::CameraSpec& camera() const { return camera_; }

 private:
  hal::CameraSpec camera_;
  DepthNoise noise_;
  std::vector<double> column_offset_rad_;    // azimuth of column c relative to the view axis
  std::vector<double> column_depth_scale_;   // z-depth = horizontal range * scale
  std::vector<double> pixel_tan_elevation_;  // [c * height + r]
};

// Colours of the flat shading (BGR), exposed for tests of what was hit.
cv::Vec3b person_color(uint16_t id);
inline const cv::Vec3b kFloorColor{70, 90, 110};
inline const cv::Vec3b kCeilingColor{235, 235, 235};
inline const cv::Vec3b kFurnitureColor{40, 95, 150};  // a box's sides
inline const cv::Vec3b kFurnitureTopColor{80, 140, 190};

}  // namespace ahead::sim
