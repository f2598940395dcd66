// The RT side of the planner that can run without a simulator: the motion executor
// (script -> velocity setpoints within the base's limits, driven here on an ideal
// unicycle), the path follower (the "without Cerebellum" ablation) and the safety
// reflex (people inside the swept disc over the next 0.5 s -> hold).
//
// The HierarchicalController itself reads perception's outputs, whose paths only come
// out of its stages run on camera frames; it is exercised by the closed-loop tests on
// the simulated HAL, not here.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <numbers>
#include <vector>

#include "planning/motion_executor.hpp"
#include "planning/path_follower.hpp"
#include "planning/safety_reflex.hpp"
#include "tests/perception/perception_test_scenes.hpp"
#include "tests/planning/planning_fixtures.hpp"

namespace ahead::planning {
namespace {

constexpr double kDt = 0.05;  // the loop period (20 Hz)

Script script_of(std::initializer_list<Primitive> primitives) {
  Script s;
  for (const Primitive& p : primitives) s.push_back(p);
  return s;
}

// An ideal unicycle base: integrates the command exactly as given.
struct Unicycle {
  hal::OdometrySample odometry;
  explicit Unicycle(const hal::Pose2D& pose = {}) { odometry.pose = pose; }
  void apply(const hal::VelocityCommand& cmd, double dt = kDt) {
    odometry.pose.yaw_rad = hal::wrap_angle(odometry.pose.yaw_rad + cmd.angular_radps * dt);
    odometry.pose.x_m += cmd.linear_mps * dt * std::cos(odometry.pose.yaw_rad);
    odometry.pose.y_m += cmd.linear_mps * dt * std::sin(odometry.pose.yaw_rad);
    odometry.linear_mps = cmd.linear_mps;
    odometry.angular_radps = cmd.angular_radps;
    odometry.stamp_ns += static_cast<int64_t>(dt * 1e9);
  }
};

struct RunResult {
  MotionExecutor::Output last;
  std::vector<hal::VelocityCommand> commands;
  double time_s = 0.0;
  bool finished = false;
};

// Steps the executor until it is done (or max_s); hold(t) says whether the reflex holds.
RunResult run(MotionExecutor& executor, Unicycle& base, double max_s, const std::function<bool(double)>& hold = {},
              bool base_moves = true) {
  RunResult r;
  for (; r.time_s < max_s; r.time_s += kDt) {
    const bool held = hold && hold(r.time_s);
    r.last = executor.step(base.odometry, kDt, held);
    r.commands.push_back(r.last.command);
    if (r.last.done) {
      r.finished = true;
      break;
    }
    if (base_moves) base.apply(r.last.command);
  }
  return r;
}

void expect_within_limits(const std::vector<hal::VelocityCommand>& commands, const hal::BaseLimits& limits) {
  for (size_t i = 0; i < commands.size(); ++i) {
    EXPECT_LE(commands[i].linear_mps, limits.max_linear_mps + 1e-12) << "tick " << i;
    EXPECT_GE(commands[i].linear_mps, -limits.max_reverse_mps - 1e-12) << "tick " << i;
    EXPECT_LE(std::abs(commands[i].angular_radps), limits.max_angular_radps + 1e-12) << "tick " << i;
  }
}

// ---------------------------------------------------------------------------------
// MotionExecutor.

TEST(MotionExecutor, ForwardCoversItsDistanceStraightWithinTheLimits) {
  const hal::BaseLimits limits;
  for (float metres : {0.25f, 0.5f, 1.0f}) {
    MotionExecutor executor({}, limits);
    Unicycle base;
    executor.start(script_of({{Action::kForward, metres}}), base.odometry.pose, base.odometry);
    ASSERT_TRUE(executor.active());
    const RunResult r = run(executor, base, 10.0);
    ASSERT_TRUE(r.finished) << metres;
    EXPECT_FALSE(r.last.blocked);
    EXPECT_FALSE(r.last.stop_episode);
    EXPECT_NEAR(base.odometry.pose.x_m, metres, 0.04) << metres;
    EXPECT_NEAR(base.odometry.pose.y_m, 0.0, 1e-9);
    EXPECT_LE(r.time_s, 1.5 * metres / ExecutorParams{}.cruise_mps + 0.5) << metres;  // near the nominal time
    expect_within_limits(r.commands, limits);
    EXPECT_FALSE(executor.active());
  }
}

TEST(MotionExecutor, TurnsReachTheirAngleInPlace) {
  const hal::BaseLimits limits;
  struct Case {
    Action action;
    float deg;
  };
  for (const Case& c : {Case{Action::kTurnLeft, 90}, Case{Action::kTurnRight, 45}, Case{Action::kTurnLeft, 15},
                        Case{Action::kTurnRight, 180}}) {
    MotionExecutor executor({}, limits);
    Unicycle base({1.0, 2.0, 0.3});
    executor.start(script_of({{c.action, c.deg}}), base.odometry.pose, base.odometry);
    const RunResult r = run(executor, base, 10.0);
    ASSERT_TRUE(r.finished) << c.deg;
    EXPECT_FALSE(r.last.blocked);
    const double expected =
        hal::wrap_angle(0.3 + (c.action == Action::kTurnLeft ? 1 : -1) * c.deg * std::numbers::pi / 180.0);
    EXPECT_NEAR(hal::wrap_angle(base.odometry.pose.yaw_rad - expected), 0.0, ExecutorParams{}.turn_tolerance_rad)
        << action_name(c.action) << "(" << c.deg << ")";
    EXPECT_DOUBLE_EQ(base.odometry.pose.x_m, 1.0);  // in place
    EXPECT_DOUBLE_EQ(base.odometry.pose.y_m, 2.0);
    for (const hal::VelocityCommand& cmd : r.commands) {
      EXPECT_EQ(cmd.linear_mps, 0.0);
      EXPECT_LE(std::abs(cmd.angular_radps), ExecutorParams{}.turn_radps + 1e-12);
      // (180 deg ends at the same heading either way; the executor may take either.)
      if (cmd.angular_radps != 0.0 && c.deg < 180) {
        EXPECT_EQ(cmd.angular_radps > 0, c.action == Action::kTurnLeft) << action_name(c.action) << "(" << c.deg << ")";
      }
    }
    expect_within_limits(r.commands, limits);
  }
}

TEST(MotionExecutor, WaitStandsStillForItsDuration) {
  MotionExecutor executor;
  Unicycle base;
  executor.start(script_of({{Action::kWait, 1.0f}}), base.odometry.pose, base.odometry);
  const RunResult r = run(executor, base, 5.0);
  ASSERT_TRUE(r.finished);
  EXPECT_FALSE(r.last.blocked);
  EXPECT_GE(r.time_s, 1.0 - 1e-9);
  EXPECT_LE(r.time_s, 1.0 + 2 * kDt);
  for (const hal::VelocityCommand& cmd : r.commands) {
    EXPECT_EQ(cmd.linear_mps, 0.0);
    EXPECT_EQ(cmd.angular_radps, 0.0);
  }
}

TEST(MotionExecutor, StopEndsTheEpisode) {
  MotionExecutor executor;
  Unicycle base;
  executor.start(script_of({{Action::kWait, 0.25f}, {Action::kStop, 0}}), base.odometry.pose, base.odometry);
  const RunResult r = run(executor, base, 5.0);
  ASSERT_TRUE(r.finished);
  EXPECT_TRUE(r.last.stop_episode);
  EXPECT_TRUE(r.last.command.stop_episode);
  EXPECT_EQ(r.last.command.linear_mps, 0.0);
  EXPECT_NEAR(r.time_s, 0.25, 2 * kDt);
  for (size_t i = 0; i + 1 < r.commands.size(); ++i) EXPECT_FALSE(r.commands[i].stop_episode);
}

TEST(MotionExecutor, AScriptOfSeveralPrimitivesEndsAtItsDeadReckonedPose) {
  const hal::BaseLimits limits;
  MotionExecutor executor({}, limits);
  Unicycle base;
  executor.start(script_of({{Action::kForward, 0.5f},
                            {Action::kTurnLeft, 90},
                            {Action::kForward, 0.5f},
                            {Action::kWait, 0.5f},
                            {Action::kTurnRight, 45}}),
                 base.odometry.pose, base.odometry);
  std::vector<size_t> indices;
  RunResult r;
  for (; r.time_s < 20.0; r.time_s += kDt) {
    indices.push_back(executor.primitive_index());
    r.last = executor.step(base.odometry, kDt, false);
    r.commands.push_back(r.last.command);
    if (r.last.done) break;
    base.apply(r.last.command);
  }
  ASSERT_TRUE(r.last.done);
  EXPECT_FALSE(r.last.blocked);
  EXPECT_NEAR(base.odometry.pose.x_m, 0.5, 0.06);
  EXPECT_NEAR(base.odometry.pose.y_m, 0.5, 0.06);
  EXPECT_NEAR(hal::wrap_angle(base.odometry.pose.yaw_rad - std::numbers::pi / 4), 0.0, 0.05);
  for (size_t i = 1; i < indices.size(); ++i) EXPECT_GE(indices[i], indices[i - 1]);  // primitives in order
  EXPECT_EQ(indices.back(), 4u);
  expect_within_limits(r.commands, limits);
}

TEST(MotionExecutor, SetpointsRespectABaseSlowerThanTheExecutor) {
  hal::BaseLimits slow;
  slow.max_linear_mps = 0.3;
  slow.max_angular_radps = 0.5;
  MotionExecutor executor({}, slow);  // cruise 0.5 m/s, turn 1 rad/s
  Unicycle base;
  executor.start(script_of({{Action::kForward, 1.0f}, {Action::kTurnLeft, 90}, {Action::kForward, 0.5f}}),
                 base.odometry.pose, base.odometry);
  const RunResult r = run(executor, base, 30.0);
  ASSERT_TRUE(r.finished);
  EXPECT_FALSE(r.last.blocked);
  expect_within_limits(r.commands, slow);
  double fastest = 0.0;
  for (const auto& c : r.commands) fastest = std::max(fastest, c.linear_mps);
  EXPECT_NEAR(fastest, 0.3, 1e-9);  // the limit, not the executor's cruise speed
  EXPECT_NEAR(base.odometry.pose.x_m, 1.0, 0.06);
  EXPECT_NEAR(base.odometry.pose.y_m, 0.5, 0.06);
}

TEST(MotionExecutor, PrimitivesAreTargetsFromTheScriptsOriginNotFromWhereTheRobotStarts) {
  // Written for the origin; the robot has crept 0.3 m on before the script arrived.
  MotionExecutor executor;
  Unicycle base({0.3, 0.0, 0.0});
  executor.start(script_of({{Action::kForward, 1.0f}, {Action::kTurnLeft, 90}}), hal::Pose2D{0.0, 0.0, 0.0},
                 base.odometry);
  const RunResult r = run(executor, base, 10.0);
  ASSERT_TRUE(r.finished);
  EXPECT_NEAR(base.odometry.pose.x_m, 1.0, 0.04);
  EXPECT_NEAR(hal::wrap_angle(base.odometry.pose.yaw_rad - std::numbers::pi / 2), 0.0, 0.05);
}

TEST(MotionExecutor, AHoldGivesZeroVelocityAndPausesTheTimeout) {
  MotionExecutor executor;
  Unicycle base;
  executor.start(script_of({{Action::kForward, 0.25f}}), base.odometry.pose, base.odometry);
  // Held for 5 s: far past the primitive's timeout (max(2 s, 3 x 0.5 s)) were it running.
  const RunResult r = run(executor, base, 8.0, [](double t) { return t < 5.0; });
  ASSERT_TRUE(r.finished);
  EXPECT_FALSE(r.last.blocked);
  EXPECT_GT(r.time_s, 5.0);
  for (size_t i = 0; i < r.commands.size() && i * kDt < 5.0 - 1e-9; ++i) {
    EXPECT_EQ(r.commands[i].linear_mps, 0.0) << i;
    EXPECT_EQ(r.commands[i].angular_radps, 0.0) << i;
  }
  EXPECT_NEAR(base.odometry.pose.x_m, 0.25, 0.04);
}

TEST(MotionExecutor, AHeldWaitStillCountsDown) {
  MotionExecutor executor;
  Unicycle base;
  executor.start(script_of({{Action::kWait, 1.0f}}), base.odometry.pose, base.odometry);
  const RunResult r = run(executor, base, 5.0, [](double) { return true; });
  ASSERT_TRUE(r.finished);
  EXPECT_LE(r.time_s, 1.0 + 2 * kDt);
}

TEST(MotionExecutor, APrimitiveThatCannotProgressIsAbandonedAsBlocked) {
  const ExecutorParams params;
  MotionExecutor executor(params);
  Unicycle base;
  executor.start(script_of({{Action::kForward, 0.5f}, {Action::kWait, 1.0f}}), base.odometry.pose, base.odometry);
  const RunResult r = run(executor, base, 10.0, {}, /*base_moves=*/false);  // the way is blocked
  ASSERT_TRUE(r.finished);
  EXPECT_TRUE(r.last.blocked);
  const double timeout = std::max(params.min_timeout_s, params.timeout_factor * 0.5 / params.cruise_mps);
  EXPECT_GE(r.time_s, timeout - 1e-9);
  EXPECT_LE(r.time_s, timeout + 2 * kDt);
  EXPECT_FALSE(executor.active());
}

TEST(MotionExecutor, IntendedIsTheNextSetpointWithoutSideEffects) {
  MotionExecutor executor;
  Unicycle base;
  EXPECT_EQ(executor.intended(base.odometry).linear_mps, 0.0);  // inactive: nothing
  executor.start(script_of({{Action::kForward, 1.0f}}), base.odometry.pose, base.odometry);
  for (int i = 0; i < 10; ++i) {
    const hal::VelocityCommand want = executor.intended(base.odometry);
    const hal::VelocityCommand again = executor.intended(base.odometry);
    EXPECT_EQ(want.linear_mps, again.linear_mps);
    const MotionExecutor::Output out = executor.step(base.odometry, kDt, false);
    EXPECT_EQ(out.command.linear_mps, want.linear_mps) << i;
    EXPECT_EQ(out.command.angular_radps, want.angular_radps) << i;
    base.apply(out.command);
  }
  EXPECT_GT(executor.intended(base.odometry).linear_mps, 0.0);
}

// The reflex must judge the primitive that really runs: when a WAIT ends, the next
// FORWARD's setpoint is what advance() leaves for intended() and command().
TEST(MotionExecutor, AfterAdvanceIntendedIsThePrimitiveThatRunsThisTick) {
  MotionExecutor executor;
  Unicycle base;
  executor.start(script_of({{Action::kWait, 0.25f}, {Action::kForward, 0.5f}}), base.odometry.pose, base.odometry);
  for (int i = 0; i < 5; ++i) {  // 0.25 s of waiting
    ASSERT_FALSE(executor.advance(base.odometry).done);
    EXPECT_EQ(executor.intended(base.odometry).linear_mps, 0.0);
    executor.command(base.odometry, kDt, false);
  }
  ASSERT_FALSE(executor.advance(base.odometry).done);
  ASSERT_EQ(executor.current()->action, Action::kForward);
  const hal::VelocityCommand intended = executor.intended(base.odometry);
  EXPECT_GT(intended.linear_mps, 0.0);
  EXPECT_EQ(executor.command(base.odometry, kDt, false).command.linear_mps, intended.linear_mps);
  EXPECT_EQ(executor.command(base.odometry, kDt, true).command.linear_mps, 0.0);  // held
}

TEST(MotionExecutor, AnEmptyScriptIsDoneAtOnce) {
  MotionExecutor executor;
  Unicycle base;
  executor.start(Script{}, base.odometry.pose, base.odometry);
  EXPECT_FALSE(executor.active());
  const MotionExecutor::Output out = executor.step(base.odometry, kDt, false);
  EXPECT_TRUE(out.done);
  EXPECT_FALSE(out.blocked);
  EXPECT_EQ(out.command.linear_mps, 0.0);
}

// ---------------------------------------------------------------------------------
// PathFollower.

TEST(PathFollower, FollowsThePathToItsEndWithinTheLimits) {
  const hal::BaseLimits limits;
  PathFollower follower({}, limits);
  Unicycle base;
  follower.start(test::path_through({}, {{1.5, 0.0}, {1.5, 1.5}}));
  std::vector<hal::VelocityCommand> commands;
  bool done = false, blocked = false;
  double t = 0.0;
  for (; t < 20.0 && !done; t += kDt) {
    const hal::VelocityCommand cmd = follower.step(base.odometry, kDt, done, blocked);
    commands.push_back(cmd);
    base.apply(cmd);
  }
  ASSERT_TRUE(done);
  EXPECT_FALSE(blocked);
  EXPECT_LT(std::hypot(base.odometry.pose.x_m - 1.5, base.odometry.pose.y_m - 1.5),
            PathFollowerParams{}.reached_m + 0.05);
  expect_within_limits(commands, limits);
  EXPECT_FALSE(follower.active());
}

TEST(PathFollower, TimesOutAsBlockedWhenTheRobotCannotMove) {
  PathFollowerParams params;
  PathFollower follower(params);
  Unicycle base;
  follower.start(test::straight_path({}, 0.0, 2.0));
  bool done = false, blocked = false;
  double t = 0.0;
  for (; t < 30.0 && !done; t += kDt) follower.step(base.odometry, kDt, done, blocked);
  EXPECT_TRUE(done);
  EXPECT_TRUE(blocked);
  EXPECT_NEAR(t, params.timeout_s, 2 * kDt);
}

// ---------------------------------------------------------------------------------
// SafetyReflex.

class Reflex : public ::testing::Test {
 protected:
  bool stops(const hal::VelocityCommand& cmd, const hal::Pose2D& pose = {}) const {
    return reflex_.should_stop(*sogm_, tracks_, detections_, pose, cmd);
  }
  static hal::VelocityCommand drive(double v, double w = 0.0) {
    hal::VelocityCommand c;
    c.linear_mps = v;
    c.angular_radps = w;
    return c;
  }
  // The expected number of people in a stamped disc (what the reflex thresholds).
  static double people_in(size_t cells, float value) {
    const ReflexParams p;
    return cells * value * kSogmCellM * kSogmCellM / (std::numbers::pi * p.person_radius_m * p.person_radius_m);
  }

