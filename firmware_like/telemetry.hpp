// Telemetry out of the loop and operator commands into it (the RT shells; DDS itself is
// firmware_like/dds/, on its own threads). The loop never calls DDS: the telemetry stage
// copies fixed-size records into SPSC rings (a full ring drops and counts, never waits)
// and the operator stage pops the commands the DDS reader thread checked. Both stages
// exist only in a composition with a DDS bridge (`--dds`).
#pragma once

#include <array>
#include <cstdint>

#include "firmware_like/operator_commands.hpp"
#include "firmware_like/supervisor_stage.hpp"
#include "hal/base.hpp"
#include "planning/decision.hpp"
#include "planning/hierarchical_controller.hpp"
#include "planning/planner_workers.hpp"
#include "rt/executive.hpp"
#include "rt/spsc_ring.hpp"

namespace ahead::firmware {

struct TelemetryRecord {
  int64_t stamp_ns = 0;
  uint64_t tick = 0;
  hal::OdometrySample odometry;
  hal::VelocityCommand command;  // the supervisor's last word this tick
  FailsafeState failsafe_state = FailsafeState::kNominal;
  FailsafeTransition last_transition;
  uint64_t failsafe_transitions = 0;
  bool operator_estop = false, operator_hold = false;
  uint32_t stage_count = 0;
  std::array<const char*, rt::Executive::kMaxStages> stage_names{};  // static (the task table's)
  std::array<int64_t, rt::Executive::kMaxStages> stage_last_ns{};    // -1: did not run this tick
  std::array<int64_t, rt::Executive::kMaxStages> stage_worst_ns{};
  std::array<uint64_t, rt::Executive::kMaxStages> stage_misses{};
  int64_t tick_ns = 0;        // this tick's compute, the controller's stages (as tick_worst_ns)
  int64_t tick_worst_ns = 0;  // the executive's tick_compute(): the simulator's stages left out
  uint64_t deadline_misses = 0, cycle_slips = 0;
  bool has_primitive = false;
  planning::Primitive primitive;
  int32_t selected_path = -1;
  uint64_t plan_context = 0;
  uint64_t fallbacks = 0, fallback_ticks = 0, reflex_ticks = 0;
  hal::BaseStatus base;
  uint32_t last_command_seq = 0;
  uint8_t last_command_code = 0;
  CommandResult last_command_result = CommandResult::kNone;
  uint64_t commands_accepted = 0, commands_rejected = 0;
  uint64_t telemetry_dropped = 0;  // records the telemetry ring could not take so far
  uint64_t decisions_dropped = 0;  // ... and the decision ring
};

// One decision as it became the plan: its context's options (paths, S_k, R_k), the
// Brain's choice and the script selected.
struct DecisionRecord {
  int64_t stamp_ns = 0;  // the tick the plan started
  uint64_t context_id = 0;
  int64_t context_stamp_ns = 0;
  planning::DecisionReason reason = planning::DecisionReason::kStart;
  rt::FixedVector<planning::PathOption, kMaxPaths> options;
  planning::BrainDecision brain;
  planning::BrainReason brain_reason;  // its context_id 0: not known for this plan
  int32_t path_index = -1;             // the plan's option (-1: none)
  planning::Script script;
};

using TelemetryRing = rt::SpscRing<TelemetryRecord, 8>;
using DecisionRing = rt::SpscRing<DecisionRecord, 8>;

// The operator stage (before the supervisor): every command the reader thread handed
// over, applied in order (at most the inbox's capacity per tick).
class OperatorStage final : public rt::Stage {
 public:
  OperatorStage(OperatorInbox& inbox, planning::PlannerWorkers* planners, OperatorState& out)
      : inbox_(inbox), planners_(planners), out_(out) {}
  void run(const rt::TickInfo&) noexcept override {
    begin_tick(out_);
    OperatorCommand command;
    for (size_t i = 0; i < OperatorInbox::kCapacity && inbox_.try_pop(command); ++i)
      apply_command(command, planners_ != nullptr, out_);
    if (out_.instruction_changed) planners_->set_instruction(out_.instruction.view());
  }

 private:
  OperatorInbox& inbox_;
  planning::PlannerWorkers* planners_;  // null: an agent without a Brain
  OperatorState& out_;
};

// What the telemetry stage reads (null: not in this composition).
struct TelemetrySources {
  const rt::Executive* executive = nullptr;
  const planning::PlannerWorkers* planners = nullptr;  // the Brain's reasons
  const SupervisorStage* supervisor = nullptr;
  const hal::OdometrySample* odometry = nullptr;
  const hal::BaseStatus* base_status = nullptr;
  const planning::HierarchicalController* controller = nullptr;
  const OperatorState* operator_state = nullptr;
};

// The telemetry stage (the loop's last): a TelemetryRecord every period_ns, and a
// DecisionRecord for each plan adopted.
class TelemetryStage final : public rt::Stage {
 public:
  TelemetryStage(const TelemetrySources& sources, int64_t period_ns, TelemetryRing& telemetry, DecisionRing& decisions)
      : sources_(sources), period_ns_(period_ns), telemetry_(telemetry), decisions_(decisions) {}
  void run(const rt::TickInfo& tick) noexcept override {
    const planning::HierarchicalController* c = sources_.controller;
    if (c != nullptr && plans(*c) != last_plans_) {
      last_plans_ = plans(*c);
      push_decision(tick, *c);
    }
    if (tick.release_ns < next_ns_) return;
    next_ns_ = tick.release_ns + period_ns_;
    fill(tick);
    (void)telemetry_.try_push(record_);
  }

