// The failsafe supervisor's RT shell (core: failsafe.hpp), the loop's last stage: it
// takes the agent's proposal, judges it and the loop's inputs against the tick's release
// time, and sends the result to hal::Base, whatever the HAL behind it. It also times, per
// injected fault, how long the loop took to notice it and to command zero.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "firmware_like/failsafe.hpp"
#include "firmware_like/operator_commands.hpp"
#include "hal/base.hpp"
#include "perception/handoff.hpp"
#include "perception/mapping_worker.hpp"
#include "planning/planner_workers.hpp"
#include "rt/clock.hpp"
#include "rt/executive.hpp"
#include "rt/status.hpp"
#include "sim_hal/faults.hpp"

namespace ahead::firmware {

// agent -> supervisor: the agent's command of this tick; on_time false when the agent's
// stage ran past its budget (the command is then not to be used).
struct AgentProposal {
  hal::VelocityCommand command;
  bool on_time = false;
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

// One injected fault, as the loop saw it (times on the episode clock; -1: never).
struct FaultRecord {
  sim::FaultKind kind = sim::FaultKind::kOdometryFreeze;
  int64_t at_ns = 0;
  int64_t detected_ns = -1;  // first tick at or after at_ns that is not NOMINAL
  int64_t zero_ns = -1;      // first tick from detected_ns on that commands zero velocity
};

// What the supervisor reads besides the proposal (null: not in this composition).
struct SupervisorSources {
  const hal::OdometrySample* odometry = nullptr;
  const hal::BaseStatus* base_status = nullptr;
  const perception::ScanOutput* scan = nullptr;  // the agent drives on the camera
  const planning::PlannerWorkers* planners = nullptr;
  const perception::MappingWorker* mapping = nullptr;
  const OperatorState* operator_state = nullptr;  // commands (DDS)
};

class SupervisorStage final : public rt::Stage {
 public:
  SupervisorStage(const rt::Clock& clock, const FailsafeParams& params, const hal::BaseLimits& limits,
                  int64_t period_ns, int64_t tick_deadline_ns, const SupervisorSources& sources,
                  const AgentProposal& proposal, hal::Base& out)
      : clock_(clock),
        period_ns_(period_ns),
        tick_deadline_ns_(tick_deadline_ns),
        sources_(sources),
        proposal_(proposal),
        base_(out) {
    supervisor_.configure(params, limits);
  }
  // Set-up: time this injected fault (up to sim::kMaxFaultInjections).
  void watch_fault(const sim::FaultInjection& fault) {
    if (fault_count_ < faults_.size()) faults_[fault_count_++] = {fault.kind, fault.at_ns, -1, -1};
  }

  void run(const rt::TickInfo& tick) noexcept override {
    FailsafeInputs in;
    in.now_ns = tick.release_ns;
    in.period_s = static_cast<double>(period_ns_) * 1e-9;
    in.proposal = proposal_.command;
    // The whole tick's deadline: a command computed this late is as late as an overrun.
    in.proposal_on_time = proposal_.on_time && clock_.now_ns() - tick.release_ns <= tick_deadline_ns_;
    in.odometry_stamp_ns = sources_.odometry->stamp_ns;
    if (sources_.scan != nullptr) {
      in.check_scan = true;
      in.scan_stamp_ns = sources_.scan->stamp_ns;
    }
    in.workers_healthy = (sources_.planners == nullptr || sources_.planners->healthy()) &&
                         (sources_.mapping == nullptr || sources_.mapping->healthy());
    if (sources_.planners != nullptr) in.planner_request_age_ns = sources_.planners->oldest_request_age_ns(in.now_ns);
    in.base = *sources_.base_status;
    if (const OperatorState* o = sources_.operator_state) {
      in.operator_estop = o->estop;
      in.operator_hold = o->hold;
      if (o->clear_requested) {  // the operator releases a SAFE_STOP and the base's latched faults
        supervisor_.clear(in.now_ns);
        hal_errors_.note("clear_faults", base_.clear_faults());
      }
    }
    sent_ = supervisor_.step(in);
    // Zero goes out in every state; a base that is not enabled (e-stop, fault) refusing it
    // is what it should do, not a HAL error.
    const rt::Status sent = base_.send_velocity(sent_);
    if (in.base.state == hal::BaseState::kEnabled) hal_errors_.note("send_velocity", sent);
    const bool zero = sent_.linear_mps == 0.0 && sent_.angular_radps == 0.0;
    for (size_t i = 0; i < fault_count_; ++i) {
      FaultRecord& f = faults_[i];
      if (tick.release_ns < f.at_ns) continue;
      if (f.detected_ns < 0 && supervisor_.state() != FailsafeState::kNominal) f.detected_ns = tick.release_ns;
      if (f.detected_ns >= 0 && f.zero_ns < 0 && zero) f.zero_ns = tick.release_ns;
    }
  }

  const FailsafeSupervisor& supervisor() const { return supervisor_; }
  const hal::VelocityCommand& last_sent() const { return sent_; }
  const HalErrors& hal_errors() const { return hal_errors_; }
  size_t fault_count() const { return fault_count_; }
  const FaultRecord& fault(size_t i) const { return faults_[i]; }

 private:
  const rt::Clock& clock_;
  int64_t period_ns_;
  int64_t tick_deadline_ns_;
  SupervisorSources sources_;
  const AgentProposal& proposal_;
  hal::Base& base_;
  FailsafeSupervisor supervisor_;
  hal::VelocityCommand sent_;
  HalErrors hal_errors_;
  std::array<FaultRecord, sim::kMaxFaultInjections> faults_{};
  size_t fault_count_ = 0;
};

}  // namespace ahead::firmware