  SafetyReflex reflex_;
  std::unique_ptr<perception::Sogm> sogm_ = test::empty_sogm();
  perception::TrackSet tracks_;
  perception::DetectionList detections_;
};

TEST_F(Reflex, NothingAroundPasses) { EXPECT_FALSE(stops(drive(0.5))); }

TEST_F(Reflex, APersonsWorthOfForecastOccupancyInTheSweptDiscHolds) {
  // Over the next 0.5 s at 0.5 m/s the robot sweeps to x = 0.25 m; a person at 0.4 m.
  const size_t cells = test::stamp_person(*sogm_, 0, 0.4, 0.0, 1.0f);
  ASSERT_GT(people_in(cells, 1.0f), 0.8);
  EXPECT_TRUE(stops(drive(0.5)));
  // The same with a standing person (movable channel).
  sogm_ = test::empty_sogm();
  test::stamp_person(*sogm_, 0, 0.4, 0.0, 1.0f, /*moving=*/false);
  EXPECT_TRUE(stops(drive(0.5)));
}

TEST_F(Reflex, OccupancyBelowTheThresholdPasses) {
  // Even all of it inside the disc would be less than the threshold's share of a person.
  const size_t cells = test::stamp_person(*sogm_, 0, 0.3, 0.0, 1.0f);
  const auto faint = static_cast<float>(0.8 * ReflexParams{}.people_threshold / people_in(cells, 1.0f));
  sogm_ = test::empty_sogm();
  test::stamp_person(*sogm_, 0, 0.3, 0.0, faint);
  ASSERT_LT(people_in(cells, faint), ReflexParams{}.people_threshold);
  EXPECT_FALSE(stops(drive(0.5)));
  // Twice that is above it again.
  sogm_ = test::empty_sogm();
  test::stamp_person(*sogm_, 0, 0.3, 0.0, std::min(1.0f, 2.0f * faint));
  EXPECT_TRUE(stops(drive(0.5)));
}

TEST_F(Reflex, PeopleOutsideTheSweptDiscPass) {
  test::stamp_person(*sogm_, 0, 2.0, 0.0);   // ahead, beyond 0.5 s of travel
  test::stamp_person(*sogm_, 0, -0.8, 0.0);  // behind
  test::stamp_person(*sogm_, 0, 0.2, 1.0);   // beside
  EXPECT_FALSE(stops(drive(0.5)));
  // The disc moves with the robot's pose and heading: the person ahead of a robot at
  // (1.5, 0) facing +x, but not of one facing -x.
  EXPECT_TRUE(stops(drive(0.5), {1.5, 0.0, 0.0}));
  EXPECT_FALSE(stops(drive(0.5), {1.5, 0.0, std::numbers::pi}));
}

TEST_F(Reflex, StandingStillOrTurningInPlaceNeverHolds) {
  test::stamp_person(*sogm_, 0, 0.2, 0.0);
  EXPECT_FALSE(stops(drive(0.0, 1.0)));
  EXPECT_FALSE(stops(drive(0.004)));
  EXPECT_FALSE(stops(drive(-0.1)));  // backing away
  EXPECT_TRUE(stops(drive(0.1)));
}

// The executor may back up (small negative speeds): reverse motion is judged like forward.
TEST_F(Reflex, BackingIntoSomeoneHolds) {
  test::stamp_person(*sogm_, 0, -0.4, 0.0);  // right behind
  EXPECT_TRUE(stops(drive(-0.3)));
  EXPECT_FALSE(stops(drive(0.3)));  // driving away
  sogm_ = test::empty_sogm();
  perception::Track t;  // a tracked person behind
  t.position = {-0.45, 0.0};
  t.radius_m = 0.25;
  t.confirmed = true;
  tracks_.tracks.push_back(t);
  EXPECT_TRUE(stops(drive(-0.1)));
  EXPECT_FALSE(stops(drive(0.3)));  // driving away from them
  tracks_.tracks.clear();
  perception::Detection d;  // seen in the newest frame, behind
  d.position = {-0.4, 0.0};
  d.radius_m = 0.25;
  detections_.push_back(d);
  EXPECT_TRUE(stops(drive(-0.1)));
}

TEST_F(Reflex, OnlyTheForecastsFirstStepAndOnlyPeopleCount) {
  for (size_t step = 1; step < kSogmSteps; ++step) test::stamp_person(*sogm_, step, 0.4, 0.0);
  EXPECT_FALSE(stops(drive(0.5)));
  // Static structure is the paths' business.
  for (size_t row = 0; row < perception::Sogm::kN; ++row) {
    for (size_t col = 0; col < perception::Sogm::kN; ++col)
      sogm_->static_occupancy[row * perception::Sogm::kN + col] = 1.0f;
  }
  EXPECT_FALSE(stops(drive(0.5)));
}

TEST_F(Reflex, ATrackedPersonTheRobotWouldCloseInOnHolds) {
  perception::Track t;
  t.position = {0.5, 0.0};
  t.radius_m = 0.25;
  t.confirmed = true;
  tracks_.tracks.push_back(t);
  EXPECT_TRUE(stops(drive(0.5)));
  // Walking away faster than the robot follows: no hold.
  tracks_.tracks[0].velocity_mps = {1.2, 0.0};
  EXPECT_FALSE(stops(drive(0.5)));
  // Coming toward the robot from the side into its path.
  tracks_.tracks[0].position = {0.4, -1.0};
  tracks_.tracks[0].velocity_mps = {0.0, 2.0};
  EXPECT_TRUE(stops(drive(0.5)));
}

TEST_F(Reflex, APersonSeenNowCloseAheadHoldsButNotBehind) {
  perception::Detection d;
  d.position = {0.45, 0.05};
  d.radius_m = 0.25;
  detections_.push_back(d);
  EXPECT_TRUE(stops(drive(0.3)));
  detections_[0].position = {-0.45, 0.0};
  EXPECT_FALSE(stops(drive(0.3)));
}

// A person walking into the robot's side: the robot can only stand in time if it holds
// while it still has the braking distance, so the hold comes earlier the faster it goes.
TEST_F(Reflex, ATrackedPersonHoldsWhileTheRobotCanStillStopBeforeThem) {
  perception::Track t;
  t.radius_m = 0.25;
  t.confirmed = true;
  // 1.0 m away at 60 deg left, walking straight at the robot at 1.2 m/s: contact in
  // about (1.0 - 0.35) / 1.2 = 0.54 s, about the time a 0.5 m/s robot needs to stop.
  t.position = {1.0 * std::cos(std::numbers::pi / 3), 1.0 * std::sin(std::numbers::pi / 3)};
  t.velocity_mps = {-1.2 * std::cos(std::numbers::pi / 3), -1.2 * std::sin(std::numbers::pi / 3)};
  tracks_.tracks.push_back(t);
  EXPECT_TRUE(stops(drive(0.5)));
  // The same person 1.6 m away: the robot still has time.
  tracks_.tracks[0].position = {1.6 * std::cos(std::numbers::pi / 3), 1.6 * std::sin(std::numbers::pi / 3)};
  EXPECT_FALSE(stops(drive(0.5)));
  // At 1.0 m, a base that brakes ten times harder can still go on.
  tracks_.tracks[0].position = {1.0 * std::cos(std::numbers::pi / 3), 1.0 * std::sin(std::numbers::pi / 3)};
  ReflexParams hard_brake;
  hard_brake.brake_mps2 = 10.0;
  EXPECT_FALSE(SafetyReflex(hard_brake).should_stop(*sogm_, tracks_, detections_, {}, drive(0.5)));
}

// The bumper: a person touching the robot is closer than the camera's minimum depth.
TEST(ReflexNearContact, AReturnTouchingTheSweptDiscHoldsOnlyMotionTowardIt) {
  const auto map = sim::testing::room(8.0, 6.0);
  const hal::Pose2D pose{3.0, 3.0, 0.0};
  const double bearing = -0.5;  // front-right, in contact
  const hal::PanoramaFrame frame = perception::testing::render(
      *map, {perception::testing::person_at(3.0 + 0.36 * std::cos(bearing), 3.0 + 0.36 * std::sin(bearing))}, pose);
  perception::DepthScan scan;
  scan.configure(frame.spec, {});
  scan.process(frame);
  const SafetyReflex reflex;
  hal::VelocityCommand forward, back, turn;
  forward.linear_mps = 0.2;
  back.linear_mps = -0.1;
  turn.angular_radps = 1.0;
  EXPECT_TRUE(reflex.near_contact(scan, pose, forward));
  EXPECT_FALSE(reflex.near_contact(scan, pose, back));
  EXPECT_FALSE(reflex.near_contact(scan, pose, turn));
  // Facing away from the person, forward is free; the walls are metres away.
  EXPECT_FALSE(reflex.near_contact(scan, {3.0, 3.0, std::numbers::pi}, forward));
}

TEST_F(Reflex, SameInputSameAnswer) {
  test::stamp_person(*sogm_, 0, 0.45, 0.1, 0.6f);
  const bool first = stops(drive(0.4, 0.3));
  for (int i = 0; i < 5; ++i) EXPECT_EQ(stops(drive(0.4, 0.3)), first);
}

}  // namespace
}  // namespace ahead::planning
