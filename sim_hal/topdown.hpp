// Top-down pictures of an episode (and of a scenario before it runs): walls, people with their trails, the robot's
// path, start and goal (with the success radius), collisions marked (red: person, orange: wall). PNG via OpenCV's
// imgcodecs; an optional MP4 replay via VideoWriter.
#pragma once

#include <string>

#include "sim_hal/scenario_file.hpp"
#include "sim_hal/sim_world.hpp"

namespace ahead::sim {

struct TopdownStyle {
  double pixels_per_m = 40.0;
  int max_side_px = 1600;
  double success_radius_m = 3.0;
};

// false with error (naming the file) when the image cannot be written.
[[nodiscard]] bool write_episode_png(const std::string& path, const SimWorld& world, const std::string& title,
                                     std::string& error, const TopdownStyle& style = {});
// A scenario without running it: free space, low boxes (with their height), doors, the
// route, start (with heading) and goal, scripted paths with their start times, standing
// people, random-walk regions, flows (entry green, exit red, with their rate).
cv::Mat draw_scenario(const Scenario& scenario, const TopdownStyle& style = {});
[[nodiscard]] bool write_scenario_png(const std::string& path, const Scenario& scenario, std::string& error,
                                      const TopdownStyle& style = {});
// Replay at 1 frame per trail sample (0.5 s of simulated time), fps frames per second.
[[nodiscard]] bool write_episode_mp4(const std::string& path, const SimWorld& world, double fps, std::string& error,
                                     const TopdownStyle& style = {});

}  // namespace ahead::sim
