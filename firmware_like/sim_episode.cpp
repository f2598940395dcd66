#include "firmware_like/sim_episode.hpp"
#include "firmware_like/telemetry.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>

#include <spdlog/spdlog.h>

#include "firmware_like/log_drain.hpp"
#include "firmware_like/run_hal.hpp"
#include "firmware_like/run_replay.hpp"
#include "firmware_like/supervisor_stage.hpp"
#include "firmware_like/task_table.hpp"
#include "firmware_like/tick_digest.hpp"
#include "hal/sensors.hpp"
#include "planning/llm/llm_policies.hpp"
#include "planning/pra_stage.hpp"
#include "planning/route_follower.hpp"
#include "planning/sampling_planner.hpp"
#include "rt/clock.hpp"
#include "sim_hal/view_camera.hpp"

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

// The executive's clock, on the episode's time line. That line starts at one period:
// the world steps before the loop senses, so the first tick (released at one period)
// reads the world at its release time and every input's age is judged against the
// release. Lockstep (default): the simulated clock. Paced: CLOCK_MONOTONIC (absolute
// clock_nanosleep); it reads the start until the loop first waits for a release and
// then the start plus wall time since then, so the first tick is released on time.
// Loop thread only.
class EpisodeClock final : public rt::Clock {
 public:
  void configure(bool paced, int64_t start_ns) noexcept {
    paced_ = paced;
    start_ns_ = start_ns;
    origin_ns_ = -1;
    simulated_.reset_ns(start_ns);
  }
  // Run recordings: a real-time run notes every value the loop reads; a replay of one
  // reads the recorded values instead, so the schedule, the overrun verdicts and the
  // deadlines come out as they did. Set-up time.
  void record_to(RunRecorder* recorder) noexcept { recorder_ = recorder; }
  void replay_from(ReplayTiming* timing) noexcept { replay_ = timing; }

  int64_t now_ns() const noexcept override {
    if (replay_ != nullptr) return replay_->next_clock_read();
    const int64_t now = unrecorded_now_ns();
    if (recorder_ != nullptr) recorder_->note_clock_read(now);
    return now;
  }
  int64_t sleep_until_ns(int64_t deadline_ns) noexcept override {
    if (replay_ != nullptr) return replay_->next_clock_read();
    const int64_t woke = unrecorded_sleep_until_ns(deadline_ns);
    if (recorder_ != nullptr) recorder_->note_clock_read(woke);
    return woke;
  }
  bool is_real_time() const noexcept override { return paced_; }
  // Fault injection (stage-overrun): time a stage spends computing; lockstep moves the
  // simulated clock, paced real time really waits (a replay reads the time it took).
  void spend_ns(int64_t delta_ns) noexcept {
    if (replay_ != nullptr) return;
    if (!paced_) {
      simulated_.advance_ns(delta_ns);
    } else {
      monotonic_.sleep_until_ns(rt::monotonic_now_ns() + delta_ns);
    }
  }

 private:
  friend class UnrecordedClock;
  int64_t unrecorded_now_ns() const noexcept {
    if (!paced_) return simulated_.now_ns();
    return origin_ns_ < 0 ? start_ns_ : start_ns_ + rt::monotonic_now_ns() - origin_ns_;
  }
  int64_t unrecorded_sleep_until_ns(int64_t deadline_ns) noexcept {
    if (!paced_) return simulated_.sleep_until_ns(deadline_ns);
    if (origin_ns_ < 0) origin_ns_ = rt::monotonic_now_ns();  // the episode's time starts now
    return monotonic_.sleep_until_ns(deadline_ns - start_ns_ + origin_ns_) - origin_ns_ + start_ns_;
  }

  rt::SimulatedClock simulated_;
  rt::MonotonicClock monotonic_;
  RunRecorder* recorder_ = nullptr;
  ReplayTiming* replay_ = nullptr;
  bool paced_ = false;
  int64_t start_ns_ = 0;
  int64_t origin_ns_ = -1;  // paced: CLOCK_MONOTONIC at the episode's start (-1: not yet)
};

// The episode's clock for what is not the loop's schedule (a real base stamping its
// frames): the same time, never recorded, so those reads do not enter a recording.
class UnrecordedClock final : public rt::Clock {
 public:
  explicit UnrecordedClock(EpisodeClock& clock) : clock_(clock) {}
  int64_t now_ns() const noexcept override { return clock_.unrecorded_now_ns(); }
  int64_t sleep_until_ns(int64_t deadline_ns) noexcept override {
    return clock_.unrecorded_sleep_until_ns(deadline_ns);
  }
  bool is_real_time() const noexcept override { return clock_.is_real_time(); }

 private:
  EpisodeClock& clock_;
};

// The world: advances the simulation at the start of each tick to the tick's release,
// so the world's time stays the schedule's: by one period in lockstep, by the time since
// the last tick in paced real time (longer after a cycle slip: the world sub-steps, but
// senses and renders once, not once per release skipped). Hardware in the loop: the
// world's robot follows a real base's newest odometry.
class SimStepStage final : public rt::Stage {
 public:
  // views: keeps each tick's world for the Brain's views (null: no views wanted).
  SimStepStage(hal::Base* real_base, sim::SimWorld& world, sim::SimViewCamera* views)
      : real_base_(real_base), world_(world), views_(views) {}
  void run(const rt::TickInfo& tick) noexcept override {
    step(tick);
    if (views_) views_->capture(tick.release_ns, world_.robot_pose(), world_.people());
  }

 private:
  void step(const rt::TickInfo& tick) noexcept {
    const int64_t dt_ns = tick.release_ns - world_time_ns_;
    world_time_ns_ = tick.release_ns;
    if (real_base_ == nullptr) {
      world_.step(dt_ns);
      return;
    }
    // No odometry yet: the robot stays where the previous sample put it.
    if (real_base_->read_odometry(odometry_)) have_odometry_ = true;
    if (have_odometry_) {
      world_.step_following(odometry_, dt_ns);
    } else {
      hal::OdometrySample start;
      start.pose = world_.robot_pose();
      world_.step_following(start, dt_ns);
    }
  }

