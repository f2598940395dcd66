// Composition root for one simulated episode: wires the simulated HAL (SimWorld) to the
// periodic executive on a simulated clock (lockstep) and an agent. The loop per tick:
// sim step -> read odometry (and the panorama when one is due) -> agent -> base command.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "rt/status.hpp"
#include "sim_hal/episode.hpp"
#include "sim_hal/sim_world.hpp"

namespace ahead::firmware {

// The agents `ahead episode --agent` accepts (later issues add the human-aware ones).
const std::vector<std::string>& episode_agent_names();

struct EpisodeOptions {
  std::string agent = "route-follower";
  uint64_t seed = 1;
  sim::SimConfig sim;
};

struct EpisodeOutcome {
  sim::EpisodeMetrics metrics;
  uint64_t ticks = 0;
  uint64_t deadline_misses = 0;
  double wall_s = 0.0;  // host time the episode took
};

class SimEpisode {
 public:
  SimEpisode();
  ~SimEpisode();
  // Set-up (allocates): the world, the agent, the executive and its stages.
  rt::Status setup(const sim::Episode& episode, const EpisodeOptions& options);
  // Runs the loop until the episode ends (STOP or the time limit).
  EpisodeOutcome run();
  const sim::SimWorld& world() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ahead::firmware
