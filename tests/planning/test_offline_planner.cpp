// The offline (deterministic) planner backend. Brain: route progress minus a risk
// penalty from S_k, with hysteresis; STOP near the goal. Cerebellum: turn/forward steps
// along the keypoints, with WAITs so that the robot does not enter a segment during one
// of its risk events (the paper's Figure 1 corridor), and where waiting cannot help (an
// event past the forecast horizon) an approach up to the segment, then WAIT and re-plan.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <numbers>
#include <string>
#include <vector>

#include "planning/offline_planner.hpp"
#include "planning/planner_workers.hpp"
#include "tests/planning/planning_fixtures.hpp"

namespace ahead::planning {
namespace {

using test::context_at;
using test::event_on;
using test::mission_to;
using test::option_of;
using test::path_through;
using test::straight_path;

const hal::Pose2D kOrigin{0.0, 0.0, 0.0};

// A path from the origin straight to `end`.
PathOption to(double x, double y, RiskLevel level = RiskLevel::kNone) {
  return option_of(path_through(kOrigin, {{x, y}}), level);
}

// Progress toward the single goal of `mission` of an option ending at (x, y), from the origin.
double progress(const hal::Mission& mission, double x, double y) {
  return OfflineBrain::route_distance_m(mission, 0, 0.0, 0.0) - OfflineBrain::route_distance_m(mission, 0, x, y);
}

// ---------------------------------------------------------------------------------
// OfflineBrain.

TEST(OfflineBrain, PicksTheOptionWithTheMostRouteProgress) {
  const hal::Mission mission = mission_to({{10.0, 0.0}});
  const OfflineBrain brain;
  BrainMemory memory;
  // Left, straight toward the goal, back-right: the straight one, wherever it is listed.
  const DecisionContext ctx = context_at(42, kOrigin, {to(0.0, 2.0), to(2.0, 0.0), to(-1.0, -1.5)});
  const BrainDecision d = brain.decide(ctx, mission, memory);
  EXPECT_EQ(d.context_id, 42u);
  EXPECT_EQ(d.kind, BrainDecision::Kind::kPath);
  EXPECT_EQ(d.choice, 1);
  EXPECT_TRUE(memory.has_previous);
  EXPECT_NEAR(memory.previous_bearing_rad, 0.0, 1e-9);  // remembers the direction taken
}

TEST(OfflineBrain, AHighRiskOptionLosesToASafeOneOfSimilarProgress) {
  const hal::Mission mission = mission_to({{10.0, 0.0}});
  const OfflineBrain brain;
  for (RiskLevel risky : {RiskLevel::kMedium, RiskLevel::kHigh}) {
    BrainMemory memory;
    // The risky option even makes 1 m more progress.
    const DecisionContext ctx = context_at(1, kOrigin, {to(3.0, 0.0, risky), to(2.0, -0.5)});
    ASSERT_GT(progress(mission, 3.0, 0.0), progress(mission, 2.0, -0.5) + 0.9);
    EXPECT_EQ(brain.decide(ctx, mission, memory).choice, 1) << risk_level_name(risky);
  }
  // A low risk costs less than a metre of progress: the penalty is a trade-off, not a veto.
  BrainMemory memory;
  EXPECT_EQ(
      brain.decide(context_at(1, kOrigin, {to(3.0, 0.0, RiskLevel::kLow), to(2.0, -0.5)}), mission, memory).choice, 0);
  // Of two equal ones the safer.
  memory = {};
  EXPECT_EQ(
      brain.decide(context_at(1, kOrigin, {to(2.0, 0.5, RiskLevel::kLow), to(2.0, -0.5)}), mission, memory).choice, 1);
}

TEST(OfflineBrain, WithoutPraTheRiskIsNotKnownAndProgressDecides) {
  const hal::Mission mission = mission_to({{10.0, 0.0}});
  BrainMemory memory;
  DecisionContext ctx = context_at(1, kOrigin, {to(3.0, 0.0, RiskLevel::kHigh), to(2.0, -0.5)});
  ctx.risk_available = false;
  EXPECT_EQ(OfflineBrain().decide(ctx, mission, memory).choice, 0);
}

// Two options 65 deg apart (beyond the hysteresis angle); `lead` metres more progress
// for the right one (negative: for the left one).
DecisionContext left_right(uint64_t id, double lead) {
  const double shift = 0.5 * lead;
  return context_at(id, kOrigin, {to(2.0 - shift, 1.3), to(2.0 + shift, -1.3)});
}

TEST(OfflineBrain, HysteresisStopsFlipFloppingBetweenNearEqualOptions) {
  const hal::Mission mission = mission_to({{10.0, 0.0}});
  ASSERT_GT(std::abs(std::atan2(1.3, 2.0) * 2), OfflineBrainParams{}.hysteresis_angle_rad);
  // The lead alternates by about 0.1 m each decision.
  auto run = [&](OfflineBrainParams params) {
    params.stall_grace_s = 1e9;  // the robot stands still here: no blocked-path recovery, hysteresis alone
    const OfflineBrain brain(params);
    BrainMemory memory;
    std::vector<int> choices;
    for (uint64_t i = 1; i <= 10; ++i)
      choices.push_back(brain.decide(left_right(i, i % 2 ? 0.1 : -0.1), mission, memory).choice);
    return choices;
  };
  OfflineBrainParams no_hysteresis;
  no_hysteresis.hysteresis_bonus_m = 0.0;
  const std::vector<int> flipping = run(no_hysteresis);  // premise: without it, it flips every time
  for (size_t i = 1; i < flipping.size(); ++i) ASSERT_NE(flipping[i], flipping[i - 1]) << i;
  const std::vector<int> steady = run(OfflineBrainParams{});
  for (size_t i = 1; i < steady.size(); ++i) EXPECT_EQ(steady[i], steady[0]) << i;
  EXPECT_EQ(steady[0], 1);  // the first decision had nothing to stick to: the better one
}

TEST(OfflineBrain, SwitchesWhenTheOtherOptionBecomesClearlyBetter) {
  const hal::Mission mission = mission_to({{10.0, 0.0}});
  const OfflineBrain brain;
  const double bonus = brain.params().hysteresis_bonus_m;
  BrainMemory memory;
  ASSERT_EQ(brain.decide(left_right(1, -0.2), mission, memory).choice, 0);  // left
  // Right leads by less than the bonus: keep left. By clearly more: switch.
  EXPECT_EQ(brain.decide(left_right(2, 0.6 * bonus), mission, memory).choice, 0);
  EXPECT_EQ(brain.decide(left_right(3, 0.6 * bonus), mission, memory).choice, 0);
  EXPECT_EQ(brain.decide(left_right(4, 2.5 * bonus), mission, memory).choice, 1);
  // And now it sticks to the right one.
  EXPECT_EQ(brain.decide(left_right(5, -0.6 * bonus), mission, memory).choice, 1);
  // A high risk rising on the kept option outweighs the bonus.
  DecisionContext risky = left_right(6, 0.0);
  risky.options[1].summary.level = RiskLevel::kHigh;
  EXPECT_EQ(brain.decide(risky, mission, memory).choice, 0);
}

TEST(OfflineBrain, StopsNearTheGoalAndOnlyThere) {
  const hal::Mission mission = mission_to({{5.0, 0.0}, {10.0, 0.0}});
  const OfflineBrain brain;
  BrainMemory memory;
  const hal::Pose2D near{9.2, 0.3, 0.0}, farther{8.8, 0.0, 0.0};
  EXPECT_EQ(brain.decide(context_at(1, near, {to(2.0, 0.0)}), mission, memory).kind, BrainDecision::Kind::kStop);
  EXPECT_EQ(brain.decide(context_at(2, near, {}), mission, memory).kind, BrainDecision::Kind::kStop);
  memory = {};
  const BrainDecision d =
      brain.decide(context_at(3, farther, {option_of(straight_path(farther, 0.0, 1.0))}), mission, memory);
  EXPECT_EQ(d.kind, BrainDecision::Kind::kPath);
  // Passing an intermediate sub-goal is no reason to stop.
  memory = {};
  EXPECT_EQ(brain
                .decide(context_at(4, {5.0, 0.1, 0.0}, {option_of(straight_path({5.0, 0.1, 0.0}, 0.0, 1.0))}), mission,
                        memory)
                .kind,
            BrainDecision::Kind::kPath);
}

TEST(OfflineBrain, NoOptionsIsNoDecisionAndThePolicySaysNoOption) {
  const hal::Mission mission = mission_to({{10.0, 0.0}});
  BrainMemory memory;
  const DecisionContext empty = context_at(3, kOrigin, {});
  EXPECT_EQ(OfflineBrain().decide(empty, mission, memory).kind, BrainDecision::Kind::kNone);
  EXPECT_FALSE(memory.has_previous);
  OfflineBrainPolicy policy;
  policy.reset(mission);
  BrainDecision d;
  EXPECT_EQ(policy.decide(empty, d), PlannerStatus::kNoOption);
  EXPECT_EQ(policy.decide(context_at(4, kOrigin, {to(2.0, 0.0)}), d), PlannerStatus::kOk);
  EXPECT_EQ(d.context_id, 4u);
}

TEST(OfflineBrain, ThePolicyForgetsItsPreviousChoiceOnReset) {
  const hal::Mission mission = mission_to({{10.0, 0.0}});
  OfflineBrainPolicy policy;
  policy.reset(mission);
  BrainDecision d;
  ASSERT_EQ(policy.decide(left_right(1, -0.2), d), PlannerStatus::kOk);
  ASSERT_EQ(d.choice, 0);
  ASSERT_EQ(policy.decide(left_right(2, 0.2), d), PlannerStatus::kOk);
  EXPECT_EQ(d.choice, 0);  // hysteresis
  policy.reset(mission);
  ASSERT_EQ(policy.decide(left_right(3, 0.2), d), PlannerStatus::kOk);
  EXPECT_EQ(d.choice, 1);  // a new episode: no previous direction
}

TEST(OfflineBrain, TiesGoToTheFirstOption) {
  const hal::Mission mission = mission_to({{10.0, 0.0}});
  BrainMemory memory;
  EXPECT_EQ(OfflineBrain().decide(context_at(1, kOrigin, {to(2.0, 0.5), to(2.0, -0.5)}), mission, memory).choice, 0);
}

TEST(RouteIndex, NeverMovesBackwardsNorPastTheLastSubGoal) {
  const hal::Mission mission = mission_to({{2.0, 0.0}, {4.0, 0.0}, {6.0, 0.0}});
  size_t index = 2;
  advance_route_index(mission, 0.0, 0.0, 1.0, index);
  EXPECT_EQ(index, 2u);
  index = 0;
  advance_route_index(mission, 6.0, 0.0, 1.0, index);
  EXPECT_EQ(index, 2u);
  advance_route_index(mission, 100.0, 0.0, 1.0, index);
  EXPECT_EQ(index, 2u);
  size_t untouched = 7;
  advance_route_index(mission_to({}), 0.0, 0.0, 1.0, untouched);
  EXPECT_EQ(untouched, 7u);
  EXPECT_EQ(OfflineBrain::route_distance_m(mission_to({}), 0, 1.0, 1.0), 0.0);
}

// Progress is measured along the route, not straight to the goal (a best over sub-goals
// of "straight to it + the route after it" would always be the goal, by the triangle
// inequality): on this L-shaped route the Brain follows the first leg rather than cut
// the corner, and the index stays on the first sub-goal until the robot gets there.
TEST(OfflineBrain, RouteProgressIsMeasuredAlongTheRoute) {
  const hal::Mission mission = mission_to({{4.0, 0.0}, {4.0, 4.0}});
  EXPECT_NEAR(OfflineBrain::route_distance_m(mission, 0, 0.0, 0.0), 8.0, 1e-9);
  size_t index = 0;
  advance_route_index(mission, 0.0, 0.0, 1.0, index);
  EXPECT_EQ(index, 0u);
  BrainMemory memory;
  // Along the route's first leg vs. diagonally toward the goal across the corner.
  EXPECT_EQ(OfflineBrain().decide(context_at(1, kOrigin, {to(1.45, 1.45), to(2.0, 0.0)}), mission, memory).choice, 1);
  // Once on the second leg (past the corner without touching it) the index moves on,
  // and progress along that leg counts in full.
  advance_route_index(mission, 4.3, 1.5, 1.0, index);
  EXPECT_EQ(index, 1u);
  EXPECT_NEAR(OfflineBrain::route_distance_m(mission, 1, 4.0, 1.5), 2.5, 1e-9);
  EXPECT_NEAR(OfflineBrain::route_distance_m(mission, 0, 4.0, 1.5), 2.5, 1e-9);  // joining the next leg
}

// ---------------------------------------------------------------------------------
// OfflineCerebellum.

// The script's timeline under the Cerebellum's own motion model (cruise speed, turn
// rate, waits as written): each primitive as a phase of time and arc length.
struct Phase {
  Action action;
  double t0, t1;  // s from the context
  double s0, s1;  // arc length travelled
};

std::vector<Phase> timeline(const Script& script, const OfflineCerebellumParams& p = {}) {
  std::vector<Phase> phases;
  double t = 0.0, s = 0.0;
  for (const Primitive& q : script) {
    Phase ph{q.action, t, t, s, s};
    switch (q.action) {
      case Action::kForward: ph.t1 = t + q.value / p.cruise_mps, ph.s1 = s + q.value; break;
      case Action::kTurnLeft:
      case Action::kTurnRight: ph.t1 = t + q.value * std::numbers::pi / 180.0 / p.turn_radps; break;
      case Action::kWait: ph.t1 = t + q.value; break;
      case Action::kStop: break;
    }
    t = ph.t1, s = ph.s1;
    phases.push_back(ph);
  }
  return phases;
}

// Whether the robot is on arc length [a, b] at some time in [w0, w1].
bool occupies(const std::vector<Phase>& phases, double a, double b, double w0, double w1) {
  for (const Phase& ph : phases) {
    const double lo = std::max(a, ph.s0), hi = std::min(b, ph.s1);
    if (lo > hi) continue;
    double enter = ph.t0, leave = ph.t1;  // standing (turn, wait) on the segment
    if (ph.s1 > ph.s0) {                  // moving through it
      const double v = (ph.s1 - ph.s0) / (ph.t1 - ph.t0);
      enter = ph.t0 + (lo - ph.s0) / v;
      leave = ph.t0 + (hi - ph.s0) / v;
    }
    if (enter <= w1 && leave >= w0) return true;
  }
  return false;
}

// When the robot first reaches arc length s (infinity: never).
double arrival_at(const std::vector<Phase>& phases, double s) {
  for (const Phase& ph : phases) {
    if (ph.s1 >= s && ph.s1 > ph.s0) return ph.t0 + (std::max(s, ph.s0) - ph.s0) / ((ph.s1 - ph.s0) / (ph.t1 - ph.t0));
  }
  return INFINITY;
}

double forward_sum(const Script& s) {
  double m = 0.0;
  for (const Primitive& p : s) m += p.action == Action::kForward ? p.value : 0.0;
  return m;
}
size_t count(const Script& s, Action a) {
  size_t n = 0;
  for (const Primitive& p : s) n += p.action == a;
  return n;
}

// Dead reckoning of the script from pose (a unicycle doing exactly the primitives).
hal::Pose2D end_pose(const Script& script, hal::Pose2D pose) {
  for (const Primitive& p : script) {
    if (p.action == Action::kForward) {
      pose.x_m += p.value * std::cos(pose.yaw_rad);
      pose.y_m += p.value * std::sin(pose.yaw_rad);
    } else if (p.action == Action::kTurnLeft || p.action == Action::kTurnRight) {
      pose.yaw_rad =
          hal::wrap_angle(pose.yaw_rad + (p.action == Action::kTurnLeft ? 1 : -1) * p.value * std::numbers::pi / 180.0);
    }
  }
  return pose;
}

Script write(const PathOption& option, const hal::Pose2D& pose = kOrigin, bool risk_available = true) {
  DecisionContext ctx = context_at(1, pose, {option});
  ctx.risk_available = risk_available;
  const Script s = OfflineCerebellum().write(ctx, 0);
  EXPECT_EQ(validate_script(s), ScriptError::kNone);
  return s;
}

std::string text(const Script& s) {
  rt::FixedString<255> out;
  format_script(s, out);
  return std::string(out.view());
}

// The corridor: 4 m straight ahead, keypoints every 0.5 m.
const perception::CandidatePath kCorridor = straight_path(kOrigin, 0.0, 4.0);

TEST(OfflineCerebellum, AStraightFreePathIsForwardStepsToItsEnd) {
  const Script s = write(option_of(kCorridor));
  EXPECT_EQ(text(s), "FORWARD(1.00) FORWARD(1.00) FORWARD(1.00) FORWARD(1.00)") << text(s);
  EXPECT_DOUBLE_EQ(forward_sum(s), 4.0);
}

TEST(OfflineCerebellum, TurnsTowardThePathInWholeStepsFirst) {
  struct Case {
    double heading_deg;
    Action turn;
    float deg;
  };
  for (const Case& c :
       {Case{90, Action::kTurnLeft, 90}, Case{-45, Action::kTurnRight, 45}, Case{135, Action::kTurnLeft, 135},
        Case{-150, Action::kTurnRight, 150}, Case{30, Action::kTurnLeft, 30}}) {
    const Script s = write(option_of(straight_path(kOrigin, c.heading_deg * std::numbers::pi / 180.0, 2.0)));
    ASSERT_GE(s.size(), 2u) << c.heading_deg;
    EXPECT_EQ(s[0].action, c.turn) << c.heading_deg << ": " << text(s);
    EXPECT_EQ(s[0].value, c.deg) << c.heading_deg << ": " << text(s);
    EXPECT_DOUBLE_EQ(forward_sum(s), 2.0) << text(s);
    EXPECT_EQ(count(s, Action::kTurnLeft) + count(s, Action::kTurnRight), 1u) << text(s);
  }
  // Relative to the robot's heading, not the world's: facing +y, a path along +x is a right turn.
  const hal::Pose2D facing_y{1.0, 1.0, std::numbers::pi / 2};
  const Script s = write(option_of(straight_path(facing_y, 0.0, 1.0)), facing_y);
  ASSERT_FALSE(s.empty());
  EXPECT_EQ(s[0].action, Action::kTurnRight) << text(s);
  EXPECT_EQ(s[0].value, 90.0f);
  // A heading difference under half a step is not turned at the start (the leg goes
  // straight while the path stays within its tolerance).
  const Script slight = write(option_of(straight_path(kOrigin, 5.0 * std::numbers::pi / 180.0, 2.0)));
  ASSERT_FALSE(slight.empty());
  EXPECT_EQ(slight[0].action, Action::kForward) << text(slight);
}

TEST(OfflineCerebellum, StraightPathsInEveryDirectionEndWhereThePathEnds) {
  for (int deg = -180; deg < 180; deg += 5) {
    for (double length : {1.0, 2.5, 4.0}) {
      const auto path = straight_path(kOrigin, deg * std::numbers::pi / 180.0, length);
      const Script s = write(option_of(path));
      const hal::Pose2D end = end_pose(s, kOrigin);
      EXPECT_LT(std::hypot(end.x_m - path.waypoint.x_m, end.y_m - path.waypoint.y_m), 0.15)
          << deg << " deg, " << length << " m: " << text(s);
      EXPECT_EQ(count(s, Action::kWait), 0u);
    }
  }
}

TEST(OfflineCerebellum, BentPathsAreFollowedToTheirEnd) {
  // An L: 2 m ahead, then 2 m to the left.
  const auto l_path = path_through(kOrigin, {{2.0, 0.0}, {2.0, 2.0}});
  Script s = write(option_of(l_path));
  EXPECT_EQ(text(s), "FORWARD(1.00) FORWARD(1.00) TURN_LEFT(90) FORWARD(1.00) FORWARD(1.00)") << text(s);
  // A quarter circle of radius 2 m to the right: quantised turns and steps, still ending
  // at the path's end (within about a forward step's quantisation).
  std::initializer_list<hal::Point2> arc = {{0.39, -0.04}, {0.77, -0.15}, {1.13, -0.35}, {1.41, -0.59},
                                            {1.66, -0.87}, {1.85, -1.23}, {1.96, -1.61}, {2.0, -2.0}};
  const auto arc_path = path_through(kOrigin, arc);
  s = write(option_of(arc_path));
  const hal::Pose2D end = end_pose(s, kOrigin);
  EXPECT_LT(std::hypot(end.x_m - 2.0, end.y_m + 2.0), 0.3) << text(s);
  EXPECT_NEAR(end.yaw_rad, -std::numbers::pi / 2, 20.0 * std::numbers::pi / 180.0)
      << text(s);  // heading along the arc's end
}

// Figure 1's corridor: a person crosses keypoints 3-5 (1.5-2.5 m) between 1.0 s and
// 3.0 s; at 0.5 m/s the robot would be there from 3.0 s: it must wait at the entrance.
TEST(OfflineCerebellum, WaitsAtTheEntranceUntilTheCrossingIsOverThenPasses) {
  const RiskEvent crossing = event_on(kCorridor, 1, RiskLevel::kHigh, ObstacleSource::kDynamic, 2, 4, 1, 5);
  ASSERT_FLOAT_EQ(crossing.s_start_m, 1.5f);
  ASSERT_FLOAT_EQ(crossing.t_end_s, 3.0f);
  // Premise: the plain script would be in the segment during the event.
  ASSERT_TRUE(occupies(timeline(write(option_of(kCorridor))), crossing.s_start_m, crossing.s_end_m, crossing.t_start_s,
                       crossing.t_end_s));

  const Script s = write(option_of(kCorridor, RiskLevel::kHigh, {crossing}));
  const std::vector<Phase> phases = timeline(s);
  EXPECT_FALSE(occupies(phases, crossing.s_start_m, crossing.s_end_m, crossing.t_start_s, crossing.t_end_s)) << text(s);
  EXPECT_GE(arrival_at(phases, crossing.s_start_m), crossing.t_end_s) << text(s);  // enters after t1
  EXPECT_DOUBLE_EQ(forward_sum(s), 4.0) << text(s);                                // and then passes
  // The wait happens at the entrance: after approaching, before the segment.
  ASSERT_GE(count(s, Action::kWait), 1u) << text(s);
  for (const Phase& ph : phases) {
    if (ph.action != Action::kWait) continue;
    EXPECT_GE(ph.s0, 0.75) << text(s);
    EXPECT_LT(ph.s0, crossing.s_start_m) << text(s);
  }
  // Not much longer than needed: the planner's margins (time after the event, padding
  // of the segment) and one wait quantum.
  const OfflineCerebellumParams p;
  EXPECT_LE(arrival_at(phases, crossing.s_start_m),
            crossing.t_end_s + p.event_margin_s + p.zone_padding_m / p.cruise_mps + 0.25 + 1e-9)
      << text(s);
}

TEST(OfflineCerebellum, NoWaitForEventsTheRobotMissesAnyway) {
  // Over before the robot gets there.
  const RiskEvent early = event_on(kCorridor, 1, RiskLevel::kHigh, ObstacleSource::kDynamic, 2, 4, 0, 1);
  // On the first metre, but only after the robot has passed it.
  const RiskEvent late = event_on(kCorridor, 2, RiskLevel::kHigh, ObstacleSource::kDynamic, 0, 0, 6, 6);
  const Script s = write(option_of(kCorridor, RiskLevel::kHigh, {early, late}));
  EXPECT_EQ(count(s, Action::kWait), 0u) << text(s);
  EXPECT_DOUBLE_EQ(forward_sum(s), 4.0);
  const auto phases = timeline(s);
  EXPECT_FALSE(occupies(phases, early.s_start_m, early.s_end_m, early.t_start_s, early.t_end_s));
  EXPECT_FALSE(occupies(phases, late.s_start_m, late.s_end_m, late.t_start_s, late.t_end_s));
}

TEST(OfflineCerebellum, StaticEventsAndContextsWithoutPraInsertNoWaits) {
  const RiskEvent wall = event_on(kCorridor, 1, RiskLevel::kHigh, ObstacleSource::kStatic, 2, 4, 1, 5);
  EXPECT_EQ(count(write(option_of(kCorridor, RiskLevel::kHigh, {wall})), Action::kWait), 0u);
  const RiskEvent crossing = event_on(kCorridor, 1, RiskLevel::kHigh, ObstacleSource::kDynamic, 2, 4, 1, 5);
  EXPECT_EQ(count(write(option_of(kCorridor, RiskLevel::kHigh, {crossing}), kOrigin, false), Action::kWait), 0u);
  // A standing (movable) person is a person: it is waited for like a moving one.
  const RiskEvent standing = event_on(kCorridor, 1, RiskLevel::kMedium, ObstacleSource::kMovable, 2, 4, 1, 5);
  EXPECT_GE(count(write(option_of(kCorridor, RiskLevel::kMedium, {standing})), Action::kWait), 1u);
}

TEST(OfflineCerebellum, TwoCrossingsInTurnAreBothWaitedOut) {
  const RiskEvent first = event_on(kCorridor, 1, RiskLevel::kHigh, ObstacleSource::kDynamic, 1, 2, 1, 2);
  const RiskEvent second = event_on(kCorridor, 2, RiskLevel::kHigh, ObstacleSource::kDynamic, 1, 2, 4, 5);
  const Script s = write(option_of(kCorridor, RiskLevel::kHigh, {first, second}));
  const auto phases = timeline(s);
  EXPECT_FALSE(occupies(phases, first.s_start_m, first.s_end_m, first.t_start_s, first.t_end_s)) << text(s);
  EXPECT_FALSE(occupies(phases, second.s_start_m, second.s_end_m, second.t_start_s, second.t_end_s)) << text(s);
  EXPECT_DOUBLE_EQ(forward_sum(s), 4.0) << text(s);
}

TEST(OfflineCerebellum, APersonCrossingRightAheadNowIsWaitedForInPlace) {
  // Keypoint 1 (0.5 m) between 0.5 and 1.5 s: the robot starts inside the padded zone.
  const RiskEvent now = event_on(kCorridor, 1, RiskLevel::kHigh, ObstacleSource::kDynamic, 0, 0, 0, 2);
  const Script s = write(option_of(kCorridor, RiskLevel::kHigh, {now}));
  ASSERT_FALSE(s.empty());
  EXPECT_EQ(s[0].action, Action::kWait) << text(s);
  EXPECT_FALSE(occupies(timeline(s), now.s_start_m, now.s_end_m, now.t_start_s, now.t_end_s)) << text(s);
}

TEST(OfflineCerebellum, WaitsLongerThanOnePrimitiveAreSplitIntoValidWaits) {
  // 0.5 .. 3.5 s on keypoints 1-2: a wait of about 4 s at the start.
  const RiskEvent long_crossing = event_on(kCorridor, 1, RiskLevel::kHigh, ObstacleSource::kDynamic, 0, 1, 0, 6);
  const Script s = write(option_of(kCorridor, RiskLevel::kHigh, {long_crossing}));
  EXPECT_GE(count(s, Action::kWait), 2u) << text(s);
  double waited = 0.0;
  for (const Primitive& p : s) {
    if (p.action == Action::kWait) waited += p.value;
  }
  EXPECT_GE(waited, long_crossing.t_end_s) << text(s);
  EXPECT_FALSE(occupies(timeline(s), long_crossing.s_start_m, long_crossing.s_end_m, long_crossing.t_start_s,
                        long_crossing.t_end_s))
      << text(s);
}

// Waiting is not enough: a standing person on keypoints 5-6 (2.5-3.0 m) to beyond the
// forecast horizon. The script approaches, stops short of the segment and waits (the
// next decision re-plans). No detour is written by this Cerebellum (the Brain picks
// another path for that).
TEST(OfflineCerebellum, AnEventPastTheHorizonIsApproachedThenWaitedForNotEntered) {
  const RiskEvent blocking =
      event_on(kCorridor, 1, RiskLevel::kHigh, ObstacleSource::kMovable, 4, 5, 0, kSogmSteps - 1);
  const Script s = write(option_of(kCorridor, RiskLevel::kHigh, {blocking}));
  ASSERT_FALSE(s.empty());
  EXPECT_EQ(s.back().action, Action::kWait) << text(s);
  EXPECT_EQ(s.back().value, ActionSpace::kWaitMaxS);
  EXPECT_LT(forward_sum(s), blocking.s_start_m) << text(s);        // never enters
  EXPECT_GE(forward_sum(s), blocking.s_start_m - 1.0) << text(s);  // but comes up to it
  EXPECT_EQ(arrival_at(timeline(s), blocking.s_start_m), INFINITY);
}

TEST(OfflineCerebellum, ScriptsStayWithinSixteenValidPrimitivesOnAZigzag) {
  const auto zigzag = path_through(
      kOrigin, {{0.5, 0.5}, {1.0, 0.0}, {1.5, 0.5}, {2.0, 0.0}, {2.5, 0.5}, {3.0, 0.0}, {3.5, 0.5}, {4.0, 0.0}});
  const RiskEvent crossing = event_on(zigzag, 1, RiskLevel::kHigh, ObstacleSource::kDynamic, 4, 5, 2, 6);
  for (bool with_event : {false, true}) {
    const Script s = with_event ? write(option_of(zigzag, RiskLevel::kHigh, {crossing})) : write(option_of(zigzag));
    EXPECT_LE(s.size(), kMaxScriptPrimitives);
    EXPECT_GE(s.size(), 2u) << text(s);
    EXPECT_EQ(count(s, Action::kStop), 0u);  // the Cerebellum never declares arrival
  }
}

TEST(OfflineCerebellum, APathWithNowhereToGoIsAShortWait) {
  const auto nowhere = path_through(kOrigin, {{0.05, 0.0}});
  const Script s = write(option_of(nowhere));
  EXPECT_EQ(text(s), "WAIT(1.00)");
}

TEST(OfflineCerebellum, ThePolicyWritesForTheRequestsOption) {
  OfflineCerebellumPolicy policy;
  CerebellumRequest r;
  r.context_id = 9;
  r.pose = kOrigin;
  r.has_option = true;
  r.option = option_of(kCorridor, RiskLevel::kHigh,
                       {event_on(kCorridor, 1, RiskLevel::kHigh, ObstacleSource::kDynamic, 2, 4, 1, 5)});
  Script s;
  ASSERT_EQ(policy.write(r, s), PlannerStatus::kOk);
  EXPECT_GE(count(s, Action::kWait), 1u);
  r.risk_available = false;
  ASSERT_EQ(policy.write(r, s), PlannerStatus::kOk);
  EXPECT_EQ(count(s, Action::kWait), 0u);
}

TEST(OfflineCerebellum, SameInputSameScript) {
  const auto option = option_of(kCorridor, RiskLevel::kHigh,
                                {event_on(kCorridor, 1, RiskLevel::kHigh, ObstacleSource::kDynamic, 2, 4, 1, 5),
                                 event_on(kCorridor, 2, RiskLevel::kHigh, ObstacleSource::kDynamic, 6, 7, 3, 5)});
  const Script a = write(option), b = write(option);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].action, b[i].action);
    EXPECT_EQ(std::memcmp(&a[i].value, &b[i].value, sizeof(float)), 0);
  }
}