  hal::Base* real_base_;
  sim::SimWorld& world_;
  sim::SimViewCamera* views_;
  int64_t world_time_ns_ = 0;  // the world starts at 0, the schedule one period later
  hal::OdometrySample odometry_;
  bool have_odometry_ = false;
};

// Hardware in the loop: the supervisor's commands go to the real base; the agent's STOP
// also ends the world's episode (the simulated base never moves).
class RealBaseOutput final : public hal::Base {
 public:
  RealBaseOutput(hal::Base& real, sim::SimWorld& world) : real_(real), world_(world) {}
  const hal::BaseLimits& limits() const noexcept override { return real_.limits(); }
  rt::Status enable() noexcept override { return real_.enable(); }
  rt::Status disable() noexcept override { return real_.disable(); }
  rt::Status clear_faults() noexcept override { return real_.clear_faults(); }
  int64_t command_timeout_ns() const noexcept override { return real_.command_timeout_ns(); }
  rt::Status send_velocity(const hal::VelocityCommand& command) noexcept override {
    if (command.stop_episode) (void)world_.send_velocity(command);  // ends the episode; cannot fail
    return real_.send_velocity(command);
  }
  rt::Status read_odometry(hal::OdometrySample& out) noexcept override { return real_.read_odometry(out); }
  rt::Status read_status(hal::BaseStatus& out) noexcept override { return real_.read_status(out); }

 private:
  hal::Base& real_;
  sim::SimWorld& world_;
};

// sense, sim_camera -> perception_input, agents: this tick's readings of the HAL. The
// panorama is double-buffered so perception always sees a complete frame.
struct SensorReadings {
  hal::OdometrySample odometry;
  hal::BaseStatus base_status;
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

// Reads the HAL: odometry and the base's status every tick (the panorama arrives through
// the camera stage).
class SenseStage final : public rt::Stage {
 public:
  SenseStage(hal::Base& base, SensorReadings& out) : base_(base), out_(out) {}
  void run(const rt::TickInfo&) noexcept override {
    // On failure the previous sample stays (its stamp tells the consumers its age).
    hal_errors_.note("read_odometry", base_.read_odometry(out_.odometry));
    hal_errors_.note("read_status", base_.read_status(out_.base_status));
  }
  const HalErrors& hal_errors() const { return hal_errors_; }

 private:
  hal::Base& base_;
  SensorReadings& out_;
  HalErrors hal_errors_;
};

// The simulated camera renders in its own stage without a budget, like the world's step,
// so the simulator's work is not charged to the sense budget (a real camera delivers into
// a buffer). Runs just before the sense stage.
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

// An agent stage: compute() fills command_, which goes to the supervisor as this tick's
// proposal, on time unless the stage ran past its budget. Fault injection
// (stage-overrun) makes every run spend extra time on the schedule clock.
class CommandStage : public rt::Stage {
 public:
  explicit CommandStage(AgentProposal& out) : out_(out) {}
  void run(const rt::TickInfo& tick) noexcept final {
    compute(tick);
    if (overrun_clock_ != nullptr) overrun_clock_->spend_ns(overrun_ns_);
  }
  void commit() noexcept override { out_ = {command_, true}; }
  void on_overrun(rt::OverrunPolicy) noexcept override { out_ = {command_, false}; }
  void inject_overrun(EpisodeClock& clock, int64_t extra_ns) noexcept {
    overrun_clock_ = &clock;
    overrun_ns_ = extra_ns;
  }

 protected:
  virtual void compute(const rt::TickInfo& tick) noexcept = 0;
  hal::VelocityCommand command_;

 private:
  AgentProposal& out_;
  EpisodeClock* overrun_clock_ = nullptr;
  int64_t overrun_ns_ = 0;
};

// The route follower: route hint in, velocity command out.
class RouteFollowerStage final : public CommandStage {
 public:
  RouteFollowerStage(const SensorReadings& readings, planning::RouteFollower& agent, AgentProposal& out)
      : CommandStage(out), readings_(readings), agent_(agent) {}

 private:
  void compute(const rt::TickInfo&) noexcept override { command_ = agent_.step(readings_.odometry); }
  const SensorReadings& readings_;
  planning::RouteFollower& agent_;
};

// The AHead family: the hierarchical controller (publish contexts, select, execute), on
// the tick's release time; the reflex fails closed when odometry or the scan is stale.
class HierarchicalStage final : public CommandStage {
 public:
  HierarchicalStage(const SensorReadings& readings, const perception::PerceptionOutputs& perception,
                    const planning::RiskOutput& risk, planning::HierarchicalController& controller, double period_s,
                    const FailsafeParams& freshness, AgentProposal& out)
      : CommandStage(out),
        readings_(readings),
        perception_(perception),
        risk_(risk),
        controller_(controller),
        period_s_(period_s),
        freshness_(freshness) {}

 private:
  void compute(const rt::TickInfo& tick) noexcept override {
    const hal::OdometrySample& odometry = readings_.odometry;
    const int64_t now = tick.release_ns;
    const bool fresh = now - odometry.stamp_ns <= freshness_.max_odometry_age_ns &&
                       now - perception_.scan.stamp_ns <= freshness_.max_scan_age_ns && perception_.scan.usable;
    // The time since the last tick: one period in lockstep, more after a slip in real time
    // (waits and scripts count time, not ticks).
    const double dt_s = last_release_ns_ < 0 ? period_s_ : static_cast<double>(now - last_release_ns_) * 1e-9;
    last_release_ns_ = now;
    command_ = controller_.step(now, dt_s, odometry, perception_, &risk_.newest(), fresh);
  }

  const SensorReadings& readings_;
  const perception::PerceptionOutputs perception_;
  const planning::RiskOutput& risk_;
  planning::HierarchicalController& controller_;
  double period_s_;
  int64_t last_release_ns_ = -1;
  FailsafeParams freshness_;
};

// The baselines: route guidance from the shared candidate paths (the offline Brain's
// route progress, without risk, with its blocked-path recovery: a stalled direction costs
// more, and a stall near the goal STOPs), velocity sampling toward it.
class SamplingStage final : public CommandStage {
 public:
  SamplingStage(const SensorReadings& readings, const hal::Mission& mission,
                const perception::PerceptionOutputs& perception, const planning::SamplingPlanner& planner,
                const GuidanceParams& guidance, const planning::OfflineBrainParams& brain, AgentProposal& out)
      : CommandStage(out),
        readings_(readings),
        mission_(mission),
        perception_(perception),
        planner_(planner),
        guidance_(guidance),
        brain_(brain) {}

