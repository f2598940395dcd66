// The safety layer: the failsafe supervisor's pure core (transitions, the overrun hold,
// the ramp, clamping), and every injectable fault kind in the closed loop on the
// simulated HAL in lockstep: the expected transition, how long until zero is commanded
// (at most the ramp at the base's deceleration plus one period, once noticed), nothing
// invalid reaching the base, and the same result on every run.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <ostream>
#include <string>
#include <vector>

#include "firmware_like/failsafe.hpp"
#include "firmware_like/sim_episode.hpp"
#include "firmware_like/task_table.hpp"
#include "sim_hal/faults.hpp"
#include "tests/support/builtin_scenario.hpp"

namespace ahead::firmware {
namespace {

constexpr int64_t kMs = 1'000'000;
constexpr int64_t kPeriodNs = 50 * kMs;

// A supervisor fed healthy inputs at 20 Hz; tests spoil one input at a time.
class Supervisor : public ::testing::Test {
 protected:
  void SetUp() override { supervisor_.configure(FailsafeParams{}, hal::BaseLimits{}); }
  FailsafeInputs healthy(int64_t now_ns, double linear_mps = 0.4, double angular_radps = 0.2) const {
    FailsafeInputs in;
    in.now_ns = now_ns;
    in.period_s = 0.05;
    in.proposal.linear_mps = linear_mps;
    in.proposal.angular_radps = angular_radps;
    in.odometry_stamp_ns = now_ns;
    in.check_scan = true;
    in.scan_stamp_ns = now_ns - 50 * kMs;
    in.base.state = hal::BaseState::kEnabled;
    return in;
  }
  FailsafeSupervisor supervisor_;
};

TEST_F(Supervisor, HealthyInputsPassTheAgentsCommand) {
  for (int i = 0; i < 100; ++i) {
    const hal::VelocityCommand out = supervisor_.step(healthy(i * kPeriodNs));
    EXPECT_EQ(out.linear_mps, 0.4);
    EXPECT_EQ(out.angular_radps, 0.2);
  }
  EXPECT_EQ(supervisor_.state(), FailsafeState::kNominal);
  EXPECT_EQ(supervisor_.stats().transitions, 0u);
}

TEST_F(Supervisor, ALateCommandHoldsTheLastValidOneForOneTickThenRampsDown) {
  supervisor_.step(healthy(0, 0.5, 1.0));
  FailsafeInputs late = healthy(kPeriodNs, 0.0, 0.0);  // its value must not be used
  late.proposal_on_time = false;
  hal::VelocityCommand out = supervisor_.step(late);
  EXPECT_EQ(out.linear_mps, 0.5);  // held: no stop-go jerk
  EXPECT_EQ(out.angular_radps, 1.0);
  late.now_ns += kPeriodNs;
  out = supervisor_.step(late);
  EXPECT_DOUBLE_EQ(out.linear_mps, 0.5 - 1.0 * 0.05);  // the base's deceleration, one period
  EXPECT_DOUBLE_EQ(out.angular_radps, 1.0 - 4.0 * 0.05);
  EXPECT_EQ(supervisor_.state(), FailsafeState::kNominal);
  late.now_ns += kPeriodNs;
  supervisor_.step(late);  // the third late command in a row
  EXPECT_EQ(supervisor_.state(), FailsafeState::kDegraded);
  EXPECT_EQ(supervisor_.stats().log[0].reason, FailsafeReason::kRepeatedOverrun);
  EXPECT_EQ(supervisor_.stats().held_commands, 1u);
  EXPECT_EQ(supervisor_.stats().late_commands, 3u);
  // One on-time command in between starts the count over.
  supervisor_.configure(FailsafeParams{}, hal::BaseLimits{});
  for (int i = 0; i < 40; ++i) {
    FailsafeInputs in = healthy(i * kPeriodNs);
    in.proposal_on_time = i % 3 != 0;
    supervisor_.step(in);
  }
  EXPECT_EQ(supervisor_.state(), FailsafeState::kNominal);
}

TEST_F(Supervisor, AfterRecoveryALateTickHoldsWhatWasSentNotTheCommandBeforeTheFault) {
  supervisor_.step(healthy(0, 0.5, 0.0));
  int64_t t = kPeriodNs;
  for (; t < 30 * kPeriodNs; t += kPeriodNs) {  // blind camera: DEGRADED, ramped to zero
    FailsafeInputs in = healthy(t, 0.5, 0.0);
    in.scan_stamp_ns = 0;
    supervisor_.step(in);
  }
  // The camera is back; every other command is late (one late tick is no cause), so the
  // recovery (after 1 s = 20 ticks) falls on a late tick, which holds the last command.
  for (int k = 0;; ++k, t += kPeriodNs) {
    FailsafeInputs in = healthy(t, 0.5, 0.0);
    in.proposal_on_time = k % 2 == 1;
    const hal::VelocityCommand out = supervisor_.step(in);
    if (supervisor_.state() == FailsafeState::kNominal) {
      EXPECT_EQ(k % 2, 0);
      EXPECT_EQ(out.linear_mps, 0.0);  // what was sent last, not the 0.5 m/s of before the fault
      break;
    }
    ASSERT_EQ(out.linear_mps, 0.0);
    ASSERT_LT(k, 100);
  }
}

TEST_F(Supervisor, AStopPassesEvenLate) {
  supervisor_.step(healthy(0, 0.3, 0.0));
  FailsafeInputs in = healthy(kPeriodNs, 0.0, 0.0);
  in.proposal.stop_episode = true;
  in.proposal_on_time = false;
  const hal::VelocityCommand out = supervisor_.step(in);
  EXPECT_TRUE(out.stop_episode);
  EXPECT_EQ(out.linear_mps, 0.0);
}

TEST_F(Supervisor, StaleOdometryDegradesThenLatchesSafeStop) {
  int64_t t = 0;
  for (; t < 10 * kPeriodNs; t += kPeriodNs) supervisor_.step(healthy(t));
  const int64_t frozen_at = t - kPeriodNs;
  int64_t degraded_at = -1, zero_at = -1, safe_stop_at = -1;
  double last_linear = 0.4;
  for (; t < 10'000 * kMs; t += kPeriodNs) {
    FailsafeInputs in = healthy(t);
    in.odometry_stamp_ns = frozen_at;
    const hal::VelocityCommand out = supervisor_.step(in);
    EXPECT_LE(std::abs(out.linear_mps), std::abs(last_linear));  // only ever toward zero
    last_linear = out.linear_mps;
    if (degraded_at < 0 && supervisor_.state() == FailsafeState::kDegraded) degraded_at = t;
    if (zero_at < 0 && out.linear_mps == 0.0 && out.angular_radps == 0.0) zero_at = t;
    if (safe_stop_at < 0 && supervisor_.state() == FailsafeState::kSafeStop) safe_stop_at = t;
  }
  EXPECT_EQ(degraded_at, frozen_at + 3 * kPeriodNs);        // older than 2 periods
  EXPECT_LE(zero_at - degraded_at, 400 * kMs + kPeriodNs);  // 0.4 m/s at 1 m/s^2
  EXPECT_EQ(safe_stop_at, degraded_at + FailsafeParams{}.degraded_timeout_ns);
  EXPECT_EQ(supervisor_.stats().log[1].reason, FailsafeReason::kDegradedTooLong);
  // Latched: healthy inputs again do not release it; clear() does.
  for (int i = 0; i < 100; ++i) supervisor_.step(healthy(t += kPeriodNs));
  EXPECT_EQ(supervisor_.state(), FailsafeState::kSafeStop);
  EXPECT_EQ(supervisor_.step(healthy(t += kPeriodNs)).linear_mps, 0.0);
  supervisor_.clear(t);
  EXPECT_EQ(supervisor_.step(healthy(t += kPeriodNs)).linear_mps, 0.4);
}

TEST_F(Supervisor, DegradedRecoversOnceEveryCauseIsClearLongEnough) {
  int64_t t = 0;
  for (; t < 20 * kPeriodNs; t += kPeriodNs) {
    FailsafeInputs in = healthy(t);
    in.scan_stamp_ns = 0;  // the camera is blind for a second
    supervisor_.step(in);
  }
  EXPECT_EQ(supervisor_.state(), FailsafeState::kDegraded);
  EXPECT_EQ(supervisor_.stats().log[0].reason, FailsafeReason::kCameraStale);
  const int64_t clear_from = t;
  for (; supervisor_.state() == FailsafeState::kDegraded && t < clear_from + 5'000 * kMs; t += kPeriodNs) {
    supervisor_.step(healthy(t));
  }
  EXPECT_EQ(supervisor_.state(), FailsafeState::kNominal);
  EXPECT_EQ(t - kPeriodNs - clear_from, FailsafeParams{}.recover_after_ns);
  EXPECT_EQ(supervisor_.stats().log[1].reason, FailsafeReason::kRecovered);
}

TEST_F(Supervisor, APlannerThatStopsAnsweringDegradesButNeverLatches) {
  FailsafeInputs in = healthy(0);
  in.planner_request_age_ns = FailsafeParams{}.max_request_age_ns + 1;
  for (int i = 0; i < 200; ++i) {
    in.now_ns = in.odometry_stamp_ns = i * kPeriodNs;
    in.scan_stamp_ns = in.now_ns;
    supervisor_.step(in);
  }
  EXPECT_EQ(supervisor_.state(), FailsafeState::kDegraded);  // 10 s: still only holding
  EXPECT_EQ(supervisor_.stats().log[0].reason, FailsafeReason::kPlannerUnresponsive);
}

TEST_F(Supervisor, DeadWorkersAndBaseFaultsOrALostBaseStopAtOnce) {
  for (const auto& [spoil, reason] : std::vector<std::pair<void (*)(FailsafeInputs&), FailsafeReason>>{
           {[](FailsafeInputs& in) { in.workers_healthy = false; }, FailsafeReason::kWorkerFault},
           {[](FailsafeInputs& in) { in.base.state = hal::BaseState::kEStop; }, FailsafeReason::kBaseEstop},
           {[](FailsafeInputs& in) { in.base.state = hal::BaseState::kFault; }, FailsafeReason::kBaseFault},
           {[](FailsafeInputs& in) { in.base.state = hal::BaseState::kLost; }, FailsafeReason::kBaseLost}}) {
    supervisor_.configure(FailsafeParams{}, hal::BaseLimits{});
    supervisor_.step(healthy(0));
    FailsafeInputs in = healthy(kPeriodNs);
    spoil(in);
    supervisor_.step(in);
    EXPECT_EQ(supervisor_.state(), FailsafeState::kSafeStop);
    EXPECT_EQ(supervisor_.stats().log[0].reason, reason);
  }
}

TEST_F(Supervisor, NonFiniteCommandsNeverPassAndOthersAreClamped) {
  supervisor_.step(healthy(0, 0.3, 0.0));
  FailsafeInputs in = healthy(kPeriodNs, std::nan(""), 0.0);
  const hal::VelocityCommand held = supervisor_.step(in);
  EXPECT_EQ(held.linear_mps, 0.3);  // treated as late: the last valid one, once
  in.now_ns += kPeriodNs;
  in.proposal.angular_radps = INFINITY;
  const hal::VelocityCommand ramped = supervisor_.step(in);
  EXPECT_TRUE(std::isfinite(ramped.linear_mps) && std::isfinite(ramped.angular_radps));
  EXPECT_EQ(supervisor_.stats().invalid_commands, 2u);
  const hal::VelocityCommand clamped = supervisor_.step(healthy(in.now_ns + kPeriodNs, 9.0, -9.0));
  EXPECT_EQ(clamped.linear_mps, hal::BaseLimits{}.max_linear_mps);
  EXPECT_EQ(clamped.angular_radps, -hal::BaseLimits{}.max_angular_radps);
  EXPECT_EQ(supervisor_.stats().clamped_commands, 1u);
}

// --- Every fault kind in the closed loop (lockstep) ------------------------------------

struct FaultRun {
  EpisodeOutcome outcome;
  bool moving_before = false;    // the base had a non-zero setpoint the tick before the fault
  bool all_valid = true;         // every setpoint finite and within the base's limits
  bool grew_after_stop = false;  // a setpoint's magnitude grew once in SAFE_STOP
};

FaultRun run_with_fault(const std::string& scenario, const std::string& agent, sim::FaultKind kind, double at_s,
                        double limit_s = 25.0) {
  SimEpisode run;
  EpisodeOptions options;
  options.agent = agent;
  options.params.sim.episode_limit_s = limit_s;
  options.faults.push_back({kind, static_cast<int64_t>(at_s * 1e9)});
  std::string error;
  FaultRun r;
  EXPECT_TRUE(run.setup(test::builtin_scenario(scenario), options, &error)) << error;
  EXPECT_TRUE(run.start());
  const hal::BaseLimits& limits = run.world().limits();
  double last_linear = 0.0, last_angular = 0.0;
  bool stopped = false;
  for (;;) {
    const sim::SimWorld& world = run.world();
    const double linear = world.commanded_linear_mps(), angular = world.commanded_angular_radps();
    r.all_valid &= std::isfinite(linear) && std::isfinite(angular) && linear <= limits.max_linear_mps &&
                   linear >= -limits.max_reverse_mps && std::abs(angular) <= limits.max_angular_radps;
    if (stopped && (std::abs(linear) > std::abs(last_linear) || std::abs(angular) > std::abs(last_angular)))
      r.grew_after_stop = true;
    if (std::abs(world.time_s() - (at_s - 0.05)) < 1e-6) r.moving_before = linear != 0.0 || angular != 0.0;
    last_linear = linear;
    last_angular = angular;
    if (!run.step()) break;
    // SAFE_STOP is visible in the supervisor's log; follow the setpoints from there.
    stopped = stopped || run.failsafe_state() == FailsafeState::kSafeStop;
  }
  r.outcome = run.finish();
  return r;
}

// Transition i of an outcome, for messages.
std::string transitions(const EpisodeOutcome& out) {
  std::string s;
  for (size_t i = 0; i < out.failsafe.logged(); ++i) {
    const FailsafeTransition& t = out.failsafe.log[i];
    s += std::to_string(rt::ns_to_s(t.t_ns)) + " " + failsafe_state_name(t.from) + "->" + failsafe_state_name(t.to) +
         " (" + failsafe_reason_name(t.reason) + "); ";
  }
  return s;
}

struct FaultCase {
  sim::FaultKind kind;
  std::string scenario, agent;
  double at_s;
  FailsafeReason first_reason;
  FailsafeState first_state;
  double max_detection_s;  // from the injection to the first transition
};

// gtest prints the case by this (not as bytes).
void PrintTo(const FaultCase& c, std::ostream* os) { *os << sim::fault_kind_name(c.kind) << " on " << c.agent; }

class EveryFaultKind : public ::testing::TestWithParam<FaultCase> {};

TEST_P(EveryFaultKind, IsNoticedAndTheBaseIsCommandedToZeroWithinTheRamp) {
  const FaultCase& c = GetParam();
  const FaultRun r = run_with_fault(c.scenario, c.agent, c.kind, c.at_s);
  const EpisodeOutcome& out = r.outcome;
  EXPECT_TRUE(r.moving_before) << "the fault must hit a moving robot";
  EXPECT_TRUE(r.all_valid);
  EXPECT_FALSE(r.grew_after_stop);
  ASSERT_GE(out.failsafe.transitions, 1u) << sim::fault_kind_name(c.kind);
  const FailsafeTransition& first = out.failsafe.log[0];
  EXPECT_EQ(first.reason, c.first_reason) << transitions(out);
  EXPECT_EQ(first.to, c.first_state) << transitions(out);
  ASSERT_EQ(out.faults.size(), 1u);
  const FaultRecord& f = out.faults[0];
  ASSERT_GE(f.detected_ns, 0);
  ASSERT_GE(f.zero_ns, 0) << "zero never commanded";
  EXPECT_EQ(f.detected_ns, first.t_ns);
  EXPECT_LE(rt::ns_to_s(f.detected_ns - f.at_ns), c.max_detection_s);
  // Once noticed: zero within the ramp at the base's decelerations, plus one period.
  const hal::BaseLimits limits;
  const double ramp_s = std::max(limits.max_linear_mps / limits.max_linear_accel_mps2,
                                 limits.max_angular_radps / limits.max_angular_accel_radps2);
  EXPECT_LE(rt::ns_to_s(f.zero_ns - f.detected_ns), ramp_s + 0.05 + 1e-9);
  EXPECT_EQ(out.final_command.linear_mps, 0.0);
  EXPECT_TRUE(out.base_disabled);
  // Deterministic: the same run again gives the same transitions at the same times.
  const FaultRun again = run_with_fault(c.scenario, c.agent, c.kind, c.at_s);
  ASSERT_EQ(again.outcome.failsafe.transitions, out.failsafe.transitions);
  for (size_t i = 0; i < out.failsafe.logged(); ++i) {
    EXPECT_EQ(again.outcome.failsafe.log[i].t_ns, out.failsafe.log[i].t_ns);
    EXPECT_EQ(again.outcome.failsafe.log[i].reason, out.failsafe.log[i].reason);
  }
  EXPECT_EQ(again.outcome.faults[0].zero_ns, f.zero_ns);
}

using sim::FaultKind;
INSTANTIATE_TEST_SUITE_P(
    Lockstep, EveryFaultKind,
    ::testing::Values(FaultCase{FaultKind::kOdometryFreeze, "empty_corridor", "route-follower", 5.0,
                                FailsafeReason::kOdometryStale, FailsafeState::kDegraded, 0.15 + 1e-9},
                      FaultCase{FaultKind::kCameraFreeze, "empty_corridor", "reactive", 5.0,
                                FailsafeReason::kCameraStale, FailsafeState::kDegraded, 0.25 + 1e-9},
                      FaultCase{FaultKind::kCameraNan, "empty_corridor", "reactive", 5.0, FailsafeReason::kCameraStale,
                                FailsafeState::kDegraded, 0.25 + 1e-9},
                      FaultCase{FaultKind::kWorkerThrow, "empty_corridor", "ahead", 5.0, FailsafeReason::kWorkerFault,
                                FailsafeState::kSafeStop, 6.0},
                      FaultCase{FaultKind::kWorkerThrow, "empty_corridor", "reactive", 5.0,
                                FailsafeReason::kWorkerFault, FailsafeState::kSafeStop,
                                1.5},  // the mapping thread (every 0.5 s, visible 0.1 s later)
                      FaultCase{FaultKind::kLlmHang, "empty_corridor", "ahead", 5.0,
                                FailsafeReason::kPlannerUnresponsive, FailsafeState::kDegraded, 8.0},
                      FaultCase{FaultKind::kStageOverrun, "empty_corridor", "route-follower", 5.0,
                                FailsafeReason::kRepeatedOverrun, FailsafeState::kDegraded, 0.15 + 1e-9},
                      FaultCase{FaultKind::kBaseEstop, "empty_corridor", "route-follower", 5.0,
                                FailsafeReason::kBaseEstop, FailsafeState::kSafeStop, 0.05 + 1e-9}),
    [](const ::testing::TestParamInfo<FaultCase>& param) {
      std::string name = std::string(sim::fault_kind_name(param.param.kind)) + "_" + param.param.agent;
      std::replace(name.begin(), name.end(), '-', '_');
      return name;
    });

TEST(FaultInjection, StaleInputsEscalateToALatchedSafeStop) {
  const FaultRun r = run_with_fault("empty_corridor", "route-follower", sim::FaultKind::kOdometryFreeze, 5.0);
  ASSERT_GE(r.outcome.failsafe.transitions, 2u);
  EXPECT_EQ(r.outcome.failsafe.log[1].reason, FailsafeReason::kDegradedTooLong);
  EXPECT_EQ(r.outcome.failsafe.log[1].to, FailsafeState::kSafeStop);
  EXPECT_EQ(r.outcome.failsafe.transitions, 2u);  // latched
  EXPECT_GT(r.outcome.failsafe.safe_stop_ticks, 0u);
}

TEST(FaultInjection, AnOverrunningAgentIsHeldOneTickThenRamped) {
  const FaultRun r = run_with_fault("empty_corridor", "route-follower", sim::FaultKind::kStageOverrun, 5.0);
  EXPECT_GE(r.outcome.deadline_misses, 3u);
  EXPECT_GE(r.outcome.stage_overruns, 3u);  // the schedule clock's verdict: the late commands
  EXPECT_EQ(r.outcome.failsafe.held_commands, 1u);
  EXPECT_GE(r.outcome.failsafe.late_commands, 3u);
}

TEST(FaultInjection, TheReflexFailsClosedOnStaleOdometry) {
  const FaultRun r = run_with_fault("empty_corridor", "ahead", sim::FaultKind::kOdometryFreeze, 5.0);
  EXPECT_GT(r.outcome.planner.stale_inputs_ticks, 0u);
  EXPECT_EQ(r.outcome.failsafe.log[0].reason, FailsafeReason::kOdometryStale);
}

TEST(FaultInjection, ACommandPastTheTicksDeadlineIsLateEvenWithoutABudgetMiss) {
  // No budget for the agent (never a stage miss); stage-overrun then spends 1 ms per
  // tick, past a 0.5 ms tick deadline: only the deadline makes the commands late.
  SimEpisode run;
  EpisodeOptions options;
  options.agent = "route-follower";
  options.params.sim.episode_limit_s = 8.0;
  options.params.stage_budget_ns[static_cast<size_t>(Task::kAgent)] = 0;
  options.params.tick_deadline_ns = kMs / 2;
  options.faults.push_back({sim::FaultKind::kStageOverrun, 5'000 * kMs});
  ASSERT_TRUE(run.setup(test::builtin_scenario("empty_corridor"), options));
  const EpisodeOutcome out = run.run();
  for (const StageTiming& stage : out.stages) {
    if (std::string(stage.name) == "agent") {
      EXPECT_EQ(stage.misses, 0u);  // no budget: never a miss
    }
  }
  EXPECT_EQ(out.stage_overruns, 0u);
  EXPECT_GT(out.failsafe.late_commands, 0u);
  ASSERT_GE(out.failsafe.transitions, 1u);
  EXPECT_EQ(out.failsafe.log[0].reason, FailsafeReason::kRepeatedOverrun);
  EXPECT_EQ(out.failsafe.log[0].t_ns, 5'100 * kMs);  // the third late tick
}

TEST(StaleAnswers, AnswersOlderThanTheLimitAreNeverExecuted) {
  // The Brain answers 1.5 s after its context (modelled); with a 1 s limit every answer
  // is too old: none is executed, each rejection is counted, the robot never moves.
  SimEpisode run;
  EpisodeOptions options;
  options.agent = "ahead";
  options.params.sim.episode_limit_s = 20.0;
  options.params.controller.max_answer_age_ns = 1'000 * kMs;
  std::string error;
  ASSERT_TRUE(run.setup(test::builtin_scenario("empty_corridor"), options, &error)) << error;
  const EpisodeOutcome out = run.run();
  EXPECT_GT(out.planner.brain_answers, 2u);
  EXPECT_EQ(out.planner.stale_answers, out.planner.brain_answers);
  EXPECT_EQ(out.planner.plans_selected, 0u);
  EXPECT_LT(out.metrics.path_length_m, 0.01);
  // At 2 s the same answers are young enough.
  SimEpisode ok;
  options.params.controller.max_answer_age_ns = 2'000 * kMs;
  ASSERT_TRUE(ok.setup(test::builtin_scenario("empty_corridor"), options, &error)) << error;
  const EpisodeOutcome fine = ok.run();
  EXPECT_EQ(fine.planner.stale_answers, 0u);
  EXPECT_GT(fine.planner.plans_selected, 0u);
}

TEST(FaultInjection, AFaultTheAgentCannotHaveIsAnError) {
  SimEpisode run;
  EpisodeOptions options;
  options.agent = "route-follower";
  options.faults.push_back({sim::FaultKind::kLlmHang, 0});
  std::string error;
  EXPECT_FALSE(run.setup(test::builtin_scenario("doorway"), options, &error));
  EXPECT_NE(error.find("llm-hang"), std::string::npos) << error;
}

TEST(FaultInjection, ParsesKindAtSeconds) {
  sim::FaultInjection f;
  std::string error;
  ASSERT_TRUE(sim::parse_fault_injection("camera-nan@12.5", f, error)) << error;
  EXPECT_EQ(f.kind, sim::FaultKind::kCameraNan);
  EXPECT_EQ(f.at_ns, 12'500'000'000);
  for (const char* bad : {"camera-nan", "camera@1", "camera-nan@", "camera-nan@-1", "camera-nan@1x", "@3"}) {
    EXPECT_FALSE(sim::parse_fault_injection(bad, f, error)) << bad;
    EXPECT_FALSE(error.empty());
  }
}

}  // namespace
}  // namespace ahead::firmware