 private:
  // Plans adopted so far: a Brain's selection, or a handover to the newest script.
  static uint64_t plans(const planning::HierarchicalController& c) {
    return c.stats().plans_selected + c.stats().handovers;
  }
  static int32_t plan_option(const planning::HierarchicalController& c, const planning::DecisionContext& context) {
    const planning::BrainDecision& b = c.brain_decision();
    if (b.context_id != context.id || b.kind != planning::BrainDecision::Kind::kPath) return -1;
    return b.choice < context.options.size() ? static_cast<int32_t>(b.choice) : -1;
  }

  void push_decision(const rt::TickInfo& tick, const planning::HierarchicalController& c) noexcept {
    const planning::DecisionContext* context = c.plan_context_record();
    if (context == nullptr) return;
    decision_.stamp_ns = tick.release_ns;
    decision_.context_id = context->id;
    decision_.context_stamp_ns = context->stamp_ns;
    decision_.reason = context->reason;
    decision_.options = context->options;
    decision_.brain = c.brain_decision();
    decision_.brain_reason = {};
    if (sources_.planners != nullptr && sources_.planners->brain_reason(decision_.brain_reason) &&
        decision_.brain_reason.context_id != decision_.brain.context_id)
      decision_.brain_reason = {};
    decision_.path_index = plan_option(c, *context);
    decision_.script = c.executor().script();
    (void)decisions_.try_push(decision_);
  }

  void fill(const rt::TickInfo& tick) noexcept {
    TelemetryRecord& r = record_;
    r.stamp_ns = tick.release_ns;
    r.tick = tick.tick;
    r.odometry = *sources_.odometry;
    const FailsafeSupervisor& supervisor = sources_.supervisor->supervisor();
    r.command = sources_.supervisor->last_sent();
    r.failsafe_state = supervisor.state();
    r.last_transition = supervisor.stats().last;
    r.failsafe_transitions = supervisor.stats().transitions;
    const rt::Executive& e = *sources_.executive;
    r.stage_count = static_cast<uint32_t>(e.stage_count());
    r.tick_ns = 0;
    for (size_t i = 0; i < e.stage_count(); ++i) {
      const rt::StageStats& s = e.stage_stats(i);
      r.stage_names[i] = e.stage_spec(i).name;
      r.stage_last_ns[i] = s.runs > 0 && s.last_tick == tick.tick ? s.last_time_ns : -1;
      if (!e.stage_spec(i).simulator && r.stage_last_ns[i] > 0) r.tick_ns += r.stage_last_ns[i];
      r.stage_worst_ns[i] = static_cast<int64_t>(s.time_ns.max());
      r.stage_misses[i] = s.misses;
    }
    r.tick_worst_ns = e.tick_compute().max_ns();
    r.deadline_misses = e.total_misses();
    r.cycle_slips = e.cycle_slips();
    if (const planning::HierarchicalController* c = sources_.controller) {
      const planning::Primitive* p = c->executor().current();
      r.has_primitive = p != nullptr;
      if (p != nullptr) r.primitive = *p;
      r.plan_context = c->plan_context();
      const planning::DecisionContext* context = c->plan_context_record();
      r.selected_path = context != nullptr ? plan_option(*c, *context) : -1;
      r.fallbacks = c->stats().fallbacks;
      r.fallback_ticks = c->stats().fallback_ticks;
      r.reflex_ticks = c->stats().reflex_stops;
    }
    r.base = *sources_.base_status;
    const OperatorState& o = *sources_.operator_state;
    r.operator_estop = o.estop;
    r.operator_hold = o.hold;
    r.last_command_seq = o.last_seq;
    r.last_command_code = o.last_code;
    r.last_command_result = o.last_result;
    r.commands_accepted = o.accepted;
    r.commands_rejected = o.rejected;
    r.telemetry_dropped = telemetry_.dropped();
    r.decisions_dropped = decisions_.dropped();
  }

  TelemetrySources sources_;
  int64_t period_ns_;
  TelemetryRing& telemetry_;
  DecisionRing& decisions_;
  int64_t next_ns_ = 0;
  uint64_t last_plans_ = 0;
  TelemetryRecord record_;  // members, not stack: the records are large
  DecisionRecord decision_;
};

}  // namespace ahead::firmware