 private:
  void compute(const rt::TickInfo&) noexcept override {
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
      context.stamp_ns = odometry.stamp_ns;  // the Brain's stall clock (blocked-path recovery, as AHead's)
      context.pose = pose;
      context.risk_available = false;
      for (const perception::CandidatePath& path : paths.paths) {
        planning::PathOption option;
        option.path = path;
        context.options.push_back(option);
      }
      const planning::BrainDecision d = brain_.decide(context, mission_, memory_);
      if (d.kind == planning::BrainDecision::Kind::kStop) {  // stalled near the goal (someone stands there)
        command_.stop_episode = true;
        return;
      }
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
    command_ = planner_.plan(odometry, guide, perception_.free_space(), perception_.detections, perception_.sogm());
  }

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

// Replay: in place of the world's step, the recording's tick; its number and release
// time must be the recorded ones (the schedule is part of what is replayed).
class ReplayStepStage final : public rt::Stage {
 public:
  ReplayStepStage(const RunRecording& recording, ReplayHal& hal) : recording_(recording), hal_(hal) {}
  void run(const rt::TickInfo& tick) noexcept override {
    if (hal_.finished()) return;
    const TickRecord& recorded = recording_.ticks[hal_.tick_index()];
    if (recorded.tick != tick.tick || recorded.release_ns != tick.release_ns) {
      hal_.diverge(describe_tick(recorded) + ": the replay released tick " + std::to_string(tick.tick) + " at " +
                   std::to_string(tick.release_ns) + " ns");
    }
  }

 private:
  const RunRecording& recording_;
  ReplayHal& hal_;
};

// What the record stage reads: the outputs compared on replay, and for an MCAP
// recording's viewing channels also the odometry, the stage times and the simulator's truth.
struct TickOutputSources {
  const perception::Perception* perception = nullptr;
  const planning::RiskOutput* risk = nullptr;  // null: no PRA
  const planning::HierarchicalController* controller = nullptr;
  const SupervisorStage* supervisor = nullptr;
  const hal::OdometrySample* odometry = nullptr;
  const rt::Executive* executive = nullptr;
  const sim::SimWorld* world = nullptr;  // null: no simulated people (a replay)
};

// The last stage of a recorded or replayed tick: the tick's outputs, to the recorder or
// compared with the recording's (the first difference is the replay's verdict).
class RecordStage final : public rt::Stage {
 public:
  RecordStage(const TickOutputSources& sources, RunRecorder* recorder, ReplayHal* replay, ReplayTiming* timing,
              const RunRecording* recording)
      : sources_(sources), recorder_(recorder), replay_(replay), timing_(timing), recording_(recording) {}
  void run(const rt::TickInfo& tick) noexcept override {
    const TickOutputs out = collect();
    if (recorder_ != nullptr) {
      if (recorder_->viewing()) fill_view(tick, out);
      recorder_->end_tick(tick.tick, tick.release_ns, out);
      return;
    }
    if (replay_->finished()) return;
    compare(recording_->ticks[replay_->tick_index()], out);
    if (timing_ != nullptr) timing_->end_tick();
    replay_->end_tick();
    if (!replay_->diverged()) ++matched_;
  }
  uint64_t matched() const { return matched_; }

 private:
  TickOutputs collect() noexcept {
    TickOutputs o;
    if (sources_.perception != nullptr) {
      const perception::PerceptionOutputs p = sources_.perception->outputs();
      o.paths_digest = digest(p.paths);
      o.tracks_digest = digest(p.tracks);
      // The SOGM changes only when the forecast commits (a buffer swap, a new stamp).
      const perception::Sogm& sogm = p.sogm();
      sogm_changed_ = &sogm != last_sogm_ || sogm.stamp_ns != last_sogm_stamp_;
      if (sogm_changed_) {
        last_sogm_ = &sogm;
        last_sogm_stamp_ = sogm.stamp_ns;
        last_sogm_digest_ = digest(sogm);
      }
      o.sogm_digest = last_sogm_digest_;
    }
    if (sources_.risk != nullptr) o.risk_digest = digest(sources_.risk->newest());
    if (sources_.controller != nullptr) {
      o.plan_context = sources_.controller->plan_context();
      o.primitive_index = static_cast<uint32_t>(sources_.controller->executor().primitive_index());
      if (const planning::Primitive* p = sources_.controller->executor().current()) {
        o.primitive_action = static_cast<uint8_t>(p->action);
        o.primitive_value = p->value;
      }
    }
    o.failsafe_state = static_cast<uint8_t>(sources_.supervisor->supervisor().state());
    o.command = sources_.supervisor->last_sent();
    return o;
  }