// ---------------------------------------------------------------------------------
// Blocked-path recovery (Brain) and detours (Cerebellum).

TEST(OfflineBrain, AStallNearTheGoalStopsAfterItsPatienceAndOnlyThen) {
  const hal::Mission mission = mission_to({{10.0, 0.0}});
  const OfflineBrainParams params;
  const OfflineBrain brain(params);
  auto decide_at = [&](const hal::Pose2D& pose, BrainMemory& memory, double t_s) {
    DecisionContext ctx = context_at(1, pose, {option_of(straight_path(pose, 0.0, 1.0))});
    ctx.stamp_ns = static_cast<int64_t>(t_s * 1e9);
    return brain.decide(ctx, mission, memory).kind;
  };
  const hal::Pose2D near{8.5, 0.0, 0.0}, far{7.5, 0.0, 0.0};  // 1.5 m (inside 2 m) and 2.5 m from the goal
  BrainMemory memory;
  for (double t = 0.0; t < params.blocked_stop_after_s; t += 1.0)
    EXPECT_EQ(decide_at(near, memory, t), BrainDecision::Kind::kPath) << t;
  EXPECT_EQ(decide_at(near, memory, params.blocked_stop_after_s), BrainDecision::Kind::kStop);
  BrainMemory far_memory;  // farther than blocked_stop_distance_m: never
  for (double t = 0.0; t <= 60.0; t += 1.0) EXPECT_EQ(decide_at(far, far_memory, t), BrainDecision::Kind::kPath) << t;
  // Progress resets the stall: closing in 0.5 m every 2 s, into the last 2 m and for
  // longer than the patience, never stops early.
  BrainMemory moving;
  for (int i = 0; i <= 5; ++i) {
    EXPECT_EQ(decide_at({6.0 + 0.5 * i, 0.0, 0.0}, moving, i * 2.0), BrainDecision::Kind::kPath) << i;
  }
}

