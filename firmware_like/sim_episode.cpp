#include "firmware_like/sim_episode.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>

#include <spdlog/spdlog.h>

#include "firmware_like/log_drain.hpp"
#include "firmware_like/task_table.hpp"
#include "hal/sensors.hpp"
#include "planning/llm/llm_policies.hpp"
#include "planning/pra_stage.hpp"
#include "planning/route_follower.hpp"
#include "planning/sampling_planner.hpp"
#include "rt/clock.hpp"

namespace ahead::firmware {

const std::vector<std::string>& episode_agent_names() {
  static const std::vector<std::string> names = {"reactive",
                                                 "anticipatory",
                                                 "ahead",
                                                 "ahead-no-pra",
                                                 "ahead-serial",
                                                 "ahead-no-cerebellum",
                                                 "ahead-no-pra-no-cerebellum",
                                                 "route-follower"};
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

// HAL calls of a stage that failed: counted, the first one's call and (static) message
// kept for the report at the end of the episode (logged once, with the count).
struct HalErrors {
  uint64_t count = 0;
  const char* first_call = nullptr;
  const char* first_message = nullptr;
  void note(const char* call, const rt::Status& status) noexcept {
    if (status) return;
    if (count++ == 0) {
      first_call = call;
      first_message = status.message();
    }
  }
};

// sense, sim_camera -> perception_input, agents: this tick's readings of the HAL. The
// panorama is double-buffered so perception always sees a complete frame.
struct SensorReadings {
  hal::OdometrySample odometry;
  std::array<hal::PanoramaFrame, 2> frames;
  int newest = 0;

  void allocate(const hal::CameraSpec& camera) {  // set-up time
    for (hal::PanoramaFrame& f : frames) f.allocate(camera);
  }
  const hal::PanoramaFrame& newest_frame() const { return frames[static_cast<size_t>(newest)]; }
  // The panorama read into the older buffer; on the simulated HAL this renders the frame.
  // Not ready (no new frame) is the usual case between camera frames, not an error.
  void capture(hal::Sensors& sensors) noexcept {
    if (sensors.read_panorama(frames[static_cast<size_t>(1 - newest)])) newest = 1 - newest;
  }
};

// Reads the HAL: odometry every tick, and the newest panorama when the camera has one
// (unless the sim_camera stage reads it).
class SenseStage final : public rt::Stage {
 public:
  SenseStage(hal::Sensors& sensors, hal::Base& base, bool capture_panorama, SensorReadings& out)
      : sensors_(sensors), base_(base), capture_panorama_(capture_panorama), out_(out) {}
  void run(const rt::TickInfo&) noexcept override {
    // On failure the previous sample stays (its stamp tells the consumers its age).
    hal_errors_.note("read_odometry", base_.read_odometry(out_.odometry));
    if (capture_panorama_) out_.capture(sensors_);
  }
  const HalErrors& hal_errors() const { return hal_errors_; }

 private:
  hal::Sensors& sensors_;
  hal::Base& base_;
  bool capture_panorama_;
  SensorReadings& out_;
  HalErrors hal_errors_;
};

// Paced real time: the simulated camera renders in its own stage without a budget, like
// the world's step, so the simulator's work is not charged to the sense budget (a real
// camera delivers into a buffer). Runs just before the sense stage: same data as lockstep.
class SimCameraStage final : public rt::Stage {
 public:
  SimCameraStage(hal::Sensors& sensors, SensorReadings& out) : sensors_(sensors), out_(out) {}
  void run(const rt::TickInfo&) noexcept override { out_.capture(sensors_); }

 private:
  hal::Sensors& sensors_;
  SensorReadings& out_;
};

// Feeds perception the newest frame it has not processed yet (runs just before it).
class PerceptionInputStage final : public rt::Stage {
 public:
  PerceptionInputStage(const SensorReadings& in, perception::FrameInput& out) : in_(in), out_(out) {}
  void run(const rt::TickInfo& tick) noexcept override {
    const hal::PanoramaFrame& frame = in_.newest_frame();
    const bool fresh = frame.sequence > last_sequence_;
    last_sequence_ = std::max(last_sequence_, frame.sequence);
    out_ = {fresh ? &frame : nullptr, in_.odometry, tick.release_ns};
  }

 private:
  const SensorReadings& in_;
  perception::FrameInput& out_;
  uint64_t last_sequence_ = 0;
};

// An agent stage: run() computes command_; within budget it goes to the base (what the
// stage writes), past the budget the base gets a stop instead. A refused command is counted.
class CommandStage : public rt::Stage {
 public:
  explicit CommandStage(hal::Base& out) : base_(out) {}
  void commit() noexcept override { hal_errors_.note("send_velocity", base_.send_velocity(command_)); }
  void on_overrun(rt::OverrunPolicy) noexcept override {
    hal_errors_.note("send_velocity", base_.send_velocity(hal::VelocityCommand{}));
  }
  const HalErrors& hal_errors() const { return hal_errors_; }

 protected:
  hal::VelocityCommand command_;

 private:
  hal::Base& base_;
  HalErrors hal_errors_;
};

// The route follower: route hint in, velocity command out.
class RouteFollowerStage final : public CommandStage {
 public:
  RouteFollowerStage(const SensorReadings& readings, planning::RouteFollower& agent, hal::Base& out)
      : CommandStage(out), readings_(readings), agent_(agent) {}
  void run(const rt::TickInfo&) noexcept override { command_ = agent_.step(readings_.odometry); }

 private:
  const SensorReadings& readings_;
  planning::RouteFollower& agent_;
};

// The AHead family: the hierarchical controller (publish contexts, select, execute).
class HierarchicalStage final : public CommandStage {
 public:
  HierarchicalStage(const SensorReadings& readings, const perception::PerceptionOutputs& perception,
                    const planning::RiskOutput& risk, planning::HierarchicalController& controller, double dt_s,
                    hal::Base& out)
      : CommandStage(out),
        readings_(readings),
        perception_(perception),
        risk_(risk),
        controller_(controller),
        dt_s_(dt_s) {}
  void run(const rt::TickInfo&) noexcept override {
    const hal::OdometrySample& odometry = readings_.odometry;
    command_ = controller_.step(odometry.stamp_ns, dt_s_, odometry, perception_, &risk_.newest());
  }

 private:
  const SensorReadings& readings_;
  const perception::PerceptionOutputs perception_;
  const planning::RiskOutput& risk_;
  planning::HierarchicalController& controller_;
  double dt_s_;
};

// The baselines: route guidance from the shared candidate paths (the offline Brain's
// route progress, without risk), velocity sampling toward it.
class SamplingStage final : public CommandStage {
 public:
  SamplingStage(const SensorReadings& readings, const hal::Mission& mission,
                const perception::PerceptionOutputs& perception, const planning::SamplingPlanner& planner,
                const GuidanceParams& guidance, const planning::OfflineBrainParams& brain, hal::Base& out)
      : CommandStage(out),
        readings_(readings),
        mission_(mission),
        perception_(perception),
        planner_(planner),
        guidance_(guidance),
        brain_(brain) {}
  void run(const rt::TickInfo&) noexcept override {
    const hal::OdometrySample& odometry = readings_.odometry;
    const hal::Pose2D& pose = odometry.pose;
    command_ = hal::VelocityCommand{};
    command_.stamp_ns = odometry.stamp_ns;
    const auto& route = mission_.route;
    if (!route.empty() &&
        std::hypot(route.back().x_m - pose.x_m, route.back().y_m - pose.y_m) < guidance_.stop_distance_m) {
      command_.stop_episode = true;
      return;
    }
    const perception::PathSet& paths = perception_.paths;
    if (perception_.scan.fresh && !paths.paths.empty()) {  // re-choose the guidance path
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
        if (std::hypot(k.position.x_m - pose.x_m, k.position.y_m - pose.y_m) >= guidance_.lookahead_m) {
          guide = k.position;
          break;
        }
      }
    } else if (!route.empty()) {
      guide = hal::Point2{route[0].x_m, route[0].y_m};
    }
    command_ = planner_.plan(odometry, guide, perception_.free_space, perception_.detections, perception_.sogm);
  }

 private:
  const SensorReadings& readings_;
  const hal::Mission& mission_;
  const perception::PerceptionOutputs perception_;
  const planning::SamplingPlanner& planner_;
  const GuidanceParams guidance_;
  planning::OfflineBrain brain_;
  planning::BrainMemory memory_;
  perception::CandidatePath guide_path_;
  bool has_guide_ = false;
};

}  // namespace