  // The tick as the viewing channels show it, in the recorder's buffers (no allocation).
  void fill_view(const rt::TickInfo& tick, const TickOutputs& out) noexcept {
    ViewTick& v = recorder_->view_tick();
    v.tick = tick.tick;
    v.release_ns = tick.release_ns;
    v.odometry = *sources_.odometry;
    v.command = out.command;
    v.failsafe_state = out.failsafe_state;
    const FailsafeStats& failsafe = sources_.supervisor->supervisor().stats();
    v.failsafe_transitions = failsafe.transitions;
    v.last_transition = failsafe.last;
    const rt::Executive& executive = *sources_.executive;
    v.stage_count = static_cast<uint32_t>(executive.stage_count());
    for (size_t i = 0; i < executive.stage_count(); ++i) {
      const rt::StageStats& stats = executive.stage_stats(i);
      v.stage_names[i] = executive.stage_spec(i).name;
      v.stage_time_ns[i] = stats.runs > 0 && stats.last_tick == tick.tick ? stats.last_time_ns : -1;
      if (executive.stage_spec(i).simulator) v.simulator_stages |= 1u << i;
    }
    if (sources_.perception != nullptr) {
      const perception::PerceptionOutputs p = sources_.perception->outputs();
      v.has_perception = true;
      v.tracks = p.tracks;
      v.paths = p.paths;
      if (sogm_changed_) recorder_->note_forecast(p.sogm());
      recorder_->note_static_map(sources_.perception->static_map(), tick.release_ns);
    }
    if (sources_.risk != nullptr) {
      v.has_risk = true;
      v.risk = sources_.risk->newest();
    }
    if (const planning::HierarchicalController* c = sources_.controller) {
      v.has_plan = true;
      v.plan_context = c->plan_context();
      v.brain = c->brain_decision();
      v.script = c->executor().script();
      v.plan_direction.clear();
      v.plan_reason = planning::DecisionReason::kStart;
      if (const planning::DecisionContext* context = c->plan_context_record()) {
        v.plan_reason = context->reason;
        if (v.brain.context_id == context->id && v.brain.choice < context->options.size())
          v.plan_direction = context->options[v.brain.choice].path.direction;
      }
    }
    if (sources_.world != nullptr) {
      const std::span<const sim::PersonState> people = sources_.world->people();
      v.has_truth = true;
      static_assert(sim::kMaxPeople <= kMaxTruthPeople, "a scenario file's people must all fit the view's truth");
      v.truth_count = static_cast<uint32_t>(std::min(people.size(), kMaxTruthPeople));
      for (uint32_t i = 0; i < v.truth_count; ++i) {
        const sim::PersonState& q = people[i];
        v.truth[i] = {q.position_m, q.velocity_mps, static_cast<float>(q.radius_m), static_cast<float>(q.height_m),
                      q.id};
      }
    }
  }

  void compare(const TickRecord& recorded, const TickOutputs& o) {
    const TickOutputs& r = recorded.outputs;
    std::string what;
    const auto check = [&](const char* name, uint64_t rec, uint64_t got) {
      if (rec == got || !what.empty()) return;
      char text[160];
      std::snprintf(text, sizeof text, "%s differs: recorded %#llx, replayed %#llx", name,
                    static_cast<unsigned long long>(rec), static_cast<unsigned long long>(got));
      what = text;
    };
    check("the candidate paths' digest", r.paths_digest, o.paths_digest);
    check("the tracks' digest", r.tracks_digest, o.tracks_digest);
    check("the SOGM digest", r.sogm_digest, o.sogm_digest);
    check("the risk set's (S_k, R_k) digest", r.risk_digest, o.risk_digest);
    check("the plan's context", r.plan_context, o.plan_context);
    check("the primitive index", r.primitive_index, o.primitive_index);
    check("the primitive's action", r.primitive_action, o.primitive_action);
    check("the primitive's value (bits)", std::bit_cast<uint32_t>(r.primitive_value),
          std::bit_cast<uint32_t>(o.primitive_value));
    check("the failsafe state", r.failsafe_state, o.failsafe_state);
    check("the command's linear speed (bits)", std::bit_cast<uint64_t>(r.command.linear_mps),
          std::bit_cast<uint64_t>(o.command.linear_mps));
    check("the command's yaw rate (bits)", std::bit_cast<uint64_t>(r.command.angular_radps),
          std::bit_cast<uint64_t>(o.command.angular_radps));
    check("the command's stop flag", r.command.stop_episode, o.command.stop_episode);
    if (!what.empty()) replay_->diverge(describe_tick(recorded) + ": " + what);
  }

