// Composition root for one simulated episode: wires the simulated HAL (SimWorld) to the
// periodic executive on a simulated clock (lockstep) or, paced, on the monotonic clock
// (EpisodeOptions::paced_real_time), perception and an agent; with EpisodeOptions::base,
// a real base (CAN) drives the world's robot (hardware in the loop). Per tick:
// sim step -> sense (odometry, base status, newest panorama) -> perception (at the camera
// rate: scan, waypoints and paths, tracking, forecast, mapping hand-off) -> agent ->
// failsafe supervisor -> base. Every exit (the end, an interrupt, an exception through
// the destructor) sends zero and disables the base.
#pragma once

#include <atomic>
#include <memory>
#include <string>
#include <vector>

#include "firmware_like/failsafe.hpp"
#include "firmware_like/parameters.hpp"
#include "firmware_like/run_record.hpp"
#include "firmware_like/supervisor_stage.hpp"
#include "firmware_like/telemetry.hpp"
#include "perception/pipeline.hpp"
#include "planning/hierarchical_controller.hpp"
#include "planning/llm/llm_backend.hpp"
#include "planning/planner_workers.hpp"
#include "planning/risk_schema.hpp"
#include "rt/executive.hpp"
#include "rt/rt_setup.hpp"
#include "rt/status.hpp"
#include "rt/worker_channel.hpp"
#include "sim_hal/episode.hpp"
#include "sim_hal/sim_world.hpp"

