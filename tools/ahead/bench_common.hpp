// Shared by the `ahead bench` subcommands: episode selection, latency tables, JSON, and
// the simulator's truth that the quality benches (forecast, pra-quality) score against.
#pragma once

#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "firmware_like/sim_episode.hpp"
#include "hal/types.hpp"
#include "perception/grid.hpp"
#include "rt/latency_histogram.hpp"
#include "tools/ahead/config_options.hpp"
#include "tools/ahead/episode_source.hpp"

namespace ahead::cli {

struct BenchEpisodeOptions {
  std::string episodes;  // empty: ha-r2r-de:HA_val_seen.json when the data folder exists, else builtin
  std::string data_dir = default_data_dir();
  int sample = 0;
  uint64_t seed = 1;
  std::string json_path;
  ConfigCliOptions config;  // --config, --set
};

void add_bench_episode_options(CLI::App* cmd, BenchEpisodeOptions& o, int default_sample);
// Loads the configuration, then the episodes (sampled); false (message printed) on bad
// input or none left.
[[nodiscard]] bool load_bench_episodes(const BenchEpisodeOptions& o, const char* command, EpisodeSet& set,
                                       firmware::Parameters& params);
// A log line (info) per 10 % for long runs.
void report_progress(size_t done, size_t total);

// {"p50", "p99", "p999", "max", "mean", "count"} in microseconds.
nlohmann::json latency_json(const rt::LatencyHistogram& h);
// One step of the real-time set-up (mlockall, SCHED_FIFO, ...): a report line, and JSON.
void print_rt_step(const char* name, const rt::RtSetupStep& step);
nlohmann::json rt_step_json(const rt::RtSetupStep& step);
// "  name  p50  p99  p99.9  max  count" in microseconds.
void print_latency_row(const std::string& name, const rt::LatencyHistogram& h);
// Writes j to path (if not empty); returns the exit code.
int write_bench_json(const std::string& path, const char* command, const nlohmann::json& j);

// The people's true positions at every tick of an episode run.
struct PeopleTruth {
  double period_s = 0.0;
  double person_radius_m = 0.0;
  std::vector<std::vector<hal::Point2>> positions;  // per tick, per person slot (NaN: a flow's empty slot)

  // The tick `after_s` seconds after `tick` (on the loop period).
  size_t tick_after(size_t tick, double after_s) const {
    return tick + static_cast<size_t>(std::lround(after_s / period_s));
  }
};

// Runs the episode to its end with perception on and the route follower driving (the
// given parameters and seed), recording the truth; after each tick's step calls
// sample(tick, run) to take what the bench scores. false when it could not be set up.
bool run_recording_truth(const sim::Episode& episode, uint64_t seed, const firmware::Parameters& params,
                         const std::function<void(size_t tick, const firmware::SimEpisode& run)>& sample,
                         PeopleTruth& truth);

// Per person slot (PersonState::id, so that a flow's people keep their index over time):
// the field of the person in it, NaN where the slot is empty.
std::vector<hal::Point2> by_slot(const sim::SimWorld& world, hal::Point2 sim::PersonState::*field);
// Per person slot: in line of sight of the robot and within max_range_m of it now.
std::vector<bool> people_in_sight(const sim::SimWorld& world, double max_range_m = 8.0);

// Calls cell(index) with the row-major index of every cell of the N x N lattice window at
// origin whose centre lies inside the disc (a person's true footprint).
template <size_t N, typename F>
void for_each_cell_in_disc(const perception::GridIndex& origin, const hal::Point2& centre_m, double radius_m,
                           F&& cell) {
  constexpr auto n = static_cast<int32_t>(N);
  for (int32_t row = perception::lattice_index(centre_m.y_m - radius_m) - origin.iy;
       row <= perception::lattice_index(centre_m.y_m + radius_m) - origin.iy; ++row) {
    for (int32_t col = perception::lattice_index(centre_m.x_m - radius_m) - origin.ix;
         col <= perception::lattice_index(centre_m.x_m + radius_m) - origin.ix; ++col) {
      if (row < 0 || col < 0 || row >= n || col >= n) continue;
      const double cx = perception::lattice_center_m(origin.ix + col);
      const double cy = perception::lattice_center_m(origin.iy + row);
      if (std::hypot(centre_m.x_m - cx, centre_m.y_m - cy) <= radius_m) cell(static_cast<size_t>(row * n + col));
    }
  }
}

}  // namespace ahead::cli
