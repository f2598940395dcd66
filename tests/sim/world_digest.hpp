// A digest of how a world unfolds: every person's position and velocity at every step
// and the camera's depth and colour every 100 steps, with the robot driving an arc (so
// that people meet it). Tests compare it with digests recorded from an earlier version
// of the simulator: equal digests mean the same world, bit for bit. When the
// simulator's behaviour is meant to change, record the new digests and say so.
#pragma once

#include <cstdint>
#include <cstring>

#include "sim_hal/sim_world.hpp"

namespace ahead::sim::testing {

inline uint64_t world_digest(const Episode& episode, int steps, uint64_t seed = 3) {
  uint64_t h = 1469598103934665603ull;  // FNV-1a
  auto add = [&h](const void* data, size_t n) {
    const auto* bytes = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < n; ++i) h = (h ^ bytes[i]) * 1099511628211ull;
  };
  SimWorld world;
  if (!world.configure({}, episode, seed) || !world.enable()) return 0;
  hal::PanoramaFrame frame;
  frame.allocate(world.camera_spec());
  for (int i = 0; i < steps; ++i) {
    hal::VelocityCommand command;
    command.linear_mps = 0.3;
    command.angular_radps = 0.15;
    (void)world.send_velocity(command);  // refused only in e-stop or fault, which this test never enters
    world.step();
    for (const PersonState& p : world.people()) {
      add(&p.position_m, sizeof p.position_m);
      add(&p.velocity_mps, sizeof p.velocity_mps);
    }
    if (i % 100 == 0 && world.read_panorama(frame)) {
      for (int v = 0; v < frame.spec.views; ++v) {
        const cv::Mat& depth = frame.depth_m[static_cast<size_t>(v)];
        const cv::Mat& rgb = frame.rgb[static_cast<size_t>(v)];
        add(depth.data, depth.total() * depth.elemSize());
        add(rgb.data, rgb.total() * rgb.elemSize());
      }
    }
  }
  const hal::Pose2D pose = world.robot_pose();
  add(&pose, sizeof pose);
  return h;
}

}  // namespace ahead::sim::testing