TEST(OfflineBrain, AStalledDirectionCostsMoreUntilAnotherCandidateWins) {
  const hal::Mission mission = mission_to({{10.0, 0.0}});
  const OfflineBrainParams params;
  const OfflineBrain brain(params);
  BrainMemory memory;
  // Ahead: 2 m of progress; to the left: 1 m. The robot stands still (someone blocks it).
  auto options_at = [&](double t_s) {
    DecisionContext ctx = context_at(1, kOrigin, {to(2.0, 0.0), to(1.0, 1.5)});
    ctx.stamp_ns = static_cast<int64_t>(t_s * 1e9);
    return ctx;
  };
  double switched_at = -1.0, t = 0.0;
  for (; t <= 30.0 && switched_at < 0.0; t += 0.5) {
    if (brain.decide(options_at(t), mission, memory).choice == 1) switched_at = t;
  }
  // The gap is about 1 m of progress: the stalled direction loses it after the grace
  // and (1 m) / stall_cost_mps, not before the grace.
  const double gap = progress(mission, 2.0, 0.0) - progress(mission, 1.0, 1.5);
  ASSERT_GT(gap, 0.5);
  EXPECT_GT(switched_at, params.stall_grace_s);
  EXPECT_LE(switched_at, params.stall_grace_s + gap / params.stall_cost_mps + 0.5);
  // The new direction is kept (no flip back at the next decision): it has its own grace,
  // and the direction it left keeps its cost.
  for (; t < switched_at + params.stall_grace_s; t += 0.5) {
    EXPECT_EQ(brain.decide(options_at(t), mission, memory).choice, 1) << t;
  }
}

