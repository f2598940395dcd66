// Episode metrics as HA-VLN computes them (DESIGN.md section 2), plus the human-only
// variants and social metrics. A collision is a 0.25 s window in which the commanded
// motion was blocked (shortened) by an obstacle; wall and human collisions are kept
// apart. Distances to people are surface gaps: centre distance minus both radii.
#pragma once

#include <cstdint>
#include <limits>
#include <span>

#include "hal/types.hpp"
#include "sim_hal/base_plant.hpp"
#include "sim_hal/people.hpp"

namespace ahead::sim {

struct MetricsParams {
  double success_distance_m = 3.0;
  double collision_window_s = 0.25;
  double step_equivalent_s = 0.25;  // one HA-VLN action (0.25 m or 15 deg) per 0.25 s
  double intimate_zone_m = 0.45;
  double personal_zone_m = 1.2;
  double wait_speed_mps = 0.05;  // slower than this (and not turning) counts as waiting
  double wait_yaw_rate_radps = 0.1;
};

struct EpisodeMetrics {
  double NE_m = 0.0;   // final straight-line distance to the goal
  int collisions = 0;  // all obstacles (HA-VLN's official count)
  int collisions_human = 0;
  int collisions_wall = 0;
  int contacts_human = 0;  // windows with a person touching the robot, whoever moved
  bool stopped = false;    // the agent called STOP
  bool timed_out = false;
  bool success = false;    // stopped within success distance and collisions == 0
  bool success_h = false;  // ... and collisions_human == 0
  double steps = 0.0;      // HA-VLN step-equivalents (time / 0.25 s)
  double time_s = 0.0;
  double path_length_m = 0.0;
  double shortest_path_m = 0.0;
  double SPL = 0.0;
  double min_human_dist_m = std::numeric_limits<double>::infinity();  // inf: nobody there
  double intimate_frac = 0.0;
  double personal_frac = 0.0;
  double wait_time_s = 0.0;
};

class MetricsAccumulator {
 public:
  void begin(const MetricsParams& params, const hal::Pose2D& start, const Point2& goal_m, double shortest_path_m,
             double robot_radius_m);
  // One simulated step of dt_s starting at start_time_s.
  void record_step(double start_time_s, double dt_s, const hal::Pose2D& pose, const MotionOutcome& motion,
                   double linear_mps, double angular_radps, std::span<const PersonState> people) noexcept;
  EpisodeMetrics finish(bool stopped, bool timed_out, const hal::Pose2D& final_pose);
  // The running minimum gap to a person (inf when nobody is there).
  double min_human_gap_m() const { return metrics_.min_human_dist_m; }

 private:
  void close_window() noexcept;

  MetricsParams params_;
  Point2 goal_m_;
  double robot_radius_m_ = 0.1;
  EpisodeMetrics metrics_;
  int64_t window_ = -1;
  bool window_wall_ = false, window_human_ = false, window_contact_ = false;
  double intimate_s_ = 0.0, personal_s_ = 0.0;
};

}  // namespace ahead::sim
