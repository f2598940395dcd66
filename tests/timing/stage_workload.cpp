#include "tests/timing/stage_workload.hpp"

#include <thread>
#include <utility>

#include "firmware_like/task_table.hpp"
#include "perception/mapping_worker.hpp"
#include "sim_hal/scenarios.hpp"
#include "sim_hal/sim_world.hpp"

namespace ahead::timing {

namespace {
constexpr std::array<const char*, kStageCount> kStageNames = {"perception", "forecast", "pra", "controller",
                                                              "supervisor"};

bool camera_rate_tick(uint64_t tick) { return tick % firmware::kPerceptionDivisor == firmware::kPerceptionPhase; }

hal::PanoramaFrame deep_copy(const hal::PanoramaFrame& frame) {
  hal::PanoramaFrame copy = frame;  // cv::Mat copies share their pixels: clone them
  for (int v = 0; v < frame.spec.views; ++v) {
    copy.depth_m[static_cast<size_t>(v)] = frame.depth_m[static_cast<size_t>(v)].clone();
    copy.rgb[static_cast<size_t>(v)] = frame.rgb[static_cast<size_t>(v)].clone();
  }
  return copy;
}
}  // namespace

const char* stage_name(Stage stage) { return kStageNames[static_cast<size_t>(stage)]; }

bool stage_from_name(std::string_view name, Stage& out) {
  for (Stage s : kStages) {
    if (name == stage_name(s)) {
      out = s;
      return true;
    }
  }
  return false;
}

bool runs_at_camera_rate(Stage stage) {
  return stage == Stage::kPerception || stage == Stage::kForecast || stage == Stage::kPra;
}

uint32_t loop_ticks_per_stage_tick(Stage stage) {
  return runs_at_camera_rate(stage) ? firmware::kPerceptionDivisor : 1;
}

// --- StagePipeline ----------------------------------------------------------------

StagePipeline::StagePipeline(const firmware::Parameters& params, const hal::CameraSpec& camera,
                             const hal::BaseLimits& limits, const hal::Mission& mission)
    : params_(params) {
  const perception::PerceptionParams& p = params.perception;  // perception/pipeline.cpp's configure()
  scan_stage_.configure(camera, p.scan, p.stale_after_ns);
  waypoint_stage_.configure(p.waypoints, p.paths, limits);
  tracking_stage_.configure(p.detector, p.tracker);
  forecast_stage_.configure(p.forecast);
  pra_stage_ = std::make_unique<planning::PraStage>(scan_, paths_, sogm_, /* -> */ risk_,
                                                    std::make_unique<planning::AnalyticPra>(params.pra), params.pra,
                                                    params.risk_compiler);
  // The AHead agent (sim_episode.cpp): the offline Brain and one Cerebellum per path,
  // their answers visible at the modelled latencies (lockstep).
  planning::PlannerTiming timing = params.planner_timing;
  timing.mode = rt::TimingMode::kLockstep;
  timing.serial = false;
  std::vector<std::unique_ptr<planning::CerebellumPolicy>> cerebellum;
  for (size_t k = 0; k < kMaxPaths; ++k) {
    cerebellum.push_back(std::make_unique<planning::OfflineCerebellumPolicy>(params.cerebellum));
  }
  workers_.start(timing, mission, std::make_unique<planning::OfflineBrainPolicy>(params.brain), std::move(cerebellum));
  controller_ = std::make_unique<planning::HierarchicalController>(workers_, params.controller, limits);
  controller_->reset(mission);
  supervisor_.configure(params.failsafe, limits);
}

StagePipeline::~StagePipeline() { workers_.stop(); }

void StagePipeline::begin_tick(int64_t release_ns, const hal::OdometrySample& odometry,
                               const hal::BaseStatus& base_status, const hal::PanoramaFrame* newest_frame,
                               const perception::StaticGrid* static_map) noexcept {
  tick_ = rt::TickInfo{ticks_, release_ns, release_ns};
  perception_tick_ = camera_rate_tick(ticks_++);
  odometry_ = odometry;
  base_status_ = base_status;
  // The perception_input stage (sim_episode.cpp): the newest frame perception has not processed yet.
  if (perception_tick_) {
    const bool fresh = newest_frame != nullptr && newest_frame->sequence > last_frame_sequence_;
    if (fresh) last_frame_sequence_ = newest_frame->sequence;
    input_ = {fresh ? newest_frame : nullptr, odometry, release_ns};
  }
  if (static_map != nullptr && static_map != static_map_source_) {
    static_map_.back() = *static_map;
    static_map_.publish();
    static_map_source_ = static_map;
  }
}

bool StagePipeline::runs_this_tick(Stage stage) const noexcept {
  return !runs_at_camera_rate(stage) || perception_tick_;
}

void StagePipeline::run_stage(Stage stage) noexcept {
  switch (stage) {
    case Stage::kPerception:
      run_and_commit(scan_stage_, tick_);
      run_and_commit(waypoint_stage_, tick_);
      run_and_commit(tracking_stage_, tick_);
      break;
    case Stage::kForecast: run_and_commit(forecast_stage_, tick_); break;
    case Stage::kPra: run_and_commit(*pra_stage_, tick_); break;
    case Stage::kController: run_controller(); break;
    case Stage::kSupervisor: run_supervisor(); break;
    case Stage::kCount: break;
  }
}

// sim_episode.cpp's HierarchicalStage: the reflex fails closed on stale odometry or scan.
void StagePipeline::run_controller() noexcept {
  const firmware::FailsafeParams& freshness = params_.failsafe;
  const int64_t now = tick_.release_ns;
  const bool fresh = now - odometry_.stamp_ns <= freshness.max_odometry_age_ns &&
                     now - scan_.stamp_ns <= freshness.max_scan_age_ns && scan_.usable;
  const perception::PerceptionOutputs outputs{scan_, paths_, free_space_, detections_, tracks_, sogm_};
  const double dt_s = static_cast<double>(params_.sim.period_ns) * 1e-9;
  proposal_ = controller_->step(now, dt_s, odometry_, outputs, &risk_.newest(), fresh);
}

// supervisor_stage.hpp's run(): on the simulated clock every proposal is on time.
void StagePipeline::run_supervisor() noexcept {
  firmware::FailsafeInputs in;
  in.now_ns = tick_.release_ns;
  in.period_s = static_cast<double>(params_.sim.period_ns) * 1e-9;
  in.proposal = proposal_;
  in.proposal_on_time = true;
  in.odometry_stamp_ns = odometry_.stamp_ns;
  in.check_scan = true;
  in.scan_stamp_ns = scan_.stamp_ns;
  in.workers_healthy = workers_.healthy();
  in.planner_request_age_ns = workers_.oldest_request_age_ns(in.now_ns);
  in.base = base_status_;
  command_ = supervisor_.step(in);
}

void StagePipeline::yield_to_workers() const noexcept {
  if (workers_.oldest_request_age_ns(tick_.release_ns) > 0) std::this_thread::yield();
}

// --- recording ----------------------------------------------------------------------

bool record(const RecordOptions& options, Recording& out, std::string& error) {
  sim::Episode episode;
  if (!sim::make_builtin_scenario(options.scenario, episode, error)) return false;
  out = Recording{};
  out.scenario = options.scenario;
  out.seed = options.seed;
  firmware::resolve_shared(out.params);
  const firmware::Parameters& params = out.params;
  sim::SimWorld world;
  if (rt::Status s = world.configure(params.sim, episode, options.seed); !s) {
    error = std::string("simulator: ") + s.message();
    return false;
  }
  if (rt::Status s = world.enable(); !s) {
    error = std::string("simulated base: ") + s.message();
    return false;
  }
  out.camera = world.camera_spec();
  out.limits = world.limits();
  out.mission = world.mission();
  out.ticks.reserve(options.loop_ticks);
  out.frames.reserve(options.loop_ticks / 2 + 2);

  auto pipeline = std::make_unique<StagePipeline>(params, out.camera, out.limits, out.mission);
  // The mapping thread, in lockstep: its grids are the same on every run.
  perception::MappingParams mapping = params.perception.mapping;
  mapping.camera_height_m = out.camera.camera_height_m;
  perception::MappingWorker mapper;
  mapper.start(mapping, rt::TimingMode::kLockstep);
  auto grid = std::make_unique<perception::StaticGrid>();
  hal::PanoramaFrame frame;
  frame.allocate(out.camera);
  for (size_t tick = 0; tick < options.loop_ticks; ++tick) {
    world.step();
    if (world.done()) {
      error = "the episode ended after " + std::to_string(tick) + " ticks (recording " +
              std::to_string(options.loop_ticks) + ")";
      mapper.stop();
      return false;
    }
    RecordedTick t;
    t.release_ns = world.time_ns();
    (void)world.read_odometry(t.odometry);  // the simulated base always answers
    (void)world.read_status(t.base_status);
    if (world.read_panorama(frame)) out.frames.push_back(deep_copy(frame));
    t.frame = static_cast<int32_t>(out.frames.size()) - 1;
    t.static_map = static_cast<int32_t>(out.static_maps.size()) - 1;
    out.ticks.push_back(t);
    const hal::PanoramaFrame* newest = t.frame >= 0 ? &out.frames[static_cast<size_t>(t.frame)] : nullptr;
    const perception::StaticGrid* map = t.static_map >= 0 ? out.static_maps.back().get() : nullptr;
    pipeline->begin_tick(t.release_ns, t.odometry, t.base_status, newest, map);
    pipeline->run_stages();
    // The mapping stage's hand-off (perception/stages.cpp), in the loop's order: after the
    // forecast, so the next perception tick reads the new grid.
    if (pipeline->runs_this_tick(Stage::kPerception)) {
      if (mapper.poll(t.release_ns, *grid)) {
        out.static_maps.push_back(std::move(grid));
        grid = std::make_unique<perception::StaticGrid>();
      }
      if (pipeline->scan().fresh) mapper.maybe_submit(pipeline->scan().depth(), t.release_ns);
    }
    (void)world.send_velocity(pipeline->command());
  }
  mapper.stop();
  return true;
}

// --- StageReplay --------------------------------------------------------------------

StageReplay::StageReplay(const Recording& recording)
    : recording_(recording),
      pipeline_(
          std::make_unique<StagePipeline>(recording.params, recording.camera, recording.limits, recording.mission)) {}

bool StageReplay::runs_next_tick(Stage stage) const noexcept {
  return !runs_at_camera_rate(stage) || camera_rate_tick(next_);
}

bool StageReplay::begin_tick() noexcept {
  if (next_ >= recording_.ticks.size()) return false;
  const RecordedTick& t = recording_.ticks[next_++];
  const hal::PanoramaFrame* frame = t.frame >= 0 ? &recording_.frames[static_cast<size_t>(t.frame)] : nullptr;
  const perception::StaticGrid* map =
      t.static_map >= 0 ? recording_.static_maps[static_cast<size_t>(t.static_map)].get() : nullptr;
  pipeline_->begin_tick(t.release_ns, t.odometry, t.base_status, frame, map);
  return true;
}

}  // namespace ahead::timing