// Dead-reckoned positions of the robot along a script, every 5 cm of its FORWARDs.
std::vector<hal::Point2> driven_points(const Script& script, hal::Pose2D pose = kOrigin) {
  std::vector<hal::Point2> points{{pose.x_m, pose.y_m}};
  for (const Primitive& p : script) {
    if (p.action == Action::kForward) {
      for (double d = 0.05; d <= p.value + 1e-9; d += 0.05) {
        points.push_back({pose.x_m + d * std::cos(pose.yaw_rad), pose.y_m + d * std::sin(pose.yaw_rad)});
      }
    }
    Script one;
    one.push_back(p);
    pose = end_pose(one, pose);
  }
  return points;
}

double closest_to(const std::vector<hal::Point2>& points, const hal::Point2& q) {
  double best = INFINITY;
  for (const hal::Point2& p : points) best = std::min(best, std::hypot(p.x_m - q.x_m, p.y_m - q.y_m));
  return best;
}

// The corridor with the room beside each keypoint that perception measured.
PathOption corridor_with_room(double left_m, double right_m, std::initializer_list<RiskEvent> events) {
  PathOption o = option_of(kCorridor, RiskLevel::kHigh, events);
  for (perception::Keypoint& k : o.path.keypoints) {
    k.free_left_m = left_m;
    k.free_right_m = right_m;
  }
  return o;
}

