// The HierarchicalController's selector on scripted planners (lockstep workers, so every
// answer is visible exactly at its modelled latency) and hand-made perception outputs:
// what ends a plan and what the fallback's reason is, a new high-risk event that the rest
// of the script keeps clear of (kept) or meets (invalidated), the handover to the newest
// script for the same direction before the Brain answers (run on, never restarted, when
// the Brain chooses that path; replaced when it chooses another), and a plan the reflex
// holds too long (given up, no handover back into it).
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <memory>
#include <mutex>
#include <numbers>
#include <utility>
#include <vector>

#include "planning/hierarchical_controller.hpp"
#include "tests/planning/planning_fixtures.hpp"

namespace ahead::planning {
namespace {

using test::event_on;
using test::mission_to;
using test::path_through;

constexpr double kDt = 0.05;
constexpr int64_t kDtNs = 50'000'000;

// The contexts a Brain was asked about: stamp and the steps executed before it.
struct SeenContexts {
  std::mutex mutex;
  std::vector<std::pair<int64_t, ExecutedSteps>> list;
  // What set_instruction() was given, in order, with the number of decisions before it.
  std::vector<std::pair<std::string, size_t>> instructions;
};

// Chooses the path `choice` says when the request arrives (set by the test between
// requests; atomic: the worker thread reads it).
class ScriptedBrain final : public BrainPolicy {
 public:
  ScriptedBrain(std::atomic<int>& choice, SeenContexts& seen) : choice_(choice), seen_(seen) {}
  void reset(const hal::Mission&) override {}
  void set_instruction(std::string_view text) override {
    std::lock_guard lock(seen_.mutex);
    seen_.instructions.emplace_back(text, seen_.list.size());
  }
  PlannerStatus decide(const DecisionContext& context, BrainDecision& out) override {
    {
      std::lock_guard lock(seen_.mutex);
      seen_.list.emplace_back(context.stamp_ns, context.executed);
    }
    out.context_id = context.id;
    out.kind = BrainDecision::Kind::kPath;
    out.choice = static_cast<uint8_t>(choice_.load());
    return PlannerStatus::kOk;
  }

 private:
  std::atomic<int>& choice_;
  SeenContexts& seen_;
};

// Path 0: four metres forward. Path 1: a left turn first (so the two are told apart).
class ScriptedCerebellum final : public CerebellumPolicy {
 public:
  PlannerStatus write(const CerebellumRequest& request, Script& out) override {
    out.clear();
    if (request.option_index == 1) out.push_back({Action::kTurnLeft, 90.0f});
    for (int i = 0; i < 4; ++i) out.push_back({Action::kForward, 1.0f});
    return PlannerStatus::kOk;
  }
};

class Selector : public ::testing::Test {
 protected:
  void SetUp() override {
    std::vector<std::unique_ptr<CerebellumPolicy>> cerebellum;
    for (size_t k = 0; k < kMaxPaths; ++k) cerebellum.push_back(std::make_unique<ScriptedCerebellum>());
    workers_.start(timing_, mission_, std::make_unique<ScriptedBrain>(choice_, seen_), std::move(cerebellum));
    controller_ = std::make_unique<HierarchicalController>(workers_, ControllerParams{}, limits_);
    controller_->reset(mission_);
    odometry_.pose = {5.0, 0.0, 0.0};  // away from the empty scan's returns at the origin
  }
  void TearDown() override { workers_.stop(); }

