// The timing workload shared by the callgrind gates (timing_probe.cpp) and the
// micro-benchmarks (stage_microbench.cpp): what the loop reads from the simulated HAL is
// recorded once, in closed loop, then the RT stages replay it tick by tick, wired as
// firmware_like/sim_episode.cpp and perception/pipeline.hpp wire them (the AHead agent
// with offline planners in lockstep). Each stage is one call, run_stage(), so the gate
// and the benchmark measure the same thing.
//
// Stages (a "tick" of a stage is one run of it):
//   perception  the scan, waypoints (and local paths) and tracking stages (camera rate)
//   forecast    the forecast stage: SOGM from the tracks and the static map (camera rate)
//   pra         the PRA stage: analytic PRA + risk compiler, S_k and R_k (camera rate)
//   controller  HierarchicalController::step: selector, safety reflex, motion executor (loop rate)
//   supervisor  FailsafeSupervisor::step fed as firmware_like/supervisor_stage.hpp feeds it (loop rate)
// Camera-rate stages run on every firmware::kPerceptionDivisor-th loop tick (10 Hz).
//
// The static map comes from the mapping thread during the recording only (lockstep, so its
// grids are the same on every run); the replay reads the recorded grids, so the only other
// threads are the planner workers, whose answers become visible at modelled times.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "firmware_like/failsafe.hpp"
#include "firmware_like/parameters.hpp"
#include "hal/camera.hpp"
#include "hal/mission.hpp"
#include "hal/types.hpp"
#include "perception/handoff.hpp"
#include "perception/stages.hpp"
#include "planning/hierarchical_controller.hpp"
#include "planning/planner_workers.hpp"
#include "planning/pra_stage.hpp"
#include "rt/executive.hpp"

namespace ahead::timing {

enum class Stage : uint8_t { kPerception, kForecast, kPra, kController, kSupervisor, kCount };
inline constexpr size_t kStageCount = static_cast<size_t>(Stage::kCount);
// In the loop's order.
inline constexpr std::array<Stage, kStageCount> kStages = {Stage::kPerception, Stage::kForecast, Stage::kPra,
                                                           Stage::kController, Stage::kSupervisor};

const char* stage_name(Stage stage);
bool stage_from_name(std::string_view name, Stage& out);  // false: not a stage
bool runs_at_camera_rate(Stage stage);
// Loop ticks (50 ms) per tick of the stage.
uint32_t loop_ticks_per_stage_tick(Stage stage);

// What the loop read from the HAL in one tick, as recorded.
struct RecordedTick {
  int64_t release_ns = 0;  // the tick's release (= the world's time after its step)
  hal::OdometrySample odometry;
  hal::BaseStatus base_status;
  int32_t frame = -1;       // Recording::frames index of the newest frame read so far (-1: none yet)
  int32_t static_map = -1;  // Recording::static_maps index of the newest grid (-1: none yet)
};

struct Recording {
  std::string scenario;
  uint64_t seed = 1;
  firmware::Parameters params;  // defaults, resolved (firmware::resolve_shared)
  hal::CameraSpec camera;
  hal::BaseLimits limits;
  hal::Mission mission;
  std::vector<hal::PanoramaFrame> frames;  // deep copies, one per camera frame
  std::vector<std::unique_ptr<perception::StaticGrid>> static_maps;
  std::vector<RecordedTick> ticks;
};

struct RecordOptions {
  std::string scenario = "corridor_oncoming";  // people moving near the robot
  uint64_t seed = 1;
  size_t loop_ticks = 200;
};

// Drives the simulator for options.loop_ticks in closed loop (the stages below drive the
// robot) and records what the loop read. false with error set when the scenario is
// unknown or the episode ends before that many ticks.
bool record(const RecordOptions& options, Recording& out, std::string& error);

// The stages and the hand-offs between them, wired as perception/pipeline.hpp and
// firmware_like/sim_episode.cpp wire them, for one run over a recording. The perception
// and PRA stages are the loop's own shells (perception/stages.hpp, planning/pra_stage.hpp:
// run() then commit(), as the executive calls them within budget), so their copies and
// buffer swaps are measured too; the controller and the supervisor are their cores, fed
// as sim_episode.cpp's agent stage and supervisor_stage.hpp feed them. ~2 MiB: allocate
// it on the heap.
class StagePipeline {
 public:
  // Set-up (allocates, starts the planner workers in lockstep).
  StagePipeline(const firmware::Parameters& params, const hal::CameraSpec& camera, const hal::BaseLimits& limits,
                const hal::Mission& mission);
  ~StagePipeline();
  StagePipeline(const StagePipeline&) = delete;
  StagePipeline& operator=(const StagePipeline&) = delete;