Script write_with_people(const PathOption& option, std::initializer_list<hal::Point2> people,
                         const OfflineCerebellumParams& params = {}) {
  DecisionContext ctx = context_at(1, kOrigin, {option});
  for (const hal::Point2& p : people) ctx.people.push_back({p, {0.0, 0.0}});
  const Script s = OfflineCerebellum(params).write(ctx, 0);
  EXPECT_EQ(validate_script(s), ScriptError::kNone);
  return s;
}

// A person standing on the corridor at 2.25 m: an event that outlasts the forecast.
const hal::Point2 kStanding{2.25, 0.0};
const RiskEvent kStandingEvent =
    event_on(kCorridor, 1, RiskLevel::kHigh, ObstacleSource::kMovable, 3, 5, 0, kSogmSteps - 1);

TEST(OfflineCerebellum, AnEventThatOutlastsTheForecastIsPassedOnTheSideWithRoom) {
  const OfflineCerebellumParams params;
  for (const double side : {1.0, -1.0}) {  // room on the left, then on the right
    const PathOption option = corridor_with_room(side > 0 ? 1.5 : 0.2, side > 0 ? 0.2 : 1.5, {kStandingEvent});
    const Script s = write_with_people(option, {kStanding});
    const std::vector<hal::Point2> points = driven_points(s);
    // Past the person (not waiting before them), never closer than the clearance less
    // the script's 15 deg / 0.25 m quantisation, and on the side with room.
    EXPECT_GT(points.back().x_m, kStanding.x_m + 0.5) << text(s);
    EXPECT_GT(closest_to(points, kStanding), params.detour_clearance_m - 0.2) << text(s);
    double passing_y = 0.0;
    for (const hal::Point2& p : points) {
      if (std::abs(p.x_m - kStanding.x_m) < 0.1) passing_y = p.y_m;
    }
    EXPECT_GT(passing_y * side, 0.5) << text(s);
    EXPECT_EQ(count(s, Action::kWait), 0u) << text(s);
  }
}

