// Path follower (the "without Cerebellum" ablation): executes the Brain's chosen path
// directly with pure pursuit along its keypoints, no script, no risk handling of its own
// (the safety reflex still applies). Pure, RT-safe.
#pragma once

#include "hal/types.hpp"
#include "perception/types.hpp"

namespace ahead::planning {

struct PathFollowerParams {
  double cruise_mps = 0.5;
  double lookahead_m = 0.6;
  double heading_gain = 2.0;
  double turn_in_place_rad = 0.8;
  double reached_m = 0.25;
  double timeout_s = 12.0;
};

class PathFollower {
 public:
  explicit PathFollower(const PathFollowerParams& params = {}, const hal::BaseLimits& limits = {})
      : params_(params), limits_(limits) {}
  void start(const perception::CandidatePath& path) noexcept;
  void clear() noexcept { active_ = false; }
  // Velocity toward the lookahead point; done at the path's end (or on timeout: blocked).
  hal::VelocityCommand step(const hal::OdometrySample& odometry, double dt_s, bool& done, bool& blocked) noexcept;
  bool active() const { return active_; }

 private:
  PathFollowerParams params_;
  hal::BaseLimits limits_;
  perception::CandidatePath path_;
  size_t next_ = 0;
  double elapsed_s_ = 0.0;
  bool active_ = false;
};

}  // namespace ahead::planning