struct SimEpisode::Impl {
  EpisodeClock clock;
  rt::MonotonicClock stage_timer;
  rt::Executive executive{clock};
  sim::SimWorld world;
  std::unique_ptr<perception::Perception> perception;
  planning::RouteFollower route_follower;
  SensorReadings readings;  // the hand-offs outside perception
  planning::RiskOutput risk;
  std::unique_ptr<SimStepStage> sim_stage;
  std::unique_ptr<SimCameraStage> camera_stage;  // paced real time only
  std::unique_ptr<SenseStage> sense_stage;
  std::unique_ptr<PerceptionInputStage> perception_input_stage;
  std::unique_ptr<planning::PraStage> pra_stage;
  std::unique_ptr<CommandStage> agent_stage;
  std::unique_ptr<planning::LlmBackend> backend;  // before the workers: they use it
  planning::PlannerWorkers workers;
  std::unique_ptr<planning::HierarchicalController> controller;
  std::unique_ptr<planning::SamplingPlanner> sampling;
  EpisodeOptions options;
  int64_t wall_start_ns = 0;
  rt::RtSetupReport rt_report;
  rt::LogRing log_ring;  // the loop's log (executive, controller), drained by log_drain
  LogDrain log_drain;
  std::string log_source;  // "<agent> <episode id>": the prefix of this episode's log lines
};

