// The static task table: every stage of the loop, its budget, its rate group, what
// happens to a late result, and the data it reads and writes. The composition roots
// register the loop's stages from here only, in the table's order (TaskStages); the
// stage objects they wire take the hand-offs of their row as constructor arguments.
// Budgets are for one core of the 2-core development VM at the default sizes
// (perception + forecast <= 6 ms per tick in the worst case, issue 4).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "rt/executive.hpp"
#include "rt/status.hpp"

namespace ahead::firmware {

enum class Task : uint8_t {
  kSim,
  kSimCamera,
  kSense,
  kPerceptionInput,
  kScan,
  kWaypoints,
  kTracking,
  kForecast,
  kMapping,
  kPra,
  kAgent,
  kOperator,
  kSupervisor,
  kRecord,
  kTelemetry,
  kCount
};
inline constexpr size_t kTaskCount = static_cast<size_t>(Task::kCount);

// What the stages hand each other on the loop thread, each a typed struct (named here)
// with one writer (the panorama in kReadings: sim_camera; odometry and status: sense).
// A row that reads a datum a later row writes gets the previous tick's.
enum class Data : uint16_t {
  kWorld = 1 << 0,       // the simulated HAL: sim::SimWorld behind hal::Sensors and hal::Base
  kReadings = 1 << 1,    // SensorReadings (sim_episode.cpp): odometry, base status, the newest panorama
  kFrame = 1 << 2,       // perception::FrameInput: this tick's new frame (if any), odometry, time
  kScan = 1 << 3,        // perception::ScanOutput: the depth scan, fresh this tick or not
  kPaths = 1 << 4,       // perception::PathSet: the candidate paths
  kFreeSpace = 1 << 5,   // perception::LocalGrid: free space of the last fresh scan
  kDetections = 1 << 6,  // perception::DetectionList
  kTracks = 1 << 7,      // perception::TrackSet
  kSogm = 1 << 8,        // perception::Sogm: the forecast
  kStaticMap = 1 << 9,   // perception::StaticMapOutput: the mapping thread's newest grid
  kRisk = 1 << 10,       // planning::RiskOutput: S_k, R_k
  kProposal = 1 << 11,   // AgentProposal (supervisor_stage.hpp): the agent's command, on time or not
  kCommand = 1 << 12,    // hal::VelocityCommand sent to hal::Base (the supervisor's last word)
  kOperator = 1 << 13,   // OperatorState (operator_commands.hpp): what the operator's commands set
};

struct DataSet {
  uint16_t bits = 0;
  constexpr DataSet() = default;
  constexpr DataSet(Data d) : bits(static_cast<uint16_t>(d)) {}  // NOLINT(google-explicit-constructor): a set of one
};
constexpr DataSet operator|(DataSet a, DataSet b) {
  DataSet s;
  s.bits = static_cast<uint16_t>(a.bits | b.bits);
  return s;
}
constexpr DataSet operator|(Data a, Data b) { return DataSet(a) | DataSet(b); }

struct TaskRow {
  Task task;
  rt::StageSpec spec;
  DataSet reads;
  DataSet writes;
};

// Perception runs at the camera rate: every kPerceptionDivisor-th 50 ms tick (10 Hz).
inline constexpr uint32_t kPerceptionDivisor = 2;
inline constexpr uint32_t kPerceptionPhase = 1;

namespace table {
using rt::OverrunPolicy;
using enum Data;
inline constexpr int64_t us = 1'000;

inline constexpr uint32_t kDiv = kPerceptionDivisor, kPhase = kPerceptionPhase;

// Each row: the task; its stage spec; /* reads */ data; /* writes */ data.
inline constexpr std::array<TaskRow, kTaskCount> kRows = {{
    // The world steps first, under the command the agent sent last tick.
    {Task::kSim,
     {.name = "sim", .simulator = true},
     /* reads */ kCommand,
     /* writes */ kWorld},
    // The simulated camera renders outside the sense budget (a real camera delivers into a
    // buffer).
    {Task::kSimCamera,
     {.name = "sim_camera", .simulator = true},
     /* reads */ kWorld,
     /* writes */ kReadings},
    {Task::kSense,
     {.name = "sense", .budget_ns = 500 * us},
     /* reads */ kWorld,
     /* writes */ kReadings},
    // The newest frame perception has not processed yet.
    {Task::kPerceptionInput,
     {.name = "perception_input", .divisor = kDiv, .phase = kPhase},
     /* reads */ kReadings,
     /* writes */ kFrame},
    {Task::kScan,
     {.name = "scan", .budget_ns = 2'500 * us, .divisor = kDiv, .phase = kPhase, .grouped = true},
     /* reads */ kFrame,
     /* writes */ kScan},
    {Task::kWaypoints,
     {.name = "waypoints",
      .budget_ns = 1'000 * us,
      .divisor = kDiv,
      .phase = kPhase,
      .overrun = OverrunPolicy::kReusePrevious,
      .grouped = true},
     /* reads */ kFrame | kScan,
     /* writes */ kPaths | kFreeSpace},
    {Task::kTracking,
     {.name = "tracking",
      .budget_ns = 1'000 * us,
      .divisor = kDiv,
      .phase = kPhase,
      .overrun = OverrunPolicy::kReusePrevious,
      .grouped = true},
     /* reads */ kFrame | kScan | kStaticMap,
     /* writes */ kDetections | kTracks},
    {Task::kForecast,
     {.name = "forecast",
      .budget_ns = 1'500 * us,
      .divisor = kDiv,
      .phase = kPhase,
      .overrun = OverrunPolicy::kReusePrevious,
      .grouped = true},
     /* reads */ kFrame | kScan | kStaticMap | kTracks,
     /* writes */ kSogm},
    {Task::kMapping,
     {.name = "mapping", .budget_ns = 300 * us, .divisor = kDiv, .phase = kPhase, .grouped = true},
     /* reads */ kFrame | kScan,
     /* writes */ kStaticMap},
    {Task::kPra,
     {.name = "pra", .budget_ns = 1'000 * us, .divisor = kDiv, .phase = kPhase},
     /* reads */ kScan | kPaths | kSogm,
     /* writes */ kRisk},
    // The AHead agents read all of this; the baselines no risk, the route follower only
    // the readings.
    {Task::kAgent,
     {.name = "agent", .budget_ns = 2'000 * us},
     /* reads */ kReadings | kScan | kPaths | kFreeSpace | kDetections | kTracks | kSogm | kRisk,
     /* writes */ kProposal},
    // The operator's commands (`--dds`): handed over by the DDS reader thread, applied in
    // order; e-stop reaches the supervisor in the same tick.
    {Task::kOperator,
     {.name = "operator"},
     /* reads */ {},
     /* writes */ kOperator},
    // The failsafe supervisor has the last word on what the base gets; it always runs (no
    // budget) and judges the agent's command late past the agent's budget or the tick's
    // deadline (loop.tick_deadline_ms).
    {Task::kSupervisor,
     {.name = "supervisor"},
     /* reads */ kReadings | kScan | kProposal | kOperator,
     /* writes */ kCommand},
    // Run recordings (--record-run) and their replay: the tick's HAL calls and outputs to
    // the recorder, or checked against the recording. Runs last: it sees the tick's command.
    {Task::kRecord,
     {.name = "record"},
     /* reads */ kWorld | kReadings | kPaths | kTracks | kSogm | kStaticMap | kRisk | kCommand,
     /* writes */ {}},
    // Telemetry (`--dds`): fixed-size records into rings that the DDS publisher thread
    // empties; never waits (a full ring drops and counts).
    {Task::kTelemetry,
     {.name = "telemetry"},
     /* reads */ kReadings | kRisk | kCommand | kOperator,
     /* writes */ {}},
}};

constexpr bool rows_in_task_order() {
  for (size_t i = 0; i < kTaskCount; ++i) {
    if (static_cast<size_t>(kRows[i].task) != i) return false;
  }
  return true;
}
// Every datum read has a writer, and every datum written a reader.
constexpr bool reads_and_writes_match() {
  DataSet read, written;
  for (const TaskRow& row : kRows) {
    read = read | row.reads;
    written = written | row.writes;
  }
  return read.bits == written.bits;
}
static_assert(rows_in_task_order(), "one row per Task, in the enum's order");
static_assert(reads_and_writes_match(), "a datum read but never written, or written but never read");
}  // namespace table

inline const rt::StageSpec& task_spec(Task task) { return table::kRows[static_cast<size_t>(task)].spec; }

// Each task's compute budget (0: none), the table's by default; the parameter table makes
// the budgeted ones settable (loop.budget_ms.<stage>).
using StageBudgets = std::array<int64_t, kTaskCount>;
constexpr StageBudgets default_stage_budgets() {
  StageBudgets budgets{};
  for (size_t i = 0; i < kTaskCount; ++i) budgets[i] = table::kRows[i].spec.budget_ns;
  return budgets;
}

// The stage object that runs each task in one composition (null: not running there).
class TaskStages {
 public:
  rt::Stage*& operator[](Task task) { return stages_[static_cast<size_t>(task)]; }
  // Adds the stages that run to the executive, in the table's order, each with its row's
  // spec and its budget.
  rt::Status register_with(rt::Executive& executive,
                           const StageBudgets& budgets_ns = default_stage_budgets()) const noexcept {
    for (size_t i = 0; i < kTaskCount; ++i) {
      if (stages_[i] == nullptr) continue;
      rt::StageSpec spec = table::kRows[i].spec;
      spec.budget_ns = budgets_ns[i];
      if (rt::Status s = executive.add_stage(spec, *stages_[i]); !s) return s;
    }
    return rt::Status::ok();
  }

 private:
  std::array<rt::Stage*, kTaskCount> stages_{};
};

}  // namespace ahead::firmware