namespace ahead::firmware {

// The agents `ahead episode --agent` accepts (later issues add the human-aware ones).
const std::vector<std::string>& episode_agent_names();

// What an agent name means: which parts of the pipeline run and how.
struct AgentSpec {
  std::string name;
  bool perception = false;
  bool hierarchical = false;  // Brain + Cerebellum + selector (the AHead family)
  bool pra = true;            // S_k / R_k reach the planners
  bool cerebellum = true;     // scripts; else the Brain's path runs on the path follower
  bool serial = false;        // Cerebellum scripts one after another
  bool sampling = false;      // a baseline: velocity sampling along the route guidance
  bool anticipatory = false;  // ... with the SOGM as its people cost (else people now)
};
// false when the name is not an agent.
bool agent_spec(const std::string& name, AgentSpec& out);

// Telemetry out and operator commands in (a DDS bridge on the other side of the rings:
// firmware_like/dds/dds_bridge.hpp). Null rings are not allowed; the caller keeps them
// alive for the episode.
struct OperatorLink {
  TelemetryRing* telemetry = nullptr;
  DecisionRing* decisions = nullptr;
  OperatorInbox* inbox = nullptr;
  int64_t telemetry_period_ns = 100'000'000;
  bool hold_until_start = false;  // the robot stands until a start command
};

struct EpisodeOptions {
  std::string agent = "route-follower";
  uint64_t seed = 1;
  // Every tunable (defaults, or loaded with firmware::load_parameters). The set-up resolves
  // the shared values (robot and person radius, limits) itself, so a test may set them here.
  Parameters params;
  bool perception = false;    // run perception even if the agent does not need it
  std::string save_map_path;  // write the octree here at the end (.bt)
  // Lockstep (default) makes the mapping thread's results deterministic; real-time
  // timing lets the loop run ahead of it (benches that measure the loop's own time).
  rt::TimingMode worker_timing = rt::TimingMode::kLockstep;
  // Paced real time: the loop sleeps to absolute deadlines on CLOCK_MONOTONIC instead of
  // jumping the simulated clock, and the workers (planners, mapping) run with real-time
  // timing (implies worker_timing = kRealTime), so simulated time == wall time and a real
  // LLM's latency costs its real time. Not deterministic. Off: lockstep, as fast as the
  // host allows, bit-identical for a seed.
  bool paced_real_time = false;
  const rt::RtSetupRequest* rt_setup = nullptr;  // RT setup of the loop thread at start()
  std::string record_path;                  // openai backend: also record every exchange to this JSONL (replayable)
  std::vector<sim::FaultInjection> faults;  // --inject (sim_hal/faults.hpp)
  // Set (e.g. by a signal handler) to end the episode at the next tick; null: none.
  const std::atomic<int>* interrupt = nullptr;
  // Hardware in the loop (`ahead robot`): this base (CAN) instead of the simulated plant.
  // The world still provides the camera and the people; its robot follows the base's
  // odometry. Needs paced_real_time. Null: the simulated base.
  hal::Base* base = nullptr;
  // End the run once SAFE_STOP has held this long (nothing clears it in an unattended
  // run); -1: run on to the episode's end.
  int64_t end_after_safe_stop_ns = -1;
  // Record the run (firmware_like/run_record.hpp): every HAL call, the planner's LLM
  // exchanges and each tick's outputs. Empty: no recording.
  std::string record_run_path;
  // Replay (replay_run() sets this up): the recording's HAL answers the controller instead
  // of the simulator; every tick's outputs are checked against it. The world is unused.
  const RunRecording* replay = nullptr;
  hal::Mission replay_mission;  // ... and the recording's mission
  bool replay_timing = false;   // ... a real-time recording: its clock reads and worker polls
  // `--dds`: the loop's telemetry and the operator's commands. Null: neither stage runs.
  const OperatorLink* operator_link = nullptr;
};

// One stage's compute time in an episode, measured on CLOCK_MONOTONIC in every mode.
struct StageTiming {
  const char* name = "";  // the task table's
  uint64_t runs = 0;
  uint64_t misses = 0;    // runs over budget (host-dependent in lockstep)
  uint64_t overruns = 0;  // results dropped or the previous kept (deterministic in lockstep)
  int64_t worst_ns = 0;
};

struct EpisodeOutcome {
  sim::EpisodeMetrics metrics;
  uint64_t ticks = 0;
  // Stage runs over budget on the monotonic clock (in lockstep too, where they do not
  // change what the loop does: that depends on the host, not on the seed).
  uint64_t deadline_misses = 0;
  uint64_t stage_overruns = 0;      // results dropped / previous kept (the schedule clock's verdict)
  std::vector<StageTiming> stages;  // per registered stage, in the table's order
  int64_t tick_worst_ns = 0;        // the whole tick's compute, worst case
  uint64_t cycle_slips = 0;         // releases skipped by ticks that ran late (paced real time only)
  double wall_s = 0.0;              // host time the episode took
  perception::PerceptionCounters perception;
  planning::ControllerStats planner;                                  // the hierarchical agents
  planning::PlannerRequestStats brain_requests, cerebellum_requests;  // ... as the workers saw them
  planning::PromptStats brain_prompts;                                // what the LLM Brain's requests carried
  uint64_t hal_errors = 0;  // HAL calls that failed (odometry read, velocity command)
  bool map_saved = true;
  rt::RtSetupReport rt_setup;          // what start() achieved (when a setup was requested)
  FailsafeStats failsafe;              // the supervisor's transitions and counts
  std::vector<FaultRecord> faults;     // per injected fault: when noticed, when zero was commanded
  bool interrupted = false;            // ended by EpisodeOptions::interrupt
  hal::VelocityCommand final_command;  // the last command sent (every exit sends zero)
  bool base_disabled = false;          // ... and then disabled the base
  bool ended_by_safe_stop = false;     // EpisodeOptions::end_after_safe_stop_ns
  // Replay backend: the run asked what the recording does not hold (FILE:LINE and the key);
  // the run ended at the tick that saw it. Empty: no divergence.
  std::string planner_divergence;
  bool real_time = false;  // paced on the monotonic clock
  // planning.pra.kind learned whose weights did not load, with on_weights_error
  // analytic: why the analytic PRA ran instead. Empty otherwise.
  std::string pra_fallback;
  std::string pra;                      // the PRA that ran: "analytic" | "learned" ("": none)
  uint64_t pra_non_finite_outputs = 0;  // learned: paths given the most cautious heads
  // --record-run: what the recorder lost (real time, ring full) and its error, if any.
  uint64_t record_ticks_lost = 0;
  uint64_t record_bytes = 0;
  uint64_t record_view_ticks_lost = 0;  // MCAP: viewing ticks and items real time dropped (never the replay's)
  uint64_t record_view_items_lost = 0;
  double record_writer_cpu_s = 0.0;  // the recorder's writer thread's CPU time
  std::string record_error;
  // Replay: ticks whose outputs were checked, and the first difference (empty: none).
  uint64_t replay_ticks = 0;
  std::string replay_divergence;
};

class SimEpisode {
 public:
  SimEpisode();
  ~SimEpisode();
  // Set-up (allocates): the world, perception and its mapping thread, the agent, the
  // executive and its stages. error gets a one-line reason when the set-up fails.
  rt::Status setup(const sim::Episode& episode, const EpisodeOptions& options, std::string* error = nullptr);
  // Runs the loop until the episode ends (STOP or the time limit): start(), step()
  // until it returns false, finish(). finish() logs what a user needs to see once, with
  // counts (planner requests that failed and the first error, HAL errors).
  EpisodeOutcome run();
  rt::Status start();  // fails when set-up did not succeed
  bool step();         // one tick; false once the episode is over
  EpisodeOutcome finish();

  const sim::SimWorld& world() const;
  const perception::Perception* perception() const;            // null when not running
  const planning::RiskSet* risk() const;                       // null when the PRA is not running
  const planning::HierarchicalController* controller() const;  // null unless an AHead agent
  const rt::Executive& executive() const;
  // Forgets the loop's statistics so far (stage times, misses, slips): a bench's warm-up.
  void reset_loop_stats();
  FailsafeState failsafe_state() const;  // the supervisor's, after the last tick
  const rt::Clock& clock() const;        // the loop's clock (a real base stamps its frames on it)

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ahead::firmware