  // Sense: this tick's readings. newest_frame: the newest panorama read so far (null:
  // none; perception takes it when it has not processed it yet); static_map: the newest
  // grid of the mapping thread (null: no map yet; copied in when it changes, as the
  // mapping stage's hand-off would have it). Tick indices count from 0 (the first release).
  void begin_tick(int64_t release_ns, const hal::OdometrySample& odometry, const hal::BaseStatus& base_status,
                  const hal::PanoramaFrame* newest_frame, const perception::StaticGrid* static_map) noexcept;
  bool runs_this_tick(Stage stage) const noexcept;
  // The measured call: one tick of the stage on this tick's inputs and its predecessors' outputs.
  void run_stage(Stage stage) noexcept;
  // Every stage that runs this tick, in order; around(call) runs the measured one
  // (call() runs it), the others run as they are. measured = Stage::kCount: none.
  template <typename Around>
  void run_stages(Stage measured, Around&& around) noexcept {
    for (Stage s : kStages) {
      if (!runs_this_tick(s)) continue;
      if (s == measured) {
        around([this, s] { run_stage(s); });
      } else {
        run_stage(s);
      }
    }
  }
  void run_stages() noexcept {
    run_stages(Stage::kCount, [](auto&&) {});
  }
  // Outside a measured call: lets the planner threads run, so that an answer due at a
  // later tick is ready and the loop does not wait for it inside the measured call (a
  // wait's instruction count depends on the scheduling).
  void yield_to_workers() const noexcept;

  uint64_t ticks() const { return ticks_; }  // begun so far
  const perception::ScanOutput& scan() const { return scan_; }
  const perception::TrackSet& tracks() const { return tracks_; }
  const perception::PathSet& paths() const { return paths_; }
  const planning::RiskSet& risk() const { return risk_.newest(); }
  const planning::HierarchicalController& controller() const { return *controller_; }
  const firmware::FailsafeSupervisor& supervisor() const { return supervisor_; }
  const hal::VelocityCommand& command() const { return command_; }  // the supervisor's, for the base

 private:
  void run_controller() noexcept;
  void run_supervisor() noexcept;
  static void run_and_commit(rt::Stage& stage, const rt::TickInfo& tick) noexcept {
    stage.run(tick);
    stage.commit();
  }

  firmware::Parameters params_;
  uint64_t ticks_ = 0;
  bool perception_tick_ = false;
  rt::TickInfo tick_;
  hal::OdometrySample odometry_;
  hal::BaseStatus base_status_;
  uint64_t last_frame_sequence_ = 0;
  const perception::StaticGrid* static_map_source_ = nullptr;
  // The hand-offs, each with its writer (perception/pipeline.hpp).
  perception::FrameInput input_;            // perception_input (begin_tick)
  perception::ScanOutput scan_;             // scan
  perception::PathSet paths_;               // waypoints
  perception::FreeSpaceOutput free_space_;  // waypoints
  perception::DetectionList detections_;    // tracking
  perception::TrackSet tracks_;             // tracking
  perception::SogmOutput sogm_;             // forecast
  perception::StaticMapOutput static_map_;  // mapping (begin_tick, from the recording)
  planning::RiskOutput risk_;               // pra
  hal::VelocityCommand proposal_;           // controller
  hal::VelocityCommand command_;            // supervisor
  // The stages, wired: what each reads -> what it writes.
  perception::ScanStage scan_stage_{input_, /* -> */ scan_};
  perception::WaypointStage waypoint_stage_{input_, scan_, /* -> */ paths_, free_space_};
  perception::TrackingStage tracking_stage_{input_, scan_, static_map_, /* -> */ detections_, tracks_};
  perception::ForecastStage forecast_stage_{input_, scan_, static_map_, tracks_, /* -> */ sogm_};
  std::unique_ptr<planning::PraStage> pra_stage_;
  planning::PlannerWorkers workers_;
  std::unique_ptr<planning::HierarchicalController> controller_;
  firmware::FailsafeSupervisor supervisor_;
};

// A pipeline over a recording: tick i gets the recorded readings of tick i.
class StageReplay {
 public:
  explicit StageReplay(const Recording& recording);
  // The next recorded tick through every stage (as StagePipeline::run_stages); false at
  // the end of the recording (nothing run).
  template <typename Around>
  bool run_tick(Stage measured, Around&& around) noexcept {
    if (!begin_tick()) return false;
    pipeline_->run_stages(measured, around);
    pipeline_->yield_to_workers();
    return true;
  }
  bool run_tick() noexcept {
    return run_tick(Stage::kCount, [](auto&&) {});
  }
  // The stage runs in the next tick.
  bool runs_next_tick(Stage stage) const noexcept;
  size_t ticks_left() const { return recording_.ticks.size() - next_; }
  const StagePipeline& pipeline() const { return *pipeline_; }

 private:
  bool begin_tick() noexcept;
  const Recording& recording_;
  std::unique_ptr<StagePipeline> pipeline_;
  size_t next_ = 0;
};

}  // namespace ahead::timing