SimEpisode::SimEpisode() : impl_(std::make_unique<Impl>()) {}
SimEpisode::~SimEpisode() {
  impl_->workers.stop();
  if (impl_->perception) impl_->perception->stop();
}

const sim::SimWorld& SimEpisode::world() const { return impl_->world; }
const perception::Perception* SimEpisode::perception() const { return impl_->perception.get(); }
const planning::RiskSet* SimEpisode::risk() const { return impl_->pra_stage ? &impl_->risk.newest() : nullptr; }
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
  resolve_shared(m.options.params);
  const Parameters& params = m.options.params;
  m.log_source = options.agent + " " + episode.id;
  if (options.paced_real_time) m.options.worker_timing = rt::TimingMode::kRealTime;
  m.clock.set_paced(options.paced_real_time);
  if (rt::Status s = m.world.configure(params.sim, episode, options.seed); !s) {
    if (error) *error = s.message();
    return s;
  }
  if (rt::Status s =
          m.executive.configure({.period_ns = params.sim.period_ns, .stage_timer = &m.stage_timer, .log = &m.log_ring});
      !s) {
    if (error) *error = std::string("executive: ") + s.message();
    return s;
  }
  // The stages, wired: each constructor takes what its stage reads and, after /* -> */,
  // what it writes (the stage's row in task_table.hpp); registered from the table at the end.
  TaskStages stages;
  m.readings.allocate(m.world.camera_spec());
  m.sim_stage = std::make_unique<SimStepStage>(/* -> */ m.world);
  stages[Task::kSim] = m.sim_stage.get();
  if (options.paced_real_time) {
    m.camera_stage = std::make_unique<SimCameraStage>(m.world, /* -> */ m.readings);
    stages[Task::kSimCamera] = m.camera_stage.get();
  }
  m.sense_stage =
      std::make_unique<SenseStage>(m.world, m.world, /*capture_panorama=*/!m.camera_stage, /* -> */ m.readings);
  stages[Task::kSense] = m.sense_stage.get();

  if (options.perception || agent.perception) {
    m.perception = std::make_unique<perception::Perception>();
    m.perception->configure(params.perception, m.world.camera_spec(), m.world.limits());
    m.perception->start(m.options.worker_timing);
    perception::Perception& p = *m.perception;
    m.perception_input_stage = std::make_unique<PerceptionInputStage>(m.readings, /* -> */ p.input());
    stages[Task::kPerceptionInput] = m.perception_input_stage.get();
    stages[Task::kScan] = &p.scan_stage();  // wired in perception/pipeline.hpp
    stages[Task::kWaypoints] = &p.waypoint_stage();
    stages[Task::kTracking] = &p.tracking_stage();
    stages[Task::kForecast] = &p.forecast_stage();
    stages[Task::kMapping] = &p.mapping_stage();
    const perception::PerceptionOutputs out = p.outputs();
    m.pra_stage = std::make_unique<planning::PraStage>(out.scan, out.paths, out.sogm, /* -> */ m.risk,
                                                       std::make_unique<planning::AnalyticPra>(params.pra), params.pra,
                                                       params.risk_compiler);
    stages[Task::kPra] = m.pra_stage.get();
  }

  if (agent.hierarchical) {
    planning::PlannerTiming timing = params.planner_timing;
    timing.mode = m.options.worker_timing;
    timing.serial = agent.serial;
    std::unique_ptr<planning::BrainPolicy> brain;
    std::vector<std::unique_ptr<planning::CerebellumPolicy>> cerebellum;
    const size_t cerebellum_workers = agent.serial ? 1 : kMaxPaths;
    if (params.backend == "offline") {
      brain = std::make_unique<planning::OfflineBrainPolicy>(params.brain);
      for (size_t k = 0; k < cerebellum_workers; ++k) {
        cerebellum.push_back(std::make_unique<planning::OfflineCerebellumPolicy>(params.cerebellum));
      }
    } else {
      std::string why;
      if (params.backend == "openai") {
        m.backend = planning::make_openai_backend(params.openai);
        if (!options.record_path.empty()) {
          m.backend = planning::make_recording_backend(std::move(m.backend), options.record_path, why);
        }
      } else if (params.backend.rfind("replay:", 0) == 0) {
        m.backend = planning::make_replay_backend(params.backend.substr(7), why);
      } else {
        why = "unknown backend '" + params.backend + "' (offline, openai, replay:FILE)";
      }
      if (!m.backend) {
        if (error) *error = why;
        return {rt::StatusCode::kInvalidArgument, "planner backend"};
      }
      brain = std::make_unique<planning::LlmBrainPolicy>(*m.backend, params.brain_history_tokens,
                                                         params.brain.subgoal_reached_m);
      for (size_t k = 0; k < cerebellum_workers; ++k)
        cerebellum.push_back(std::make_unique<planning::LlmCerebellumPolicy>(*m.backend));
    }
    m.workers.start(timing, m.world.mission(), std::move(brain), std::move(cerebellum));
    planning::ControllerParams controller = params.controller;
    controller.use_cerebellum = agent.cerebellum;
    controller.risk_available = agent.pra;
    m.controller = std::make_unique<planning::HierarchicalController>(m.workers, controller, m.world.limits());
    m.controller->reset(m.world.mission());
    m.controller->set_log(&m.log_ring);
    m.agent_stage = std::make_unique<HierarchicalStage>(m.readings, m.perception->outputs(), m.risk, *m.controller,
                                                        static_cast<double>(params.sim.period_ns) * 1e-9,
                                                        /* -> */ m.world);
  } else if (agent.sampling) {
    m.sampling = std::make_unique<planning::SamplingPlanner>(
        agent.anticipatory ? planning::PeopleCost::kAnticipatory : planning::PeopleCost::kReactive, params.sampling,
        m.world.limits());
    m.agent_stage = std::make_unique<SamplingStage>(m.readings, m.world.mission(), m.perception->outputs(), *m.sampling,
                                                    params.guidance, params.brain, /* -> */ m.world);
  } else {
    m.route_follower = planning::RouteFollower(params.route_follower);
    m.route_follower.reset(m.world.mission());
    m.agent_stage = std::make_unique<RouteFollowerStage>(m.readings, m.route_follower, /* -> */ m.world);
  }
  stages[Task::kAgent] = m.agent_stage.get();
  if (rt::Status s = stages.register_with(m.executive, params.stage_budget_ns); !s) {
    if (error) *error = std::string("stage table: ") + s.message();
    return s;
  }
  spdlog::debug("{}: set up, {} stages, backend {}, {}", m.log_source, m.executive.stage_count(), params.backend,
                options.paced_real_time ? "paced real time" : "lockstep");
  return rt::Status::ok();
}