  // New paths and a risk set from where the robot is: path 0 toward (15, 0), path 1
  // toward (5, 5); `event` (if any) on path 0.
  void perceive(const RiskEvent* event) {
    const hal::Pose2D& pose = odometry_.pose;
    paths_.paths.clear();
    paths_.paths.push_back(path_through(pose, {{pose.x_m + 4.0, 0.0}}));
    paths_.paths.push_back(path_through(pose, {{pose.x_m, 2.0}}));
    paths_.frame_sequence = ++frame_;
    paths_.stamp_ns = now_ns_;
    risk_.stamp_ns = now_ns_;
    risk_.frame_sequence = frame_;
    risk_.paths.clear();
    for (size_t k = 0; k < paths_.paths.size(); ++k) {
      PathRisk r;
      r.path_id = static_cast<uint8_t>(k);
      if (k == 0 && event != nullptr) {
        r.events.push_back(*event);
        r.summary.level = event->level;
      }
      risk_.paths.push_back(r);
    }
  }
  // Runs the loop until t_s (seconds from the start), a new frame every other tick.
  void run_until(double t_s, const RiskEvent* event = nullptr) {
    while (now_ns_ < static_cast<int64_t>(t_s * 1e9)) {
      now_ns_ += kDtNs;
      if ((now_ns_ / kDtNs) % 2 == 0) perceive(event);
      odometry_.stamp_ns = now_ns_;
      poses_.emplace_back(now_ns_, odometry_.pose);
      const hal::VelocityCommand cmd = controller_->step(now_ns_, kDt, odometry_, outputs_, &risk_);
      odometry_.pose.yaw_rad = hal::wrap_angle(odometry_.pose.yaw_rad + cmd.angular_radps * kDt);
      odometry_.pose.x_m += cmd.linear_mps * kDt * std::cos(odometry_.pose.yaw_rad);
      odometry_.pose.y_m += cmd.linear_mps * kDt * std::sin(odometry_.pose.yaw_rad);
      odometry_.linear_mps = cmd.linear_mps;
      odometry_.angular_radps = cmd.angular_radps;
    }
  }
  // An event of the person kind on path 0 over keypoints [s0, s1] and steps [t0, t1].
  RiskEvent event(uint8_t s0, uint8_t s1, uint8_t t0, uint8_t t1) const {
    return event_on(paths_.paths[0], 1, RiskLevel::kHigh, ObstacleSource::kMovable, s0, s1, t0, t1);
  }
  const ControllerStats& stats() const { return controller_->stats(); }
  uint64_t fallbacks(FallbackReason why) const { return stats().fallbacks_by_reason[static_cast<size_t>(why)]; }

  hal::BaseLimits limits_{.radius_m = 0.2};
  hal::Mission mission_ = mission_to({{15.0, 0.0}});
  PlannerTiming timing_;  // lockstep: Brain 1.5 s, Cerebellum 0.8 s
  std::atomic<int> choice_{0};
  SeenContexts seen_;
  std::vector<std::pair<int64_t, hal::Pose2D>> poses_;  // each tick's odometry, as the controller got it
  PlannerWorkers workers_;
  std::unique_ptr<HierarchicalController> controller_;

