#include "firmware_like/sim_episode.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include "firmware_like/task_table.hpp"
#include "hal/sensors.hpp"
#include "planning/llm/llm_policies.hpp"
#include "planning/pra_stage.hpp"
#include "planning/route_follower.hpp"
#include "planning/sampling_planner.hpp"
#include "rt/clock.hpp"

namespace ahead::firmware {

const std::vector<std::string>& episode_agent_names() {
  static const std::vector<std::string> names = {"reactive",     "anticipatory",        "ahead",
                                                 "ahead-no-pra", "ahead-serial",        "ahead-no-cerebellum",
                                                 "ahead-no-pra-no-cerebellum", "route-follower"};
  return names;
}

bool agent_spec(const std::string& name, AgentSpec& out) {
  out = AgentSpec{};
  out.name = name;
  if (name == "route-follower") return true;
  if (name == "reactive" || name == "anticipatory") {
    out.perception = out.sampling = true;
    out.anticipatory = name == "anticipatory";
    return true;
  }
  if (name.rfind("ahead", 0) != 0) return false;
  out.perception = out.hierarchical = true;
  if (name == "ahead") return true;
  if (name == "ahead-no-pra") return out.pra = false, true;
  if (name == "ahead-serial") return out.serial = true, true;
  if (name == "ahead-no-cerebellum") return out.cerebellum = false, true;
  if (name == "ahead-no-pra-no-cerebellum") return out.pra = out.cerebellum = false, true;
  return false;
}

namespace {

// The executive's clock. Lockstep (default): the simulated clock. Paced: CLOCK_MONOTONIC
// (absolute clock_nanosleep) on the episode's time line, which reads 0 until the loop
// first waits for a release and wall time since then, so tick stamps start at 0 as in
// lockstep (perception compares them with the world's frame stamps) and the first tick
// is released on time. Loop thread only.
class EpisodeClock final : public rt::Clock {
 public:
  void set_paced(bool paced) noexcept {
    paced_ = paced;
    origin_ns_ = -1;
  }
  int64_t now_ns() const noexcept override {
    if (!paced_) return simulated_.now_ns();
    return origin_ns_ < 0 ? 0 : rt::monotonic_now_ns() - origin_ns_;
  }
  int64_t sleep_until_ns(int64_t deadline_ns) noexcept override {
    if (!paced_) return simulated_.sleep_until_ns(deadline_ns);
    if (origin_ns_ < 0) origin_ns_ = rt::monotonic_now_ns();  // the episode's time starts now
    return monotonic_.sleep_until_ns(deadline_ns + origin_ns_) - origin_ns_;
  }
  bool is_real_time() const noexcept override { return paced_; }

 private:
  rt::SimulatedClock simulated_;
  rt::MonotonicClock monotonic_;
  bool paced_ = false;
  int64_t origin_ns_ = -1;  // paced: CLOCK_MONOTONIC at the episode's time 0 (-1: not yet)
};

// The world: advances the simulation by one period at the start of each tick, and by
// one more per release skipped since the last tick (paced real time, a late tick), so
// the world's time stays the schedule's. In lockstep nothing is skipped: one step.
class SimStepStage final : public rt::Stage {
 public:
  explicit SimStepStage(sim::SimWorld& world) : world_(world) {}
  void run(const rt::TickInfo& tick) noexcept override {
    for (; next_tick_ <= tick.tick; ++next_tick_) world_.step();
  }

 private:
  sim::SimWorld& world_;
  uint64_t next_tick_ = 0;
};

// Reads the HAL: odometry every tick, the newest panorama when the camera has one
// (double-buffered so perception always sees a complete frame).
class SenseStage final : public rt::Stage {
 public:
  SenseStage(hal::Sensors& sensors, hal::Base& base) : sensors_(sensors), base_(base) {
    frames_[0].allocate(sensors.camera_spec());
    frames_[1].allocate(sensors.camera_spec());
  }
  void run(const rt::TickInfo&) noexcept override {
    base_.read_odometry(odometry_);
    if (!separate_capture_) capture();
  }
  // The panorama read: on the simulated HAL this renders the frame (simulator work).
  void capture() noexcept {
    if (sensors_.read_panorama(frames_[1 - newest_])) newest_ = 1 - newest_;
  }
  void set_separate_capture(bool separate) noexcept { separate_capture_ = separate; }
  const hal::OdometrySample& odometry() const { return odometry_; }
  const hal::PanoramaFrame& newest() const { return frames_[newest_]; }

