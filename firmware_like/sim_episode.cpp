#include "firmware_like/sim_episode.hpp"

#include <algorithm>

#include "hal/sensors.hpp"
#include "planning/route_follower.hpp"
#include "rt/clock.hpp"
#include "rt/executive.hpp"

namespace ahead::firmware {

const std::vector<std::string>& episode_agent_names() {
  static const std::vector<std::string> names = {"route-follower"};
  return names;
}

namespace {

// Lockstep world: advances the simulation by one period at the start of each tick.
class SimStepStage final : public rt::Stage {
 public:
  explicit SimStepStage(sim::SimWorld& world) : world_(world) {}
  void run(const rt::TickInfo&) noexcept override { world_.step(); }

 private:
  sim::SimWorld& world_;
};

// Reads the sensors, runs the route follower, commands the base.
class RouteFollowerStage final : public rt::Stage {
 public:
  RouteFollowerStage(sim::SimWorld& world, planning::RouteFollower& agent) : world_(world), agent_(agent) {
    frame_.allocate(world.camera_spec());
  }
  void run(const rt::TickInfo&) noexcept override {
    hal::OdometrySample odometry;
    world_.read_odometry(odometry);
    world_.read_panorama(frame_);  // rendered as the robot's camera would; unused by this agent
    command_ = agent_.step(odometry);
  }
  void commit() noexcept override { world_.send_velocity(command_); }
  void on_overrun(rt::OverrunPolicy) noexcept override { world_.send_velocity(hal::VelocityCommand{}); }

 private:
  sim::SimWorld& world_;
  planning::RouteFollower& agent_;
  hal::PanoramaFrame frame_;
  hal::VelocityCommand command_;
};

}  // namespace

struct SimEpisode::Impl {
  rt::SimulatedClock clock;
  rt::MonotonicClock stage_timer;
  rt::Executive executive{clock};
  sim::SimWorld world;
  planning::RouteFollower route_follower;
  std::unique_ptr<SimStepStage> sim_stage;
  std::unique_ptr<RouteFollowerStage> agent_stage;
};

SimEpisode::SimEpisode() : impl_(std::make_unique<Impl>()) {}
SimEpisode::~SimEpisode() = default;

const sim::SimWorld& SimEpisode::world() const { return impl_->world; }

rt::Status SimEpisode::setup(const sim::Episode& episode, const EpisodeOptions& options) {
  const auto& names = episode_agent_names();
  if (std::find(names.begin(), names.end(), options.agent) == names.end()) {
    return {rt::StatusCode::kInvalidArgument, "unknown agent"};
  }
  Impl& m = *impl_;
  if (rt::Status s = m.world.configure(options.sim, episode, options.seed); !s) return s;
  m.route_follower.reset(m.world.mission());
  m.sim_stage = std::make_unique<SimStepStage>(m.world);
  m.agent_stage = std::make_unique<RouteFollowerStage>(m.world, m.route_follower);
  if (rt::Status s = m.executive.configure({.period_ns = options.sim.period_ns, .stage_timer = &m.stage_timer}); !s) {
    return s;
  }
  m.executive.add_stage({.name = "sim"}, *m.sim_stage);
  m.executive.add_stage({.name = "agent", .budget_ns = options.sim.period_ns}, *m.agent_stage);
  return rt::Status::ok();
}

EpisodeOutcome SimEpisode::run() {
  Impl& m = *impl_;
  EpisodeOutcome out;
  const int64_t wall_start = rt::monotonic_now_ns();
  m.executive.activate();
  while (!m.world.done() && m.executive.step()) {
  }
  m.executive.deactivate();
  out.wall_s = rt::ns_to_s(rt::monotonic_now_ns() - wall_start);
  out.ticks = m.executive.ticks_run();
  out.deadline_misses = m.executive.total_misses();
  out.metrics = m.world.metrics();
  return out;
}

}  // namespace ahead::firmware
