// Rendered test scenes for the perception cores: a room, people, a panorama.
#pragma once

#include <vector>

#include "hal/camera.hpp"
#include "rt/random.hpp"
#include "sim_hal/renderer.hpp"
#include "tests/sim/sim_test_worlds.hpp"

namespace ahead::perception::testing {

inline sim::PersonState person_at(double x, double y, uint16_t id = 0) {
  sim::PersonState p;
  p.position_m = hal::Point2{x, y};
  p.radius_m = 0.25;
  p.height_m = 1.7;
  p.id = id;
  return p;
}

// Renders the panorama seen from pose in map with people; frame allocated here.
inline hal::PanoramaFrame render(const sim::WorldMap& map, const std::vector<sim::PersonState>& people,
                                 const hal::Pose2D& pose, int64_t stamp_ns = 0) {
  hal::CameraSpec camera;
  hal::PanoramaFrame frame;
  frame.allocate(camera);
  sim::PanoramaRenderer renderer;
  renderer.configure(camera);
  rt::Rng rng(1);
  renderer.render(map, people, pose, frame, rng);
  frame.stamp_ns = stamp_ns;
  frame.sequence = 1;
  return frame;
}

}  // namespace ahead::perception::testing