 private:
  hal::Sensors& sensors_;
  hal::Base& base_;
  hal::PanoramaFrame frames_[2];
  int newest_ = 0;
  hal::OdometrySample odometry_;
  bool separate_capture_ = false;
};

// Paced real time: the simulated camera renders in its own stage without a budget, like
// the world's step, so the simulator's work is not charged to the sense budget (a real
// camera delivers into a buffer). Runs just before the sense stage: same data as lockstep.
class SimCameraStage final : public rt::Stage {
 public:
  explicit SimCameraStage(SenseStage& sense) : sense_(sense) { sense.set_separate_capture(true); }
  void run(const rt::TickInfo&) noexcept override { sense_.capture(); }

 private:
  SenseStage& sense_;
};

// Feeds perception the newest frame it has not processed yet (runs just before it).
class PerceptionInputStage final : public rt::Stage {
 public:
  PerceptionInputStage(const SenseStage& sense, perception::Perception& p) : sense_(sense), p_(p) {}
  void run(const rt::TickInfo& tick) noexcept override {
    const hal::PanoramaFrame& frame = sense_.newest();
    const bool fresh = frame.sequence > last_sequence_;
    last_sequence_ = std::max(last_sequence_, frame.sequence);
    p_.set_inputs(fresh ? &frame : nullptr, sense_.odometry(), tick.release_ns);
  }

 private:
  const SenseStage& sense_;
  perception::Perception& p_;
  uint64_t last_sequence_ = 0;
};

// The route follower: route hint in, velocity command out.
class RouteFollowerStage final : public rt::Stage {
 public:
  RouteFollowerStage(const SenseStage& sense, hal::Base& base, planning::RouteFollower& agent)
      : sense_(sense), base_(base), agent_(agent) {}
  void run(const rt::TickInfo&) noexcept override { command_ = agent_.step(sense_.odometry()); }
  void commit() noexcept override { base_.send_velocity(command_); }
  void on_overrun(rt::OverrunPolicy) noexcept override { base_.send_velocity(hal::VelocityCommand{}); }

 private:
  const SenseStage& sense_;
  hal::Base& base_;
  planning::RouteFollower& agent_;
  hal::VelocityCommand command_;
};

// The AHead family: the hierarchical controller (publish contexts, select, execute).
class HierarchicalStage final : public rt::Stage {
 public:
  HierarchicalStage(const SenseStage& sense, hal::Base& base, const perception::Perception& perception,
                    const planning::PraStage& pra, planning::HierarchicalController& controller, double dt_s)
      : sense_(sense), base_(base), perception_(perception), pra_(pra), controller_(controller), dt_s_(dt_s) {}
  void run(const rt::TickInfo&) noexcept override {
    const hal::OdometrySample& odometry = sense_.odometry();
    command_ = controller_.step(odometry.stamp_ns, dt_s_, odometry, perception_, &pra_.risk());
  }
  void commit() noexcept override { base_.send_velocity(command_); }
  void on_overrun(rt::OverrunPolicy) noexcept override { base_.send_velocity(hal::VelocityCommand{}); }

 private:
  const SenseStage& sense_;
  hal::Base& base_;
  const perception::Perception& perception_;
  const planning::PraStage& pra_;
  planning::HierarchicalController& controller_;
  double dt_s_;
  hal::VelocityCommand command_;
};

// The baselines: route guidance from the shared candidate paths (the offline Brain's
// route progress, without risk), velocity sampling toward it.
class SamplingStage final : public rt::Stage {
 public:
  SamplingStage(const SenseStage& sense, hal::Base& base, const hal::Mission& mission,
                const perception::Perception& perception, const planning::SamplingPlanner& planner)
      : sense_(sense), base_(base), mission_(mission), perception_(perception), planner_(planner) {}
  void run(const rt::TickInfo&) noexcept override {
    const hal::OdometrySample& odometry = sense_.odometry();
    const hal::Pose2D& pose = odometry.pose;
    command_ = hal::VelocityCommand{};
    command_.stamp_ns = odometry.stamp_ns;
    const auto& route = mission_.route;
    if (!route.empty() && std::hypot(route.back().x_m - pose.x_m, route.back().y_m - pose.y_m) < kStopDistanceM) {
      command_.stop_episode = true;
      return;
    }
    const perception::PathSet& paths = perception_.paths();
    if (perception_.fresh_this_tick() && !paths.paths.empty()) {  // re-choose the guidance path
      planning::DecisionContext context;
      context.pose = pose;
      context.risk_available = false;
      for (const perception::CandidatePath& path : paths.paths) {
        planning::PathOption option;
        option.path = path;
        context.options.push_back(option);
      }
      const planning::BrainDecision d = brain_.decide(context, mission_, memory_);
      if (d.kind == planning::BrainDecision::Kind::kPath) {
        guide_path_ = paths.paths[d.choice];
        has_guide_ = true;
      }
    }
    hal::Point2 guide;
    if (has_guide_) {
      // The first keypoint at least lookahead away (or the path's end).
      guide = guide_path_.keypoints.back().position;
      for (const perception::Keypoint& k : guide_path_.keypoints) {
        if (std::hypot(k.position.x_m - pose.x_m, k.position.y_m - pose.y_m) >= kLookaheadM) {
          guide = k.position;
          break;
        }
      }
    } else if (!route.empty()) {
      guide = hal::Point2{route[0].x_m, route[0].y_m};
    }
    command_ = planner_.plan(odometry, guide, perception_.free_space(), perception_.detections(), perception_.sogm());
  }
  void commit() noexcept override { base_.send_velocity(command_); }
  void on_overrun(rt::OverrunPolicy) noexcept override { base_.send_velocity(hal::VelocityCommand{}); }

