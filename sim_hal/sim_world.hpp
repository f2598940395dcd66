// SimWorld: the simulated HAL. One object holds the world of an episode (map, people,
// base plant, camera) and implements the hal interfaces the controller uses (Sensors,
// Base, MissionSource). It advances in lockstep: step() moves time by one period, so a
// run is bit-identical for a given seed whatever the host does. Ground truth (people,
// metrics, trace) is available to tools and tests, never through the hal interfaces.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "hal/base.hpp"
#include "hal/mission.hpp"
#include "hal/sensors.hpp"
#include "rt/random.hpp"
#include "rt/status.hpp"
#include "sim_hal/base_plant.hpp"
#include "sim_hal/episode.hpp"
#include "sim_hal/faults.hpp"
#include "sim_hal/metrics.hpp"
#include "sim_hal/people.hpp"
#include "sim_hal/renderer.hpp"

namespace ahead::sim {

// Odometry drift: the pose the base reports integrates its motion with a gyro bias and a
// wheel-scale error, so it wanders from the true pose (the camera still sees from the
// true one). Zero (default): odometry is the true pose.
struct OdometryDrift {
  double yaw_bias_radps = 0.0;  // heading error per second
  double scale_error = 0.0;     // travelled distance reads (1 + this) times the true one
  bool enabled() const { return yaw_bias_radps != 0.0 || scale_error != 0.0; }
};

struct SimConfig {
  int64_t period_ns = 50'000'000;          // lockstep step = control period (20 Hz)
  int64_t camera_period_ns = 100'000'000;  // a new panorama every 100 ms (10 Hz)
  double episode_limit_s = 125.0;          // 500 HA-VLN steps of 0.25 s
  hal::CameraSpec camera;
  DepthNoise depth_noise;
  OdometryDrift odometry_drift;
  hal::BaseLimits base;
  int64_t command_timeout_ns = 500'000'000;  // the base's own watchdog (hal/base.hpp)
  CrowdParams crowd;
  MetricsParams metrics;
  bool route_hint = true;       // agents get the route through the Mission
  double trail_sample_s = 0.5;  // people trails in the trace
};

// What happened, for pictures and debugging (reserved at configure, filled per step).
struct EpisodeTrace {
  struct Collision {
    Point2 position_m;
    bool human = false;
  };
  std::vector<hal::Pose2D> robot;           // one per step
  std::vector<std::vector<Point2>> people;  // per person (slot), sampled every trail_sample_s; NaN: a break
  std::vector<Collision> collisions;        // one per blocked step
};

class SimWorld final : public hal::Sensors, public hal::Base, public hal::MissionSource {
 public:
  // Set-up: builds people (annotated + background crowd), places the robot, renders
  // nothing yet. Allocates; everything after is allocation-free.
  rt::Status configure(const SimConfig& config, const Episode& episode, uint64_t seed);
  // Advances one period with the last velocity command (no-op once done()).
  void step() noexcept { step(config_.period_ns); }
  // ... or by dt_ns (paced real time: the time since the last step, longer after a slip).
  void step(int64_t dt_ns) noexcept;
  // Hardware in the loop: advances dt_ns with the robot where a real base's odometry
  // puts it (people, camera and metrics as step(); the simulated base stays unused).
  void step_following(const hal::OdometrySample& base_odometry, int64_t dt_ns) noexcept;
  // HA-VLN discrete action helper: forward 0.25 m or turn 15 deg, taking 0.25 s of
  // simulated time (people move meanwhile); STOP ends the episode.
  enum class DiscreteAction : uint8_t { kStop, kForward, kTurnLeft, kTurnRight };
  void apply_discrete_action(DiscreteAction action) noexcept;

  // Fault injection: the simulated HAL's kinds (sim_hal/faults.hpp) of the list start at
  // their times; the others are ignored here. Set-up time, after configure().
  void schedule_faults(const FaultInjection* faults, size_t count) noexcept;

  // Benches only: moves the robot (stopped) to a pose without simulating the way there.
  void teleport_robot(const hal::Pose2D& pose) noexcept { plant_.configure(config_.base, pose); }

  bool done() const noexcept { return done_; }
  int64_t time_ns() const noexcept { return time_ns_; }
  double time_s() const noexcept { return static_cast<double>(time_ns_) * 1e-9; }
  EpisodeMetrics metrics();  // final metrics once done(); running figures before
  const Episode& episode() const { return episode_; }
  const WorldMap& map() const { return *episode_.map; }
  std::span<const PersonState> people() const { return crowd_.people(); }
  const Crowd& crowd() const { return crowd_; }
  hal::Pose2D robot_pose() const { return plant_.pose(); }
  const EpisodeTrace& trace() const { return trace_; }
  const SimConfig& config() const { return config_; }

  // hal::Sensors
  const hal::CameraSpec& camera_spec() const noexcept override { return config_.camera; }
  rt::Status read_panorama(hal::PanoramaFrame& frame) noexcept override;
  // hal::Base
  const hal::BaseLimits& limits() const noexcept override { return config_.base; }
  rt::Status enable() noexcept override;
  rt::Status disable() noexcept override;
  rt::Status clear_faults() noexcept override;
  int64_t command_timeout_ns() const noexcept override { return config_.command_timeout_ns; }
  rt::Status send_velocity(const hal::VelocityCommand& command) noexcept override;
  rt::Status read_odometry(hal::OdometrySample& out) noexcept override;
  rt::Status read_status(hal::BaseStatus& out) noexcept override;
  hal::BaseState base_state() const noexcept;
  // The setpoint the plant follows now (zero while not enabled): what reached the motors.
  double commanded_linear_mps() const noexcept { return plant_.command_linear_mps(); }
  double commanded_angular_radps() const noexcept { return plant_.command_angular_radps(); }
  // hal::MissionSource
  const hal::Mission& mission() const noexcept override { return mission_; }

 private:
  // One of: the plant under the last command, a discrete action, a real base's odometry.
  void advance(double dt_s, const DiscreteAction* discrete, const hal::OdometrySample* measured = nullptr) noexcept;
  void add_walkers(std::vector<PersonSpec>& specs, int count, int region, const PersonSpec& person, rt::Rng& rng) const;
  void add_background_crowd(std::vector<PersonSpec>& specs, rt::Rng& rng) const;
  void start_due_faults() noexcept;
  void watch_base() noexcept;  // the base firmware's part of a step: state and command timeout

  SimConfig config_;
  Episode episode_;
  Crowd crowd_;
  BasePlant plant_;
  PanoramaRenderer renderer_;
  MetricsAccumulator metrics_;
  hal::Mission mission_;
  EpisodeTrace trace_;
  rt::Rng noise_rng_;
  int64_t time_ns_ = 0;
  int64_t last_frame_ns_ = -1;
  uint64_t frame_sequence_ = 0;
  bool done_ = false;
  bool stopped_ = false;
  bool finished_metrics_ = false;
  EpisodeMetrics final_metrics_;
  double next_trail_sample_s_ = 0.0;

  // The base's own state (hal/base.hpp contract).
  bool enabled_ = false;
  bool estop_ = false;
  uint16_t fault_bits_ = 0;
  int64_t last_command_ns_ = 0;  // last valid motion command (or enable())
  // Injected faults: scheduled, and those started.
  std::array<FaultInjection, kMaxFaultInjections> faults_{};
  size_t fault_count_ = 0;
  hal::Pose2D drifted_pose_;  // the reported pose under odometry_drift
  bool odometry_frozen_ = false, camera_frozen_ = false, camera_nan_ = false;
  hal::OdometrySample frozen_odometry_;
};

}  // namespace ahead::sim