  TickOutputSources sources_;
  RunRecorder* recorder_;
  ReplayHal* replay_;
  ReplayTiming* timing_;
  const RunRecording* recording_;
  uint64_t matched_ = 0;
  const perception::Sogm* last_sogm_ = nullptr;
  int64_t last_sogm_stamp_ = 0;
  bool sogm_changed_ = false;
  uint64_t last_sogm_digest_ = 0;
};

}  // namespace

struct SimEpisode::Impl {
  EpisodeClock clock;
  UnrecordedClock unrecorded_clock{clock};
  rt::MonotonicClock stage_timer;
  rt::Executive executive{clock};
  sim::SimWorld world;
  std::unique_ptr<RealBaseOutput> real_base;  // hardware in the loop only
  // What the loop senses and commands: the world, a real base, the recording decorators
  // in front of either, or the replayed HAL.
  hal::Base* base = &world;
  hal::Sensors* sensors = &world;
  hal::Mission mission;  // the world's, or the recording's
  hal::CameraSpec camera;
  hal::BaseLimits limits;
  std::unique_ptr<RunRecorder> recorder;  // --record-run
  std::unique_ptr<RecordingBase> recording_base;
  std::unique_ptr<RecordingSensors> recording_sensors;
  std::unique_ptr<ReplayHal> replay_hal;  // replay
  std::unique_ptr<rt::Stage> replay_step_stage;
  std::unique_ptr<RecordingPollTrace> poll_trace;  // a real-time run's worker polls, recorded
  std::unique_ptr<ReplayTiming> replay_timing;     // ... and replayed
  std::unique_ptr<RecordStage> record_stage;
  std::unique_ptr<perception::Perception> perception;
  planning::RouteFollower route_follower;
  SensorReadings readings;  // the hand-offs outside perception
  planning::RiskOutput risk;
  std::unique_ptr<SimStepStage> sim_stage;
  std::unique_ptr<SimCameraStage> camera_stage;
  std::unique_ptr<SenseStage> sense_stage;
  std::unique_ptr<PerceptionInputStage> perception_input_stage;
  std::unique_ptr<planning::PraStage> pra_stage;
  std::unique_ptr<CommandStage> agent_stage;
  AgentProposal proposal;        // agent -> supervisor
  OperatorState operator_state;  // operator -> supervisor, telemetry
  std::unique_ptr<OperatorStage> operator_stage;
  std::unique_ptr<SupervisorStage> supervisor_stage;
  std::unique_ptr<TelemetryStage> telemetry_stage;
  std::unique_ptr<planning::LlmBackend> backend;  // before the workers: they use it
  std::unique_ptr<sim::SimViewCamera> views;      // ... and this (the LLM Brain's views)
  planning::PlannerWorkers workers;
  std::unique_ptr<planning::HierarchicalController> controller;
  std::unique_ptr<planning::SamplingPlanner> sampling;
  EpisodeOptions options;
  int64_t wall_start_ns = 0;
  rt::RtSetupReport rt_report;
  rt::LogRing log_ring;  // the loop's log (executive, controller), drained by log_drain
  LogDrain log_drain;
  std::string log_source;     // "<agent> <episode id>": the prefix of this episode's log lines
  std::string pra_fallback;   // the learned PRA's weights failed: why the analytic one runs
  const char* pra_kind = "";  // "analytic" | "learned" ("": no PRA in this run)
  // Fault injections the loop applies (threads, stages), in time order, and the next due.
  std::vector<sim::FaultInjection> loop_faults;
  size_t next_loop_fault = 0;
  bool started = false;  // the base was enabled: every way out must stop it
  int64_t safe_stop_since_ns = -1;
  bool ended_by_safe_stop = false;
  // Every exit path: zero to the base, then disable it (idempotent). What was sent last
  // and whether the base took the disable, for the report.
  hal::VelocityCommand final_command;
  bool base_disabled = false;
  void stop_base() noexcept {
    if (base_disabled) return;
    (void)base->send_velocity(hal::VelocityCommand{});  // refused only by a base that is not moving
    final_command = hal::VelocityCommand{};
    base_disabled = static_cast<bool>(base->disable());
  }
  void apply_loop_fault(const sim::FaultInjection& fault) noexcept;
  bool done() const noexcept { return replay_hal ? replay_hal->finished() : world.done(); }
  std::string controller_divergence() const {
    return controller && controller->stats().replay_mismatches > 0 ? workers.divergence() : std::string();
  }
};

SimEpisode::SimEpisode() : impl_(std::make_unique<Impl>()) {}
SimEpisode::~SimEpisode() {
  if (impl_->started) impl_->stop_base();  // a run that never reached finish() (an exception)
  impl_->workers.stop();
  if (impl_->perception) impl_->perception->stop();
}

const sim::SimWorld& SimEpisode::world() const { return impl_->world; }
const perception::Perception* SimEpisode::perception() const { return impl_->perception.get(); }
const planning::RiskSet* SimEpisode::risk() const { return impl_->pra_stage ? &impl_->risk.newest() : nullptr; }
const planning::HierarchicalController* SimEpisode::controller() const { return impl_->controller.get(); }
const rt::Executive& SimEpisode::executive() const { return impl_->executive; }
void SimEpisode::reset_loop_stats() { impl_->executive.reset_stats(); }
const rt::Clock& SimEpisode::clock() const { return impl_->unrecorded_clock; }
FailsafeState SimEpisode::failsafe_state() const {
  return impl_->supervisor_stage ? impl_->supervisor_stage->supervisor().state() : FailsafeState::kNominal;
}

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
  m.clock.configure(options.paced_real_time, params.sim.period_ns);
  if (options.faults.size() > sim::kMaxFaultInjections) {
    if (error) *error = "at most " + std::to_string(sim::kMaxFaultInjections) + " fault injections";
    return {rt::StatusCode::kInvalidArgument, "fault injections"};
  }
  for (const sim::FaultInjection& f : options.faults) {
    const bool needs_planner = f.kind == sim::FaultKind::kLlmHang;
    const bool needs_worker = f.kind == sim::FaultKind::kWorkerThrow;
    if ((needs_planner && !agent.hierarchical) || (needs_worker && !agent.hierarchical && !agent.perception)) {
      if (error) {
        *error = std::string("fault ") + sim::fault_kind_name(f.kind) + ": agent " + options.agent + " has no " +
                 (needs_planner ? "planner (an ahead agent has)" : "worker thread (agents with perception have)");
      }
      return {rt::StatusCode::kInvalidArgument, "fault injection"};
    }
  }
  if (options.replay != nullptr) {
    if (options.base != nullptr || !options.record_run_path.empty() || options.paced_real_time) {
      if (error) *error = "a replay runs in lockstep on the recording's HAL only";
      return {rt::StatusCode::kInvalidArgument, "replay options"};
    }
    m.replay_hal =
        std::make_unique<ReplayHal>(*options.replay, params.sim.camera, params.sim.base, params.sim.command_timeout_ns);
    m.base = m.replay_hal.get();
    m.sensors = m.replay_hal.get();
    m.mission = options.replay_mission;
    if (options.replay_timing) {  // the workers as in real time, their polls as recorded
      m.replay_timing = std::make_unique<ReplayTiming>(*options.replay, *m.replay_hal);
      m.clock.replay_from(m.replay_timing.get());
      m.options.worker_timing = rt::TimingMode::kRealTime;
    }
  } else if (rt::Status s = m.world.configure(params.sim, episode, options.seed); !s) {
    if (error) *error = s.message();
    return s;
  } else {
    m.mission = m.world.mission();
  }
  m.camera = m.sensors->camera_spec();
  m.limits = m.base->limits();
  if (options.base != nullptr) {
    if (!options.paced_real_time) {
      if (error) *error = "a real base needs paced real time";
      return {rt::StatusCode::kInvalidArgument, "real base in lockstep"};
    }
    m.real_base = std::make_unique<RealBaseOutput>(*options.base, m.world);
    m.base = m.real_base.get();
  }
  if (!options.record_run_path.empty()) {
    if (options.worker_timing == rt::TimingMode::kRealTime && !options.paced_real_time) {
      if (error) *error = "--record-run: real-time workers on the lockstep clock cannot be replayed";
      return {rt::StatusCode::kInvalidArgument, "run recording"};
    }
    RunHeader header;
    header.agent = options.agent;
    header.seed = options.seed;
    header.episode_id = episode.id;
    header.real_time = options.paced_real_time;
    header.perception = options.perception;
    header.llm = params.backend != "offline";
    header.params = params;
    header.mission = m.mission;
    header.faults = options.faults;
    m.recorder = std::make_unique<RunRecorder>();
    std::string why;
    if (!m.recorder->open(options.record_run_path, run_header_yaml(header), m.camera, !options.paced_real_time,
                          params.record_view, why)) {
      if (error) *error = "--record-run: " + why;
      return {rt::StatusCode::kIoError, "run recording"};
    }
    m.recording_base = std::make_unique<RecordingBase>(*m.base, *m.recorder);
    m.base = m.recording_base.get();
    m.recording_sensors = std::make_unique<RecordingSensors>(*m.sensors, *m.recorder);
    m.sensors = m.recording_sensors.get();
    if (options.paced_real_time) {  // the timing decisions a replay must take the same way
      m.clock.record_to(m.recorder.get());
      m.poll_trace = std::make_unique<RecordingPollTrace>(*m.recorder);
    }
  }
  rt::PollTrace* const poll_trace =
      m.poll_trace ? static_cast<rt::PollTrace*>(m.poll_trace.get()) : m.replay_timing.get();
  if (!m.replay_hal) m.world.schedule_faults(options.faults.data(), options.faults.size());
  m.loop_faults.clear();
  for (const sim::FaultInjection& f : options.faults) {
    if (!sim::is_hal_fault(f.kind)) m.loop_faults.push_back(f);
  }
  std::stable_sort(m.loop_faults.begin(), m.loop_faults.end(),
                   [](const sim::FaultInjection& a, const sim::FaultInjection& b) { return a.at_ns < b.at_ns; });
  m.next_loop_fault = 0;
  if (rt::Status s =
          m.executive.configure({.period_ns = params.sim.period_ns, .stage_timer = &m.stage_timer, .log = &m.log_ring});
      !s) {
    if (error) *error = std::string("executive: ") + s.message();
    return s;
  }
  // The stages, wired: each constructor takes what its stage reads and, after /* -> */,
  // what it writes (the stage's row in task_table.hpp); registered from the table at the end.
  TaskStages stages;
  m.readings.allocate(m.camera);
  if (m.replay_hal) {
    m.replay_step_stage = std::make_unique<ReplayStepStage>(*options.replay, /* -> */ *m.replay_hal);
    stages[Task::kSim] = m.replay_step_stage.get();
  } else {
    // The LLM Brain's views (v_k): the world of every tick the Brain may still ask about.
    // In lockstep it asks within its modelled latency of the request; in real time at once
    // (the Brain has one request at a time), so a few seconds cover a busy host.
    if (agent.hierarchical && params.backend != "offline" && params.llm_brain.images) {
      m.views = std::make_unique<sim::SimViewCamera>();
      m.views->configure(m.world.map(), m.camera, params.sim.period_ns,
                         std::max<int64_t>(params.planner_timing.brain_latency_ns, 2'000'000'000) + 1'000'000'000);
    }
    m.sim_stage = std::make_unique<SimStepStage>(options.base, m.world, /* -> */ m.views.get());
    stages[Task::kSim] = m.sim_stage.get();
  }
  m.camera_stage = std::make_unique<SimCameraStage>(*m.sensors, /* -> */ m.readings);
  stages[Task::kSimCamera] = m.camera_stage.get();
  m.sense_stage = std::make_unique<SenseStage>(*m.base, /* -> */ m.readings);
  stages[Task::kSense] = m.sense_stage.get();

  if (options.perception || agent.perception) {
    m.perception = std::make_unique<perception::Perception>();
    m.perception->configure(params.perception, m.camera, m.limits);
    m.perception->start(m.options.worker_timing);
    m.perception->mapping_worker().set_poll_trace(poll_trace, 1 + kMaxPaths);  // after the planners' channels
    perception::Perception& p = *m.perception;
    m.perception_input_stage = std::make_unique<PerceptionInputStage>(m.readings, /* -> */ p.input());
    stages[Task::kPerceptionInput] = m.perception_input_stage.get();
    stages[Task::kScan] = &p.scan_stage();  // wired in perception/pipeline.hpp
    stages[Task::kWaypoints] = &p.waypoint_stage();
    stages[Task::kTracking] = &p.tracking_stage();
    stages[Task::kForecast] = &p.forecast_stage();
    stages[Task::kMapping] = &p.mapping_stage();
    const perception::PerceptionOutputs out = p.outputs();
    std::string why;
    auto pra = planning::make_path_risk_associator(params.pra_selection, params.pra, why, m.pra_fallback);
    if (!pra) {
      if (error) *error = why;
      return {rt::StatusCode::kInvalidArgument, "learned PRA"};
    }
    if (!m.pra_fallback.empty()) spdlog::warn("{}: {}; running the analytic PRA", m.log_source, m.pra_fallback);
    // A command that checked the weights before its episodes fell back already.
    if (m.pra_fallback.empty()) m.pra_fallback = params.pra_selection.fallback_reason;
    const bool learned = dynamic_cast<const planning::LearnedPra*>(pra.get()) != nullptr;
    m.pra_kind = learned ? "learned" : "analytic";
    m.pra_stage = std::make_unique<planning::PraStage>(
        out.scan, out.paths, out.sogm_of, /* -> */ m.risk, std::move(pra), params.pra,
        // the thresholds of the PRA that runs (a fallback's are analytic)
        learned ? params.learned_risk_compiler : params.risk_compiler);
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
      if (options.replay != nullptr) {  // the recording's own exchanges
        // No world to render the Brain's views from: they are matched by the text alone.
        m.backend = planning::make_replay_backend(options.replay->planner_lines,
                                                  options.replay->path + " planner exchange", why, false);
      } else if (params.backend == "openai") {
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
      if (m.recorder) {
        RunRecorder* recorder = m.recorder.get();
        m.backend = planning::make_recording_backend(
            std::move(m.backend), [recorder](std::string line) { recorder->planner_exchange(std::move(line)); });
      }
      planning::LlmBrainOptions brain_options = params.llm_brain;
      brain_options.subgoal_reached_m = params.brain.subgoal_reached_m;
      brain = std::make_unique<planning::LlmBrainPolicy>(*m.backend, brain_options, m.views.get());
      for (size_t k = 0; k < cerebellum_workers; ++k)
        cerebellum.push_back(std::make_unique<planning::LlmCerebellumPolicy>(*m.backend));
    }
    m.workers.set_poll_trace(poll_trace);
    m.workers.start(timing, m.mission, std::move(brain), std::move(cerebellum));
    planning::ControllerParams controller = params.controller;
    controller.use_cerebellum = agent.cerebellum;
    controller.risk_available = agent.pra;
    m.controller = std::make_unique<planning::HierarchicalController>(m.workers, controller, m.limits);
    m.controller->reset(m.mission);
    m.controller->set_log(&m.log_ring);
    m.agent_stage = std::make_unique<HierarchicalStage>(m.readings, m.perception->outputs(), m.risk, *m.controller,
                                                        static_cast<double>(params.sim.period_ns) * 1e-9,
                                                        params.failsafe, /* -> */ m.proposal);
  } else if (agent.sampling) {
    m.sampling = std::make_unique<planning::SamplingPlanner>(
        agent.anticipatory ? planning::PeopleCost::kAnticipatory : planning::PeopleCost::kReactive, params.sampling,
        m.limits);
    m.agent_stage = std::make_unique<SamplingStage>(m.readings, m.mission, m.perception->outputs(), *m.sampling,
                                                    params.guidance, params.brain, /* -> */ m.proposal);
  } else {
    m.route_follower = planning::RouteFollower(params.route_follower);
    m.route_follower.reset(m.mission);
    m.agent_stage = std::make_unique<RouteFollowerStage>(m.readings, m.route_follower, /* -> */ m.proposal);
  }
  stages[Task::kAgent] = m.agent_stage.get();
  SupervisorSources sources;
  sources.odometry = &m.readings.odometry;
  sources.base_status = &m.readings.base_status;
  if (agent.perception) sources.scan = &m.perception->outputs().scan;
  if (agent.hierarchical) sources.planners = &m.workers;
  if (m.perception) sources.mapping = &m.perception->mapping_worker();
  if (const OperatorLink* link = options.operator_link) {
    m.operator_stage = std::make_unique<OperatorStage>(*link->inbox, agent.hierarchical ? &m.workers : nullptr,
                                                       /* -> */ m.operator_state);
    stages[Task::kOperator] = m.operator_stage.get();
    sources.operator_state = &m.operator_state;
    m.operator_state.hold = link->hold_until_start;
  }
  m.supervisor_stage =
      std::make_unique<SupervisorStage>(m.clock, params.failsafe, m.limits, params.sim.period_ns,
                                        params.tick_deadline_ns, sources, m.proposal, /* -> */ *m.base);
  for (const sim::FaultInjection& f : options.faults) m.supervisor_stage->watch_fault(f);
  stages[Task::kSupervisor] = m.supervisor_stage.get();
  if (m.recorder || m.replay_hal) {
    TickOutputSources outputs;
    outputs.perception = m.perception.get();
    if (m.pra_stage) outputs.risk = &m.risk;
    outputs.controller = m.controller.get();
    outputs.supervisor = m.supervisor_stage.get();
    outputs.odometry = &m.readings.odometry;
    outputs.executive = &m.executive;
    if (!m.replay_hal) outputs.world = &m.world;
    m.record_stage = std::make_unique<RecordStage>(outputs, m.recorder.get(), m.replay_hal.get(), m.replay_timing.get(),
                                                   options.replay);
    stages[Task::kRecord] = m.record_stage.get();
  }
  if (const OperatorLink* link = options.operator_link) {
    TelemetrySources telemetry;
    telemetry.executive = &m.executive;
    telemetry.supervisor = m.supervisor_stage.get();
    telemetry.odometry = &m.readings.odometry;
    telemetry.base_status = &m.readings.base_status;
    telemetry.controller = m.controller.get();
    if (m.controller) telemetry.planners = &m.workers;
    telemetry.operator_state = &m.operator_state;
    m.telemetry_stage = std::make_unique<TelemetryStage>(telemetry, link->telemetry_period_ns,
                                                         /* -> */ *link->telemetry, *link->decisions);
    stages[Task::kTelemetry] = m.telemetry_stage.get();
  }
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
  if (!m.supervisor_stage) return {rt::StatusCode::kInvalidArgument, "start() before a successful setup()"};
  m.wall_start_ns = rt::monotonic_now_ns();
  m.log_drain.start(m.log_ring, m.log_source);  // before the RT setup: the drain stays SCHED_OTHER
  if (rt::Status s = m.base->enable(); !s) return s;
  m.started = true;
  return m.executive.activate(m.options.rt_setup, &m.rt_report);
}

void SimEpisode::Impl::apply_loop_fault(const sim::FaultInjection& fault) noexcept {
  switch (fault.kind) {
    case sim::FaultKind::kWorkerThrow:
      if (controller) {
        workers.inject_throw();
      } else if (perception) {
        perception->mapping_worker().inject_throw();
      }
      break;
    case sim::FaultKind::kLlmHang: workers.inject_hang(); break;
    case sim::FaultKind::kStageOverrun: {
      // 1.5 budgets on every tick (1 ms for an agent without a budget: the tick deadline's case).
      const int64_t budget = options.params.stage_budget_ns[static_cast<size_t>(Task::kAgent)];
      agent_stage->inject_overrun(clock, budget > 0 ? budget + budget / 2 + 1 : 1'000'000);
      break;
    }
    default: break;  // the simulated HAL's own
  }
}

bool SimEpisode::step() {
  Impl& m = *impl_;
  if (m.done() || (m.replay_hal && m.replay_hal->diverged())) return false;
  if (m.options.interrupt != nullptr && m.options.interrupt->load() != 0) return false;
  // A replay that left its recording has nothing left to show: every later answer would
  // be a mismatch. Judged on the answers the loop has seen (their visibility is modelled
  // in lockstep), so the run ends at the same tick every time.
  if (m.controller && m.controller->stats().replay_mismatches > 0) return false;
  if (m.options.end_after_safe_stop_ns >= 0 && m.supervisor_stage) {
    const int64_t now = m.executive.next_release_ns();
    const bool safe_stop = m.supervisor_stage->supervisor().state() == FailsafeState::kSafeStop;
    m.safe_stop_since_ns = safe_stop ? (m.safe_stop_since_ns < 0 ? now : m.safe_stop_since_ns) : -1;
    if (safe_stop && now - m.safe_stop_since_ns >= m.options.end_after_safe_stop_ns) {
      m.ended_by_safe_stop = true;
      return false;
    }
  }
  // Loop faults start before the first tick released at or after their time.
  while (m.next_loop_fault < m.loop_faults.size() &&
         m.loop_faults[m.next_loop_fault].at_ns <= m.executive.next_release_ns()) {
    m.apply_loop_fault(m.loop_faults[m.next_loop_fault++]);
  }
  return m.executive.step();
}

EpisodeOutcome SimEpisode::finish() {
  Impl& m = *impl_;
  EpisodeOutcome out;
  // Every way out of the loop: zero, disable, then the threads (their stop is bounded).
  m.stop_base();
  out.interrupted = m.options.interrupt != nullptr && m.options.interrupt->load() != 0 && !m.done();
  out.final_command = m.final_command;
  out.base_disabled = m.base_disabled;
  out.ended_by_safe_stop = m.ended_by_safe_stop;
  out.real_time = m.options.paced_real_time;
  if (rt::Status s = m.executive.deactivate(); !s) spdlog::warn("{}: finish(): {}", m.log_source, s.message());
  out.wall_s = rt::ns_to_s(rt::monotonic_now_ns() - m.wall_start_ns);
  out.ticks = m.executive.ticks_run();
  out.deadline_misses = m.executive.total_misses();
  out.stage_overruns = m.executive.total_overruns();
  for (size_t i = 0; i < m.executive.stage_count(); ++i) {
    const rt::StageStats& stats = m.executive.stage_stats(i);
    out.stages.push_back(
        {m.executive.stage_spec(i).name, stats.runs, stats.misses, stats.overruns, stats.time_hist.max_ns()});
  }
  out.tick_worst_ns = m.executive.tick_compute().max_ns();
  out.cycle_slips = m.executive.cycle_slips();
  if (!m.replay_hal) {
    out.metrics = m.world.metrics();
  } else {
    out.replay_ticks = m.record_stage->matched();
    out.replay_divergence = m.replay_hal->divergence();
    if (out.replay_divergence.empty() && !m.replay_hal->finished() && !out.interrupted &&
        m.controller_divergence().empty()) {
      out.replay_divergence = "the replay ended after " + std::to_string(out.replay_ticks) + " of " +
                              std::to_string(m.options.replay->ticks.size()) + " recorded ticks";
    }
  }
  out.rt_setup = m.rt_report;
  m.workers.stop();
  m.log_drain.stop();
  if (m.controller) out.planner = m.controller->stats();
  if (m.supervisor_stage) {  // (null when the set-up failed)
    out.failsafe = m.supervisor_stage->supervisor().stats();
    for (size_t i = 0; i < m.supervisor_stage->fault_count(); ++i) out.faults.push_back(m.supervisor_stage->fault(i));
  }
  if (!m.workers.healthy()) spdlog::error("{}: {}", m.log_source, m.workers.fault());
  out.pra_fallback = m.pra_fallback;
  out.pra = m.pra_kind;
  if (m.pra_stage) {
    if (const auto* learned = dynamic_cast<const planning::LearnedPra*>(&m.pra_stage->pra())) {
      out.pra_non_finite_outputs = learned->non_finite_outputs();
    }
  }
  if (m.controller && m.controller->stats().replay_mismatches > 0) {
    out.planner_divergence = m.workers.divergence();
    spdlog::error("{}: the run left the planner recording at {:.2f} s and was ended: {}", m.log_source,
                  out.metrics.time_s, out.planner_divergence);
  }
  if (m.perception && !m.perception->mapping_worker().healthy()) {
    spdlog::error("{}: {}", m.log_source, m.perception->mapping_worker().fault());
  }
  if (out.failsafe.transitions > 0) {
    const FailsafeTransition& first = out.failsafe.log[0];
    spdlog::warn("{}: failsafe: {} transitions, the first at {:.2f} s: {} -> {} ({})", m.log_source,
                 out.failsafe.transitions, rt::ns_to_s(first.t_ns), failsafe_state_name(first.from),
                 failsafe_state_name(first.to), failsafe_reason_name(first.reason));
  }
  out.brain_requests = m.workers.brain_requests();
  out.brain_prompts = m.workers.brain_prompts();
  out.cerebellum_requests = m.workers.cerebellum_requests();
  log_requests(m.log_source, "Brain", out.brain_requests);
  log_requests(m.log_source, "Cerebellum", out.cerebellum_requests);
  for (const HalErrors* e : {m.sense_stage ? &m.sense_stage->hal_errors() : nullptr,
                             m.supervisor_stage ? &m.supervisor_stage->hal_errors() : nullptr}) {
    if (e == nullptr || e->count == 0) continue;
    out.hal_errors += e->count;
    spdlog::warn("{}: {} {} calls failed; the first: {}", m.log_source, e->count, e->first_call, e->first_message);
  }
  if (m.perception) {
    out.map_saved = m.perception->stop(m.options.save_map_path);
    out.perception = m.perception->counters();
  }
  if (m.recorder) {
    const sim::EpisodeMetrics& metrics = out.metrics;
    char end[512];
    std::snprintf(end, sizeof end,
                  "ticks: %llu\ntime_s: %.17g\nsuccess: %s\nstopped: %s\ncollisions: %d\ncollisions_human: %d\n"
                  "NE_m: %.17g\nticks_lost: %llu\ninterrupted: %s\n",
                  static_cast<unsigned long long>(out.ticks), metrics.time_s, metrics.success ? "true" : "false",
                  metrics.stopped ? "true" : "false", metrics.collisions, metrics.collisions_human, metrics.NE_m,
                  static_cast<unsigned long long>(m.recorder->ticks_lost()), out.interrupted ? "true" : "false");
    out.record_ticks_lost = m.recorder->ticks_lost();
    if (!m.recorder->close(end, out.record_error))
      spdlog::error("{}: --record-run: {}", m.log_source, out.record_error);
    out.record_bytes = m.recorder->bytes_written();
    out.record_view_ticks_lost = m.recorder->view_ticks_lost();
    out.record_view_items_lost = m.recorder->view_items_lost();
    out.record_writer_cpu_s = rt::ns_to_s(m.recorder->writer_cpu_ns());
  }
  return out;
}

EpisodeOutcome SimEpisode::run() {
  if (rt::Status s = start(); !s) {
    spdlog::error("{}: the loop did not start: {}", impl_->log_source, s.message());
    return finish();  // nothing to drive: the base refused to enable
  }
  while (step()) {
  }
  return finish();
}

}  // namespace ahead::firmware
