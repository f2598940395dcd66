// The parameter table (PX4 style): every tunable of the controller and the simulator is
// declared once here with its dotted name, type, unit, allowed range and description,
// bound to the field of the *Params struct that the component reads at configure time.
// Defaults are the structs' own initialisers (the pure cores stay usable on their own);
// values that several modules share (robot and person radius, base limits, the loop
// period) are declared once and copied to every module by resolve_shared().
// YAML files and `--set` go through config.hpp; nothing here parses text formats.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "firmware_like/dds/dds_params.hpp"
#include "firmware_like/failsafe.hpp"
#include "firmware_like/run_view.hpp"
#include "firmware_like/task_table.hpp"
#include "hal/can_base.hpp"
#include "perception/pipeline.hpp"
#include "planning/hierarchical_controller.hpp"
#include "planning/learned_pra.hpp"
#include "planning/llm/llm_backend.hpp"
#include "planning/llm/llm_policies.hpp"
#include "planning/offline_planner.hpp"
#include "planning/planner_workers.hpp"
#include "planning/pra.hpp"
#include "planning/risk_compiler.hpp"
#include "planning/route_follower.hpp"
#include "planning/sampling_planner.hpp"
#include "sim_hal/base_firmware.hpp"
#include "sim_hal/mp3d.hpp"
#include "sim_hal/sim_world.hpp"

namespace ahead::firmware {

// The baselines' route guidance (the sampling agents' own STOP and lookahead).
struct GuidanceParams {
  double stop_distance_m = 1.0;  // STOP this close to the goal, as the Brain's STOP
  double lookahead_m = 1.0;      // steer to the first guidance keypoint at least this far
};

// Every tunable, grouped by the component that reads it.
struct Parameters {
  sim::SimConfig sim;                                      // loop period, camera, base limits, crowd, metrics
  StageBudgets stage_budget_ns = default_stage_budgets();  // per task (task_table.hpp)
  int64_t tick_deadline_ns = 40'000'000;  // a command computed later than this after the release is late
  FailsafeParams failsafe;                // the supervisor (failsafe.hpp)
  sim::Mp3dWorldParams mp3d;              // Matterport3D worlds
  double person_radius_m = 0.25;          // shared: simulated people and the controller's model of them
  perception::PerceptionParams perception;
  planning::AnalyticPraParams pra;
  planning::PraSelection pra_selection;  // analytic or learned (and its weights)
  planning::CompilerParams risk_compiler;
  // The learned PRA's U is a probability, not the analytic occupancy share: its events'
  // thresholds are its own (chosen on training episodes; planning/LEARNED_PRA.md).
  planning::CompilerParams learned_risk_compiler{.seed_at = 0.6f, .grow_at = 0.25f, .relevant_at = 0.4f};
  planning::ControllerParams controller;
  planning::OfflineBrainParams brain;
  planning::OfflineCerebellumParams cerebellum;
  planning::PlannerTiming planner_timing;               // modelled latencies (mode and serial follow the agent)
  planning::LlmBrainOptions llm_brain{.images = true};  // LLM Brain: history budget, views (subgoal: brain's)
  std::string backend = "offline";                      // offline | openai | replay:FILE
  planning::OpenAiConfig openai;
  planning::SamplingParams sampling;
  GuidanceParams guidance;
  planning::RouteFollowerParams route_follower;
  hal::CanBaseParams can_base;                     // the CAN base driver (`ahead robot`)
  int64_t can_connect_timeout_ns = 1'000'000'000;  // `ahead robot`: the base must answer within this
  sim::BaseFirmwareParams base_firmware;           // the emulated base (`ahead base-emulator`)
  RecordViewParams record_view;                    // `--record-run FILE.mcap`: the viewing channels
  DdsParams dds;                                   // `--dds`: telemetry and commands
};

// Copies the shared values (robot radius and limits, person radius) into every module's
// struct. Called after every change of the table's values, before the set-up reads them.
void resolve_shared(Parameters& p);

enum class ParamType : uint8_t { kReal, kInteger, kBool, kText, kChoice };

struct ParamSpec {
  std::string name;  // dotted: "perception.tracker.gate_m"
  ParamType type = ParamType::kReal;
  std::string unit;                  // "m", "s", "ms", "m/s", "rad", "" (dimensionless)
  double min = 0, max = 0;           // kReal / kInteger (inclusive)
  bool max_is_capacity = false;      // max is a fixed-size buffer's capacity (rt/capacities.hpp)
  std::vector<std::string> choices;  // kChoice
  std::string description;
  // The value as a YAML scalar (numbers in shortest round-trip form).
  std::function<std::string(const Parameters&)> format;
  // Stores an already type-checked value: double (kReal, kInteger), bool, or text.
  std::function<void(Parameters&, double)> set_number;
  std::function<void(Parameters&, bool)> set_bool;
  std::function<void(Parameters&, const std::string&)> set_text;
  // kText: extra validation (empty string = valid).
  std::function<std::string(const std::string&)> validate_text;
};

// The table, in dump order (grouped by dotted prefix).
const std::vector<ParamSpec>& parameter_table();
// nullptr when no parameter has that name.
const ParamSpec* find_parameter(const std::string& name);

}  // namespace ahead::firmware
