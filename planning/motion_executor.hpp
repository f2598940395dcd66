// Motion executor: runs an action script primitive by primitive, turning the current one
// into velocity setpoints within the base's limits, from odometry. A script is written
// for the pose of its decision context (the origin), but starts later, wherever the
// robot is by then (the planners take seconds); so the primitives are turned into world
// targets by dead reckoning from the origin, and the executor drives to those: TURN to
// the heading, FORWARD to the point (turning toward it first when needed), WAIT stands
// still, STOP asks the episode to end. A primitive that takes far longer than it should
// (the way is blocked) is abandoned and the script reported blocked. Pure, RT-safe.
#pragma once

#include <array>
#include <cstdint>

#include "hal/types.hpp"
#include "planning/action_script.hpp"

namespace ahead::planning {

struct ExecutorParams {
  double cruise_mps = 0.5;
  double turn_radps = 1.0;
  double heading_gain = 2.0;  // yaw rate per rad of heading error while driving
  double turn_tolerance_rad = 0.035;
  double timeout_factor = 3.0;  // a primitive may take this many times its nominal time
  double min_timeout_s = 2.0;
};

class MotionExecutor {
 public:
  struct Output {
    hal::VelocityCommand command;
    bool done = false;          // the script finished (or was abandoned)
    bool blocked = false;       // abandoned: a primitive timed out
    bool stop_episode = false;  // the script's STOP was reached
  };

  explicit MotionExecutor(const ExecutorParams& params = {}, const hal::BaseLimits& limits = {})
      : params_(params), limits_(limits) {}
  // origin: the pose the script was written for.
  void start(const Script& script, const hal::Pose2D& origin, const hal::OdometrySample& odometry) noexcept;
  void clear() noexcept { active_ = false; }
  // One tick = advance() then, unless done, command().
  Output step(const hal::OdometrySample& odometry, double dt_s, bool hold) noexcept;
  // The two halves of a tick, so that the reflex judges the primitive that will really
  // run: advance() finishes the primitives that are complete (the script may end,
  // STOP, or time out as blocked); command() is the current primitive's setpoint, zero
  // when hold (a safety stop: the primitive's clock pauses).
  Output advance(const hal::OdometrySample& odometry) noexcept;
  Output command(const hal::OdometrySample& odometry, double dt_s, bool hold) noexcept;
  // The setpoint the current primitive wants now (no state change): after advance(),
  // what command() will send unless held.
  hal::VelocityCommand intended(const hal::OdometrySample& odometry) const noexcept;

  bool active() const { return active_; }
  const Script& script() const { return script_; }
  size_t primitive_index() const { return index_; }
  const hal::Pose2D& target(size_t i) const { return targets_[i]; }  // the world pose after primitive i
  double elapsed_s() const { return elapsed_s_; }                    // in the current primitive
  const Primitive* current() const { return active_ && index_ < script_.size() ? &script_[index_] : nullptr; }

 private:
  void begin_primitive(const hal::OdometrySample& odometry) noexcept;
  hal::VelocityCommand setpoint(const Primitive& p, const hal::Pose2D& pose) const noexcept;
  double nominal_s(const Primitive& p) const noexcept;

  ExecutorParams params_;
  hal::BaseLimits limits_;
  Script script_;
  std::array<hal::Pose2D, kMaxScriptPrimitives> targets_{};  // world pose after each primitive
  size_t index_ = 0;
  bool active_ = false;
  double elapsed_s_ = 0.0;  // in the current primitive, excluding held ticks
};

}  // namespace ahead::planning