  perception::ScanOutput scan_;
  perception::PathSet paths_;
  perception::FreeSpaceOutput free_space_;
  perception::DetectionList detections_;
  perception::TrackSet tracks_;
  perception::SogmOutput sogm_;
  perception::PerceptionOutputs outputs_{scan_, paths_, free_space_, detections_, tracks_, sogm_};
  RiskSet risk_;
  hal::OdometrySample odometry_;
  uint64_t frame_ = 0;
  int64_t now_ns_ = 0;
};

TEST_F(Selector, AnEventTheScriptMeetsEndsItAndTheNewestScriptForTheSameWayTakesOverUntilTheBrainConfirms) {
  run_until(2.0);  // the first plan: the Brain's choice 0 at 1.5 s
  ASSERT_TRUE(controller_->executing());
  ASSERT_EQ(stats().plans_selected, 1u);
  // A standing person on path 0's next metres, past the forecast: the script drives into it.
  const RiskEvent blocking = event(1, 3, 0, kSogmSteps - 1);
  run_until(2.1, &blocking);
  EXPECT_EQ(stats().plans_invalidated, 1u);
  EXPECT_FALSE(controller_->executing());
  run_until(2.5);  // the person is gone from the next risk sets
  EXPECT_EQ(fallbacks(FallbackReason::kInvalidated), 1u);
  // The Cerebellum answers the new context 0.8 s after it, the Brain 1.5 s after it:
  // meanwhile the newest script for the same way runs.
  run_until(3.0);
  EXPECT_EQ(stats().handovers, 1u);
  EXPECT_TRUE(controller_->executing());
  const uint64_t handed_over = controller_->plan_context();
  const uint64_t revisions = stats().plan_revisions;
  run_until(3.4);
  const size_t index = controller_->executor().primitive_index();
  run_until(4.0);  // the Brain's answer for that context, the same path: it runs on
  EXPECT_EQ(controller_->plan_context(), handed_over);
  EXPECT_EQ(stats().plan_revisions, revisions) << "not restarted";
  EXPECT_GE(controller_->executor().primitive_index(), index);
  EXPECT_EQ(stats().fallbacks, 1u);
  EXPECT_EQ(stats().decision_latency.count(), 2u) << "the Brain's decisions, not the handover";
}

// Each context carries what the robot did since the one before, from odometry: summed
// over the contexts, the distance, the turns left and right and the time standing of the
// odometry up to the last context; the reflex's hold and the fallback
// within the ticks they were counted.
TEST_F(Selector, ContextsCarryTheStepsExecutedSinceThePreviousOne) {
  run_until(2.0);  // the first plan: forward
  const RiskEvent blocking = event(1, 3, 0, kSogmSteps - 1);
  run_until(2.1, &blocking);  // invalidated: the fallback waits until the next script
  run_until(4.0);
  // Someone standing 0.5 m ahead: the reflex holds the plan until it is given up.
  perception::Track person;
  person.id = 1;
  person.position = {odometry_.pose.x_m + 0.5 * std::cos(odometry_.pose.yaw_rad),
                     odometry_.pose.y_m + 0.5 * std::sin(odometry_.pose.yaw_rad)};
  tracks_.tracks.push_back(person);
  run_until(10.0);
  tracks_.tracks.clear();
  choice_ = 1;  // a left turn, then forward
  run_until(16.0);
  ASSERT_GT(stats().reflex_stops, 40u);
  ASSERT_GT(stats().fallback_ticks, 0u);
  std::vector<std::pair<int64_t, ExecutedSteps>> seen;
  {
    std::lock_guard lock(seen_.mutex);
    seen = seen_.list;
  }
  ASSERT_GE(seen.size(), 4u);
  std::sort(seen.begin(), seen.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  ExecutedSteps reported;
  for (const auto& [stamp_ns, executed] : seen) reported.add(executed);
  // From the odometry the controller got, from the first tick to the last context's.
  ExecutedSteps expected;
  for (size_t i = 1; i < poses_.size(); ++i) {
    if (poses_[i].first > seen.back().first) continue;
    const hal::Pose2D &a = poses_[i - 1].second, &b = poses_[i].second;
    const double moved = std::hypot(b.x_m - a.x_m, b.y_m - a.y_m);
    const double turned = hal::wrap_angle(b.yaw_rad - a.yaw_rad);
    expected.driven_m += moved;
    (turned > 0 ? expected.turned_left_rad : expected.turned_right_rad) += std::abs(turned);
    if (moved < 0.05 * kDt && std::abs(turned) < 0.05 * kDt) expected.stood_s += kDt;
  }
  EXPECT_GT(expected.driven_m, 1.0);
  EXPECT_GT(expected.turned_left_rad, 1.0);  // the left turns
  EXPECT_NEAR(reported.driven_m, expected.driven_m, 1e-9);
  EXPECT_NEAR(reported.turned_left_rad, expected.turned_left_rad, 1e-9);
  EXPECT_NEAR(reported.turned_right_rad, expected.turned_right_rad, 1e-9);
  EXPECT_NEAR(reported.stood_s, expected.stood_s, 1e-9);
  // The hold (about the patience, 4 s) and the fallback after it, within the counted ticks.
  EXPECT_GT(reported.reflex_held_s, 3.0);
  EXPECT_LE(reported.reflex_held_s, static_cast<double>(stats().reflex_stops) * kDt + 1e-9);
  EXPECT_GT(reported.fallback_s, 0.0);
  EXPECT_LE(reported.fallback_s, static_cast<double>(stats().fallback_ticks) * kDt + 1e-9);
  EXPECT_LE(reported.reflex_held_s + reported.fallback_s, reported.stood_s + 1e-9);  // both stand still
}

// The operator's instruction (firmware's OperatorStage calls set_instruction from the
// loop) reaches the Brain's policy before its next decision, once.
TEST_F(Selector, AnOperatorsInstructionReachesTheBrainBeforeItsNextDecision) {
  run_until(2.0);
  size_t decided = 0;
  {
    std::lock_guard lock(seen_.mutex);
    decided = seen_.list.size();
    ASSERT_GT(decided, 0u);
    EXPECT_TRUE(seen_.instructions.empty());
  }
  workers_.set_instruction("wait by the door");
  run_until(8.0);
  std::lock_guard lock(seen_.mutex);
  ASSERT_EQ(seen_.instructions.size(), 1u) << "given once, whatever the number of decisions after";
  EXPECT_EQ(seen_.instructions[0].first, "wait by the door");
  EXPECT_GE(seen_.instructions[0].second, decided);
  EXPECT_GT(seen_.list.size(), seen_.instructions[0].second) << "a decision after it";
}

TEST_F(Selector, AHandedOverScriptGivesWayWhenTheBrainChoosesAnotherPath) {
  run_until(2.0);
  const RiskEvent blocking = event(1, 3, 0, kSogmSteps - 1);
  choice_ = 1;  // the Brain's answer to the next context goes left
  run_until(2.1, &blocking);
  run_until(3.0);
  ASSERT_EQ(stats().handovers, 1u);
  ASSERT_EQ(controller_->executor().script()[0].action, Action::kForward);  // path 0's script
  run_until(3.7);
  EXPECT_EQ(controller_->executor().script()[0].action, Action::kTurnLeft) << "the Brain's choice replaced it";
  EXPECT_EQ(stats().plan_revisions, 1u);
}

TEST_F(Selector, AnEventTheRestOfTheScriptKeepsClearOfLeavesItRunning) {
  run_until(2.0);
  ASSERT_TRUE(controller_->executing());
  // Someone at path 0's far end (3-4 m ahead) within the next second only: the robot at
  // 0.5 m/s is not there by then.
  const RiskEvent passing = event(6, 7, 0, 1);
  run_until(2.1, &passing);
  EXPECT_EQ(stats().plans_kept, 1u);
  EXPECT_EQ(stats().plans_invalidated, 0u);
  EXPECT_TRUE(controller_->executing());
  // A kept plan is checked again on every new risk set: someone now right ahead for
  // the whole forecast ends it.
  const RiskEvent blocking = event(0, 2, 0, kSogmSteps - 1);
  run_until(2.3, &blocking);
  EXPECT_EQ(stats().plans_invalidated, 1u);
  EXPECT_EQ(stats().fallbacks, 1u);
  EXPECT_EQ(fallbacks(FallbackReason::kInvalidated), 1u);
}

TEST_F(Selector, APlanTheReflexHoldsTooLongIsGivenUpAndNotHandedBackTo) {
  run_until(2.0);
  ASSERT_TRUE(controller_->executing());
  // Someone standing 0.5 m ahead of the robot: the reflex holds every tick.
  perception::Track person;
  person.id = 1;
  person.position = {odometry_.pose.x_m + 0.5, 0.0};
  tracks_.tracks.push_back(person);
  const double patience_s = static_cast<double>(ControllerParams{}.hold_patience_ns) * 1e-9;
  run_until(2.0 + patience_s - 0.2);
  EXPECT_EQ(stats().plans_held, 0u);
  EXPECT_GT(stats().reflex_stops, 0u);
  run_until(2.0 + patience_s + 0.2);
  EXPECT_EQ(stats().plans_held, 1u);
  EXPECT_EQ(fallbacks(FallbackReason::kHeld), 1u);
  run_until(2.0 + patience_s + 1.0);  // the Cerebellum has answered the new context: no handover into the same way
  EXPECT_EQ(stats().handovers, 0u);
  uint64_t by_reason = 0;
  for (uint64_t n : stats().fallbacks_by_reason) by_reason += n;
  EXPECT_EQ(by_reason, stats().fallbacks);
}

}  // namespace
}  // namespace ahead::planning