 private:
  static constexpr double kStopDistanceM = 1.0;  // as the Brain's STOP
  static constexpr double kLookaheadM = 1.0;
  const SenseStage& sense_;
  hal::Base& base_;
  const hal::Mission& mission_;
  const perception::Perception& perception_;
  const planning::SamplingPlanner& planner_;
  planning::OfflineBrain brain_;
  planning::BrainMemory memory_;
  perception::CandidatePath guide_path_;
  bool has_guide_ = false;
  hal::VelocityCommand command_;
};

}  // namespace

struct SimEpisode::Impl {
  EpisodeClock clock;
  rt::MonotonicClock stage_timer;
  rt::Executive executive{clock};
  sim::SimWorld world;
  std::unique_ptr<perception::Perception> perception;
  planning::RouteFollower route_follower;
  std::unique_ptr<SimStepStage> sim_stage;
  std::unique_ptr<SenseStage> sense_stage;
  std::unique_ptr<SimCameraStage> camera_stage;  // paced real time only
  std::unique_ptr<PerceptionInputStage> perception_input_stage;
  std::unique_ptr<planning::PraStage> pra_stage;
  std::unique_ptr<rt::Stage> agent_stage;
  std::unique_ptr<planning::LlmBackend> backend;  // before the workers: they use it
  planning::PlannerWorkers workers;
  std::unique_ptr<planning::HierarchicalController> controller;
  std::unique_ptr<planning::SamplingPlanner> sampling;
  EpisodeOptions options;
  int64_t wall_start_ns = 0;
  rt::RtSetupReport rt_report;
};

SimEpisode::SimEpisode() : impl_(std::make_unique<Impl>()) {}
SimEpisode::~SimEpisode() {
  impl_->workers.stop();
  if (impl_->perception) impl_->perception->stop();
}

const sim::SimWorld& SimEpisode::world() const { return impl_->world; }
const perception::Perception* SimEpisode::perception() const { return impl_->perception.get(); }
const planning::RiskSet* SimEpisode::risk() const { return impl_->pra_stage ? &impl_->pra_stage->risk() : nullptr; }
const planning::HierarchicalController* SimEpisode::controller() const { return impl_->controller.get(); }
const rt::Executive& SimEpisode::executive() const { return impl_->executive; }

rt::Status SimEpisode::setup(const sim::Episode& episode, const EpisodeOptions& options, std::string* error) {
  AgentSpec agent;
  if (!agent_spec(options.agent, agent)) {
    if (error) *error = "unknown agent '" + options.agent + "'";
    return {rt::StatusCode::kInvalidArgument, "unknown agent"};
  }
  Impl& m = *impl_;
  m.options = options;
  if (options.paced_real_time) m.options.worker_timing = rt::TimingMode::kRealTime;
  m.clock.set_paced(options.paced_real_time);
  if (rt::Status s = m.world.configure(options.sim, episode, options.seed); !s) {
    if (error) *error = s.message();
    return s;
  }
  if (rt::Status s = m.executive.configure({.period_ns = options.sim.period_ns, .stage_timer = &m.stage_timer}); !s) {
    return s;
  }
  m.sim_stage = std::make_unique<SimStepStage>(m.world);
  m.sense_stage = std::make_unique<SenseStage>(m.world, m.world);
  m.executive.add_stage(task_spec(Task::kSim), *m.sim_stage);
  if (options.paced_real_time) {
    m.camera_stage = std::make_unique<SimCameraStage>(*m.sense_stage);
    m.executive.add_stage({.name = "sim_camera"}, *m.camera_stage);
  }
  m.executive.add_stage(task_spec(Task::kSense), *m.sense_stage);

  if (options.perception || agent.perception) {
    m.perception = std::make_unique<perception::Perception>();
    m.perception->configure(options.perception_params, m.world.camera_spec(), m.world.limits());
    m.perception->start(m.options.worker_timing);
    m.perception_input_stage = std::make_unique<PerceptionInputStage>(*m.sense_stage, *m.perception);
    rt::StageSpec input = task_spec(Task::kScan);
    input.name = "perception_input";
    input.budget_ns = 0;
    input.grouped = false;
    m.executive.add_stage(input, *m.perception_input_stage);
    m.executive.add_stage(task_spec(Task::kScan), m.perception->scan_stage());
    m.executive.add_stage(task_spec(Task::kWaypoints), m.perception->waypoint_stage());
    m.executive.add_stage(task_spec(Task::kTracking), m.perception->tracking_stage());
    m.executive.add_stage(task_spec(Task::kForecast), m.perception->forecast_stage());
    m.executive.add_stage(task_spec(Task::kMapping), m.perception->mapping_stage());
    m.pra_stage = std::make_unique<planning::PraStage>(*m.perception, std::make_unique<planning::AnalyticPra>());
    m.executive.add_stage(task_spec(Task::kPra), *m.pra_stage);
  }

  if (agent.hierarchical) {
    planning::PlannerTiming timing = options.planner_timing;
    timing.mode = m.options.worker_timing;
    timing.serial = agent.serial;
    std::unique_ptr<planning::BrainPolicy> brain;
    std::vector<std::unique_ptr<planning::CerebellumPolicy>> cerebellum;
    const size_t cerebellum_workers = agent.serial ? 1 : kMaxPaths;
    if (options.backend == "offline") {
      brain = std::make_unique<planning::OfflineBrainPolicy>();
      for (size_t k = 0; k < cerebellum_workers; ++k) cerebellum.push_back(std::make_unique<planning::OfflineCerebellumPolicy>());
    } else {
      std::string why;
      if (options.backend == "openai") {
        m.backend = planning::make_openai_backend(options.openai);
        if (!options.record_path.empty()) {
          m.backend = planning::make_recording_backend(std::move(m.backend), options.record_path, why);
        }
      } else if (options.backend.rfind("replay:", 0) == 0) {
        m.backend = planning::make_replay_backend(options.backend.substr(7), why);
      } else {
        why = "unknown backend '" + options.backend + "' (offline, openai, replay:FILE)";
      }
      if (!m.backend) {
        if (error) *error = why;
        return {rt::StatusCode::kInvalidArgument, "planner backend"};
      }
      brain = std::make_unique<planning::LlmBrainPolicy>(*m.backend);
      for (size_t k = 0; k < cerebellum_workers; ++k) cerebellum.push_back(std::make_unique<planning::LlmCerebellumPolicy>(*m.backend));
    }
    m.workers.start(timing, m.world.mission(), std::move(brain), std::move(cerebellum));
    planning::ControllerParams controller = options.controller;
    controller.use_cerebellum = agent.cerebellum;
    controller.risk_available = agent.pra;
    m.controller = std::make_unique<planning::HierarchicalController>(m.workers, controller, m.world.limits());
    m.controller->reset(m.world.mission());
    m.agent_stage = std::make_unique<HierarchicalStage>(*m.sense_stage, m.world, *m.perception, *m.pra_stage,
                                                        *m.controller, static_cast<double>(options.sim.period_ns) * 1e-9);
  } else if (agent.sampling) {
    m.sampling = std::make_unique<planning::SamplingPlanner>(
        agent.anticipatory ? planning::PeopleCost::kAnticipatory : planning::PeopleCost::kReactive,
        planning::SamplingParams{}, m.world.limits());
    m.agent_stage = std::make_unique<SamplingStage>(*m.sense_stage, m.world, m.world.mission(), *m.perception, *m.sampling);
  } else {
    m.route_follower.reset(m.world.mission());
    m.agent_stage = std::make_unique<RouteFollowerStage>(*m.sense_stage, m.world, m.route_follower);
  }
  m.executive.add_stage(task_spec(Task::kAgent), *m.agent_stage);
  return rt::Status::ok();
}

void SimEpisode::start() {
  impl_->wall_start_ns = rt::monotonic_now_ns();
  impl_->executive.activate(impl_->options.rt_setup, &impl_->rt_report);
}

bool SimEpisode::step() { return !impl_->world.done() && impl_->executive.step(); }

EpisodeOutcome SimEpisode::finish() {
  Impl& m = *impl_;
  EpisodeOutcome out;
  m.executive.deactivate();
  out.wall_s = rt::ns_to_s(rt::monotonic_now_ns() - m.wall_start_ns);
  out.ticks = m.executive.ticks_run();
  out.deadline_misses = m.executive.total_misses();
  out.cycle_slips = m.executive.cycle_slips();
  out.metrics = m.world.metrics();
  out.rt_setup = m.rt_report;
  m.workers.stop();
  if (m.controller) out.planner = m.controller->stats();
  if (m.perception) {
    out.map_saved = m.perception->stop(m.options.save_map_path);
    out.perception = m.perception->counters();
  }
  return out;
}

EpisodeOutcome SimEpisode::run() {
  start();
  while (step()) {
  }
  return finish();
}

}  // namespace ahead::firmware
