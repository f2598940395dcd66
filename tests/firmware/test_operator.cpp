// Operator commands and telemetry without DDS: the reader thread's check, what the loop
// does with each command, the supervisor's e-stop and hold, and the operator and
// telemetry stages in a lockstep episode (the rings as the DDS bridge would see them).
#include <gtest/gtest.h>

#include <atomic>
#include <memory>
#include <string>
#include <thread>

#include "firmware_like/failsafe.hpp"
#include "firmware_like/operator_commands.hpp"
#include "firmware_like/sim_episode.hpp"
#include "firmware_like/telemetry.hpp"
#include "tests/support/builtin_scenario.hpp"
#include "tests/support/episode_heap_ops.hpp"

namespace ahead::firmware {
namespace {

constexpr uint32_t kDomain = 7;
uint8_t code(CommandCode c) { return static_cast<uint8_t>(c); }

TEST(OperatorCommands, CheckRefusesEachMalformedSampleWithItsReason) {
  const std::string long_text(OperatorCommand::kMaxInstructionBytes + 1, 'a');
  const std::string max_text(OperatorCommand::kMaxInstructionBytes, 'a');
  EXPECT_EQ(check_command(0, kDomain, "", true, kDomain), CommandResult::kMalformed);
  EXPECT_EQ(check_command(6, kDomain, "", true, kDomain), CommandResult::kMalformed);
  EXPECT_EQ(check_command(code(CommandCode::kInstruction), kDomain, "", true, kDomain), CommandResult::kMalformed);
  EXPECT_EQ(check_command(code(CommandCode::kStart), kDomain, "go", true, kDomain), CommandResult::kMalformed);
  EXPECT_EQ(check_command(code(CommandCode::kInstruction), kDomain, long_text, true, kDomain), CommandResult::kTooLong);
  EXPECT_EQ(check_command(code(CommandCode::kInstruction), kDomain, max_text, true, kDomain), CommandResult::kAccepted);
  EXPECT_EQ(check_command(code(CommandCode::kEstop), kDomain + 1, "", true, kDomain), CommandResult::kWrongDomain);
  // Without DDS Security only an e-stop passes.
  EXPECT_EQ(check_command(code(CommandCode::kEstop), kDomain, "", false, kDomain), CommandResult::kAccepted);
  for (CommandCode c : {CommandCode::kStart, CommandCode::kStop, CommandCode::kClearFaults})
    EXPECT_EQ(check_command(code(c), kDomain, "", false, kDomain), CommandResult::kInsecure)
        << command_code_name(code(c));
  EXPECT_EQ(check_command(code(CommandCode::kInstruction), kDomain, "go", false, kDomain), CommandResult::kInsecure);
  for (CommandCode c : {CommandCode::kStart, CommandCode::kStop, CommandCode::kEstop, CommandCode::kClearFaults})
    EXPECT_EQ(check_command(code(c), kDomain, "", true, kDomain), CommandResult::kAccepted)
        << command_code_name(code(c));
}

OperatorCommand command(uint32_t seq, CommandCode c, CommandResult verdict = CommandResult::kAccepted,
                        const char* text = "") {
  OperatorCommand out;
  out.seq = seq;
  out.code = code(c);
  out.verdict = verdict;
  out.text.assign(text);
  return out;
}

TEST(OperatorCommands, EstopLatchesUntilClearFaultsStopHoldsUntilStart) {
  OperatorState s;
  apply_command(command(1, CommandCode::kEstop), true, s);
  EXPECT_TRUE(s.estop);
  apply_command(command(2, CommandCode::kStart), true, s);
  EXPECT_TRUE(s.estop) << "start does not release an e-stop";
  begin_tick(s);
  apply_command(command(3, CommandCode::kClearFaults), true, s);
  EXPECT_FALSE(s.estop);
  EXPECT_TRUE(s.clear_requested);
  begin_tick(s);
  EXPECT_FALSE(s.clear_requested) << "a one-tick request";
  apply_command(command(4, CommandCode::kStop), true, s);
  EXPECT_TRUE(s.hold);
  apply_command(command(5, CommandCode::kStart), true, s);
  EXPECT_FALSE(s.hold);
  EXPECT_EQ(s.accepted, 5u);
  EXPECT_EQ(s.rejected, 0u);
  EXPECT_EQ(s.last_seq, 5u);
  EXPECT_EQ(s.last_result, CommandResult::kAccepted);
}

TEST(OperatorCommands, RefusedCommandsChangeNothingButAreCountedAndAcknowledged) {
  OperatorState s;
  apply_command(command(9, CommandCode::kStop, CommandResult::kInsecure), true, s);
  EXPECT_FALSE(s.hold);
  EXPECT_EQ(s.rejected, 1u);
  EXPECT_EQ(s.last_seq, 9u);
  EXPECT_EQ(s.last_result, CommandResult::kInsecure);
  // An instruction to an agent without a Brain.
  apply_command(command(10, CommandCode::kInstruction, CommandResult::kAccepted, "go to the kitchen"), false, s);
  EXPECT_FALSE(s.instruction_changed);
  EXPECT_EQ(s.last_result, CommandResult::kUnsupported);
  apply_command(command(11, CommandCode::kInstruction, CommandResult::kAccepted, "go to the kitchen"), true, s);
  EXPECT_TRUE(s.instruction_changed);
  EXPECT_EQ(s.instruction.view(), "go to the kitchen");
  EXPECT_EQ(s.rejected, 2u);
  EXPECT_EQ(s.accepted, 1u);
}

FailsafeInputs nominal_inputs(int64_t now_ns) {
  FailsafeInputs in;
  in.now_ns = now_ns;
  in.odometry_stamp_ns = now_ns;
  in.base.state = hal::BaseState::kEnabled;
  in.proposal.linear_mps = 0.5;
  return in;
}

TEST(FailsafeOperator, EstopIsSafeStopAtOnceLatchedUntilClearedAndRampsToZero) {
  FailsafeSupervisor s;
  hal::BaseLimits limits;
  s.configure(FailsafeParams{}, limits);
  int64_t t = 0;
  EXPECT_EQ(s.step(nominal_inputs(t)).linear_mps, 0.5);
  FailsafeInputs in = nominal_inputs(t += 50'000'000);
  in.operator_estop = true;
  const hal::VelocityCommand first = s.step(in);
  EXPECT_EQ(s.state(), FailsafeState::kSafeStop);
  EXPECT_EQ(s.stats().last.reason, FailsafeReason::kOperatorEstop);
  EXPECT_STREQ(failsafe_reason_name(s.stats().last.reason), "operator_estop");
  EXPECT_LT(first.linear_mps, 0.5) << "ramping down from the first tick";
  double v = first.linear_mps;
  for (int i = 0; i < 20; ++i) v = s.step(in).linear_mps;
  EXPECT_EQ(v, 0.0);
  // Released e-stop, still SAFE_STOP (latched) until cleared.
  in.operator_estop = false;
  EXPECT_EQ(s.step(in).linear_mps, 0.0);
  EXPECT_EQ(s.state(), FailsafeState::kSafeStop);
  s.clear(in.now_ns);
  EXPECT_EQ(s.state(), FailsafeState::kNominal);
  EXPECT_GT(s.step(nominal_inputs(t += 50'000'000)).linear_mps, 0.0);
}

TEST(FailsafeOperator, HoldRampsToZeroInNominalAndIsCounted) {
  FailsafeSupervisor s;
  s.configure(FailsafeParams{}, hal::BaseLimits{});
  int64_t t = 0;
  (void)s.step(nominal_inputs(t));
  FailsafeInputs in = nominal_inputs(t);
  in.operator_hold = true;
  double v = 1.0;
  for (int i = 0; i < 20; ++i) {
    in.now_ns = in.odometry_stamp_ns = t += 50'000'000;
    v = s.step(in).linear_mps;
  }
  EXPECT_EQ(v, 0.0);
  EXPECT_EQ(s.state(), FailsafeState::kNominal) << "a hold is not a fault";
  EXPECT_EQ(s.stats().operator_hold_ticks, 20u);
  EXPECT_EQ(s.step(nominal_inputs(t += 50'000'000)).linear_mps, 0.5) << "released";
}

// The loop with the operator and telemetry stages, lockstep; commands pushed into the
// inbox as the DDS reader thread would.
struct LinkedEpisode {
  TelemetryRing telemetry;
  DecisionRing decisions;
  OperatorInbox inbox;
  OperatorLink link{&telemetry, &decisions, &inbox, 100'000'000, false};
  SimEpisode run;
  void setup(const std::string& scenario, const std::string& agent = "ahead") {
    EpisodeOptions options;
    options.agent = agent;
    options.operator_link = &link;
    std::string error;
    ASSERT_TRUE(run.setup(test::builtin_scenario(scenario), options, &error)) << error;
    ASSERT_TRUE(run.start());
  }
};

TEST(OperatorLoop, EstopReachesTheSupervisorInTheTickItIsTakenAndTelemetryAcknowledgesIt) {
  auto e = std::make_unique<LinkedEpisode>();
  e->setup("circle_crossing");
  TelemetryRecord r;
  for (int i = 0; i < 40; ++i) ASSERT_TRUE(e->run.step());
  while (e->telemetry.try_pop(r)) {
  }
  ASSERT_EQ(e->run.failsafe_state(), FailsafeState::kNominal);
  ASSERT_TRUE(e->inbox.try_push(command(77, CommandCode::kEstop)));
  const uint64_t tick = e->run.executive().next_tick();
  const int64_t release_ns = e->run.executive().next_release_ns();
  ASSERT_TRUE(e->run.step());
  EXPECT_EQ(e->run.failsafe_state(), FailsafeState::kSafeStop) << "the tick that took the command";
  int ticks_to_zero = 1;
  TelemetryRecord last;
  while (ticks_to_zero < 40) {
    ASSERT_TRUE(e->run.step());
    while (e->telemetry.try_pop(r)) last = r;
    if (last.tick > tick && last.command.linear_mps == 0.0 && last.command.angular_radps == 0.0) break;
    ++ticks_to_zero;
  }
  EXPECT_LE(ticks_to_zero, 20) << "ramped to zero at the base's deceleration";
  EXPECT_EQ(last.failsafe_state, FailsafeState::kSafeStop);
  EXPECT_EQ(last.last_transition.reason, FailsafeReason::kOperatorEstop);
  EXPECT_EQ(last.last_transition.t_ns, release_ns);
  EXPECT_TRUE(last.operator_estop);
  EXPECT_EQ(last.last_command_seq, 77u);
  EXPECT_EQ(last.last_command_result, CommandResult::kAccepted);
  EXPECT_EQ(last.commands_accepted, 1u);
  // Refused by the reader (no security): counted, acknowledged, no effect.
  ASSERT_TRUE(e->inbox.try_push(command(78, CommandCode::kClearFaults, CommandResult::kInsecure)));
  for (int i = 0; i < 4; ++i) ASSERT_TRUE(e->run.step());
  while (e->telemetry.try_pop(r)) last = r;
  EXPECT_EQ(last.last_command_seq, 78u);
  EXPECT_EQ(last.last_command_result, CommandResult::kInsecure);
  EXPECT_EQ(last.commands_rejected, 1u);
  EXPECT_EQ(e->run.failsafe_state(), FailsafeState::kSafeStop);
  // Cleared.
  ASSERT_TRUE(e->inbox.try_push(command(79, CommandCode::kClearFaults)));
  ASSERT_TRUE(e->run.step());
  EXPECT_EQ(e->run.failsafe_state(), FailsafeState::kNominal);
  const EpisodeOutcome out = e->run.finish();
  EXPECT_EQ(out.failsafe.log[0].reason, FailsafeReason::kOperatorEstop);
  EXPECT_EQ(out.failsafe.log[1].reason, FailsafeReason::kCleared);
}

TEST(OperatorLoop, TelemetryAtItsPeriodAndOneDecisionRecordPerPlan) {
  auto e = std::make_unique<LinkedEpisode>();
  e->setup("circle_crossing");
  TelemetryRecord r;
  DecisionRecord d;
  int records = 0, decisions = 0;
  int64_t previous_ns = -1;
  uint64_t previous_context = 0, previous_plans = 0;
  int ticks_with_a_new_plan = 0;
  int explained = 0;  // plans with the Brain's reason  // a handover and a selection in one tick are one record
  for (int i = 0; i < 200 && e->run.step(); ++i) {
    const planning::ControllerStats& c = e->run.controller()->stats();
    ticks_with_a_new_plan += c.plans_selected + c.handovers != previous_plans;
    previous_plans = c.plans_selected + c.handovers;
    while (e->telemetry.try_pop(r)) {
      if (previous_ns >= 0) {
        EXPECT_EQ(r.stamp_ns - previous_ns, 100'000'000) << "10 Hz on the loop's clock";
      }
      previous_ns = r.stamp_ns;
      ++records;
      EXPECT_GT(r.stage_count, 10u);
      EXPECT_STREQ(r.stage_names[r.stage_count - 1], "telemetry");
    }
    while (e->decisions.try_pop(d)) {
      ++decisions;
      EXPECT_GE(d.context_id, previous_context);
      previous_context = d.context_id;
      EXPECT_GT(d.options.size(), 0u);
      EXPECT_GE(d.stamp_ns, d.context_stamp_ns);
      EXPECT_GT(d.script.size(), 0u);
      if (d.brain_reason.context_id != 0) {
        EXPECT_EQ(d.brain_reason.context_id, d.brain.context_id);
        explained += !d.brain_reason.text.empty();
      }
    }
  }
  EXPECT_EQ(records, 100) << "200 ticks of 50 ms";
  const EpisodeOutcome out = e->run.finish();
  EXPECT_GT(decisions, 0);
  EXPECT_EQ(decisions, ticks_with_a_new_plan);
  EXPECT_GT(explained, 0);
  EXPECT_LE(static_cast<uint64_t>(decisions), out.planner.plans_selected + out.planner.handovers);
  EXPECT_EQ(e->telemetry.dropped(), 0u);
}

TEST(OperatorLoop, StopHoldsTheRobotStillUntilStart) {
  auto e = std::make_unique<LinkedEpisode>();
  e->setup("circle_crossing", "route-follower");
  for (int i = 0; i < 20; ++i) ASSERT_TRUE(e->run.step());
  ASSERT_TRUE(e->inbox.try_push(command(1, CommandCode::kStop)));
  for (int i = 0; i < 30; ++i) ASSERT_TRUE(e->run.step());
  const hal::Pose2D held = e->run.world().robot_pose();
  for (int i = 0; i < 20; ++i) ASSERT_TRUE(e->run.step());
  EXPECT_EQ(e->run.world().robot_pose().x_m, held.x_m);
  EXPECT_EQ(e->run.world().robot_pose().y_m, held.y_m);
  ASSERT_TRUE(e->inbox.try_push(command(2, CommandCode::kStart)));
  for (int i = 0; i < 20; ++i) ASSERT_TRUE(e->run.step());
  EXPECT_NE(e->run.world().robot_pose().x_m, held.x_m) << "moving again";
  const EpisodeOutcome out = e->run.finish();
  EXPECT_GE(out.failsafe.operator_hold_ticks, 50u);
  EXPECT_EQ(out.failsafe.transitions, 0u);
}

TEST(OperatorLoop, LoopAllocatesNothingWithTheOperatorAndTelemetryStages) {
  if (!test::allocation_counting_supported()) GTEST_SKIP() << "allocation counting needs the plain allocator";
  TelemetryRing telemetry;
  DecisionRing decisions;
  OperatorInbox inbox;
  OperatorLink link{&telemetry, &decisions, &inbox, 100'000'000, false};
  // A thread as the bridge's: it empties the rings and, once the counting has started
  // (after the 20 warm-up ticks: 10 telemetry records), hands over one command of each
  // kind, an instruction among them.
  std::atomic<bool> stop{false};
  std::atomic<int> handed{0};
  std::thread bridge([&] {
    TelemetryRecord r;
    auto d = std::make_unique<DecisionRecord>();
    int records = 0;
    const CommandCode codes[] = {CommandCode::kStop,  CommandCode::kStart,       CommandCode::kInstruction,
                                 CommandCode::kEstop, CommandCode::kClearFaults, CommandCode::kStart};
    while (!stop.load()) {
      while (telemetry.try_pop(r)) ++records;
      while (decisions.try_pop(*d)) {
      }
      const int next = handed.load();
      if (records >= 12 + 4 * next && next < 6) {
        const CommandCode c = codes[next];
        ASSERT_TRUE(inbox.try_push(command(static_cast<uint32_t>(next + 1), c, CommandResult::kAccepted,
                                           c == CommandCode::kInstruction ? "wait by the door" : "")));
        handed.store(next + 1);
      }
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  });
  EpisodeOptions options;
  options.agent = "ahead";
  options.operator_link = &link;
  const test::EpisodeHeapOps counted = test::count_episode_heap_ops(test::builtin_scenario("doorway"), options);
  stop = true;
  bridge.join();
  EXPECT_EQ(handed.load(), 6) << "every command handed over while counting";
  EXPECT_GT(counted.counted_ticks, 200);
  EXPECT_EQ(counted.ops.allocations, 0u);
  EXPECT_EQ(counted.ops.frees, 0u);
  EXPECT_GE(counted.outcome.failsafe.transitions, 2u) << "the e-stop and the clear were applied";
}

}  // namespace
}  // namespace ahead::firmware