TEST(OfflineCerebellum, WithoutRoomOnEitherSideTheLastingEventIsApproachedAndWaitedFor) {
  const Script s = write_with_people(corridor_with_room(0.3, 0.3, {kStandingEvent}), {kStanding});
  ASSERT_FALSE(s.empty());
  EXPECT_EQ(s.back().action, Action::kWait) << text(s);
  EXPECT_LT(forward_sum(s), kStandingEvent.s_start_m) << text(s);
  // Nobody near the event (the forecast's spread, no tracked person): nothing to pass.
  const Script nobody = write_with_people(corridor_with_room(1.5, 1.5, {kStandingEvent}), {});
  EXPECT_EQ(nobody.back().action, Action::kWait) << text(nobody);
  // Someone else where the detour would go (beyond the reach of the event's keypoints,
  // so not one to pass, but within the clearance of the shifted ones): not taken.
  const Script crowded = write_with_people(corridor_with_room(1.5, 0.0, {kStandingEvent}), {kStanding, {2.5, 1.5}});
  EXPECT_EQ(crowded.back().action, Action::kWait) << text(crowded);
}

TEST(OfflineCerebellum, AWaitLongerThanThePatienceIsDrivenAroundAShorterOneWaited) {
  // Someone on the corridor's first metres until 3.5 s: a wait of about 3 s, waited out
  // by default (within the patience)...
  const RiskEvent crossing = event_on(kCorridor, 1, RiskLevel::kHigh, ObstacleSource::kDynamic, 1, 3, 0, 6);
  const hal::Point2 someone{1.5, 0.0};
  const PathOption option = corridor_with_room(1.5, 1.5, {crossing});
  const Script waited = write_with_people(option, {someone});
  EXPECT_GT(count(waited, Action::kWait), 0u) << text(waited);
  // ... and driven around when the patience is shorter than the wait.
  OfflineCerebellumParams impatient;
  impatient.detour_patience_s = 0.5;
  const Script around = write_with_people(option, {someone}, impatient);
  EXPECT_EQ(count(around, Action::kWait), 0u) << text(around);
  EXPECT_GT(closest_to(driven_points(around), someone), impatient.detour_clearance_m - 0.2) << text(around);
}

}  // namespace
}  // namespace ahead::planning