namespace {

// What a user must see, once per episode with counts: every request of a role failing
// is a warning, some failing is information; with the first failure's detail.
void log_requests(const std::string& source, const char* role, const planning::PlannerRequestStats& r) {
  if (r.failures == 0) return;
  if (r.failures == r.requests) {
    spdlog::warn("{}: every {} request failed ({} of {}); the first: {}", source, role, r.failures, r.requests,
                 r.first_error);
  } else {
    spdlog::info("{}: {} of {} {} requests failed; the first: {}", source, r.failures, r.requests, role, r.first_error);
  }
}

}  // namespace

rt::Status SimEpisode::start() {
  Impl& m = *impl_;
  m.wall_start_ns = rt::monotonic_now_ns();
  m.log_drain.start(m.log_ring, m.log_source);  // before the RT setup: the drain stays SCHED_OTHER
  return m.executive.activate(m.options.rt_setup, &m.rt_report);
}

bool SimEpisode::step() { return !impl_->world.done() && impl_->executive.step(); }

EpisodeOutcome SimEpisode::finish() {
  Impl& m = *impl_;
  EpisodeOutcome out;
  if (rt::Status s = m.executive.deactivate(); !s) spdlog::warn("{}: finish(): {}", m.log_source, s.message());
  out.wall_s = rt::ns_to_s(rt::monotonic_now_ns() - m.wall_start_ns);
  out.ticks = m.executive.ticks_run();
  out.deadline_misses = m.executive.total_misses();
  out.cycle_slips = m.executive.cycle_slips();
  out.metrics = m.world.metrics();
  out.rt_setup = m.rt_report;
  m.workers.stop();
  m.log_drain.stop();
  if (m.controller) out.planner = m.controller->stats();
  out.brain_requests = m.workers.brain_requests();
  out.cerebellum_requests = m.workers.cerebellum_requests();
  log_requests(m.log_source, "Brain", out.brain_requests);
  log_requests(m.log_source, "Cerebellum", out.cerebellum_requests);
  for (const HalErrors* e : {m.sense_stage ? &m.sense_stage->hal_errors() : nullptr,
                             m.agent_stage ? &m.agent_stage->hal_errors() : nullptr}) {
    if (e == nullptr || e->count == 0) continue;
    out.hal_errors += e->count;
    spdlog::warn("{}: {} {} calls failed; the first: {}", m.log_source, e->count, e->first_call, e->first_message);
  }
  if (m.perception) {
    out.map_saved = m.perception->stop(m.options.save_map_path);
    out.perception = m.perception->counters();
  }
  return out;
}

EpisodeOutcome SimEpisode::run() {
  if (rt::Status s = start(); !s) spdlog::error("{}: the loop did not start: {}", impl_->log_source, s.message());
  while (step()) {
  }
  return finish();
}

}  // namespace ahead::firmware
