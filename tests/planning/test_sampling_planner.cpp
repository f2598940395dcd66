// The baselines' DWA-style sampling planner: reactive (people where they are now) and
// anticipatory (the SOGM as a time-varying cost, forecast collisions rejected). Free
// space comes from a real LocalGrid built from a hand-made depth panorama: no returns
// at all (nothing known to be in the way), or one wall straight ahead.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <memory>
#include <numbers>

#include "hal/camera.hpp"
#include "perception/depth_scan.hpp"
#include "perception/local_grid.hpp"
#include "planning/sampling_planner.hpp"
#include "tests/planning/planning_fixtures.hpp"

namespace ahead::planning {
namespace {

// A LocalGrid around `pose` from a panorama whose view 0 (straight ahead) sees a flat
// wall wall_m ahead (z-depth wall_m in every pixel) and whose other views see nothing;
// wall_m <= 0: no returns anywhere.
std::unique_ptr<perception::LocalGrid> grid_at(const hal::Pose2D& pose, double wall_m = 0.0) {
  hal::CameraSpec camera;
  hal::PanoramaFrame frame;
  frame.allocate(camera);
  frame.pose = pose;
  frame.sequence = 1;
  for (int v = 0; v < camera.views; ++v) {
    frame.depth_m[static_cast<size_t>(v)].setTo(v == 0 && wall_m > 0 ? wall_m : 0.0);
    frame.rgb[static_cast<size_t>(v)].setTo(0);
  }
  auto scan = std::make_unique<perception::DepthScan>();
  scan->configure(camera, {});
  scan->process(frame);
  auto grid = std::make_unique<perception::LocalGrid>();
  grid->build(*scan, 0.15);
  return grid;
}

hal::OdometrySample at(const hal::Pose2D& pose, double v = 0.0, double w = 0.0) {
  hal::OdometrySample o;
  o.pose = pose;
  o.linear_mps = v;
  o.angular_radps = w;
  return o;
}

perception::Detection person_now(double x, double y) {
  perception::Detection d;
  d.position = {x, y};
  d.radius_m = 0.25;
  return d;
}

// Where the planner's constant-velocity rollout of `cmd` is at time t (its integration).
hal::Point2 rollout(const hal::Pose2D& pose, const hal::VelocityCommand& cmd, double t, double step_s = 0.1) {
  double x = pose.x_m, y = pose.y_m, yaw = pose.yaw_rad;
  for (double s = step_s; s <= t + 1e-9; s += step_s) {
    yaw += cmd.angular_radps * step_s;
    x += cmd.linear_mps * step_s * std::cos(yaw);
    y += cmd.linear_mps * step_s * std::sin(yaw);
  }
  return {x, y};
}

const hal::BaseLimits kLimits;

TEST(SamplingPlanner, InFreeSpaceItHeadsForTheGuidance) {
  const auto grid = grid_at({});
  const auto sogm = test::empty_sogm();
  for (PeopleCost mode : {PeopleCost::kReactive, PeopleCost::kAnticipatory}) {
    const SamplingPlanner planner(mode, {}, kLimits);
    // Ahead: full speed, straight.
    hal::VelocityCommand c = planner.plan(at({}), {3.0, 0.0}, *grid, {}, *sogm);
    EXPECT_NEAR(c.linear_mps, kLimits.max_linear_mps, 1e-9);
    EXPECT_NEAR(c.angular_radps, 0.0, 1e-9);
    // Ahead-left: turning left while driving; ahead-right: right.
    c = planner.plan(at({}), {2.0, 2.0}, *grid, {}, *sogm);
    EXPECT_GT(c.linear_mps, 0.0);
    EXPECT_GT(c.angular_radps, 0.1);
    c = planner.plan(at({}), {2.0, -2.0}, *grid, {}, *sogm);
    EXPECT_GT(c.linear_mps, 0.0);
    EXPECT_LT(c.angular_radps, -0.1);
    // Relative to the robot's pose: facing +y, a guide at +y is straight ahead.
    c = planner.plan(at({0.0, 0.0, std::numbers::pi / 2}), {0.0, 3.0}, *grid, {}, *sogm);
    EXPECT_NEAR(c.linear_mps, kLimits.max_linear_mps, 1e-9);
    EXPECT_NEAR(c.angular_radps, 0.0, 1e-9);
  }
}

TEST(SamplingPlanner, CommandsStayWithinTheDynamicWindowAndTheLimits) {
  const auto grid = grid_at({});
  const auto sogm = test::empty_sogm();
  const SamplingParams p;
  for (PeopleCost mode : {PeopleCost::kReactive, PeopleCost::kAnticipatory}) {
    const SamplingPlanner planner(mode, p, kLimits);
    // From rest, at most accel x window; from cruise, not below cruise - accel x window.
    hal::VelocityCommand c = planner.plan(at({}), {3.0, 0.0}, *grid, {}, *sogm);
    EXPECT_LE(c.linear_mps, kLimits.max_linear_accel_mps2 * p.window_s + 1e-9);
    c = planner.plan(at({}, 0.5, 0.0), {0.0, 3.0}, *grid, {}, *sogm);  // guide to the left, fast
    EXPECT_GE(c.linear_mps, 0.5 - kLimits.max_linear_accel_mps2 * p.window_s - 1e-9);
    EXPECT_LE(std::abs(c.angular_radps), kLimits.max_angular_radps + 1e-9);
    EXPECT_GE(c.linear_mps, 0.0);  // never reverses
  }
}

TEST(SamplingPlanner, DoesNotDriveIntoAWallAhead) {
  const auto grid = grid_at({}, 1.0);               // a wall 1 m ahead
  ASSERT_LT(grid->clearance_at_m(1.0, 0.0), 0.12);  // premise: the wall is in the grid
  ASSERT_GT(grid->clearance_at_m(0.3, 0.0), 0.5);
  const auto sogm = test::empty_sogm();
  const SamplingParams p;
  for (PeopleCost mode : {PeopleCost::kReactive, PeopleCost::kAnticipatory}) {
    const SamplingPlanner planner(mode, p, kLimits);
    const hal::VelocityCommand c = planner.plan(at({}), {3.0, 0.0}, *grid, {}, *sogm);
    const double horizon = mode == PeopleCost::kAnticipatory ? p.anticipatory_horizon_s : p.horizon_s;
    for (double t = p.step_s; t <= horizon + 1e-9; t += p.step_s) {
      const hal::Point2 q = rollout({}, c, t);
      EXPECT_GE(grid->clearance_at_m(q.x_m, q.y_m), p.min_clearance_m) << t;
    }
    EXPECT_LT(c.linear_mps, kLimits.max_linear_mps);  // the straight full-speed sample is rejected
  }
}

TEST(SamplingPlanner, WithNowhereFreeItDoesNotMoveForward) {
  const auto unknown = std::make_unique<perception::LocalGrid>();  // never built: no clearance anywhere
  const auto sogm = test::empty_sogm();
  for (PeopleCost mode : {PeopleCost::kReactive, PeopleCost::kAnticipatory}) {
    const hal::VelocityCommand c = SamplingPlanner(mode, {}, kLimits).plan(at({}), {3.0, 0.0}, *unknown, {}, *sogm);
    EXPECT_EQ(c.linear_mps, 0.0);
  }
}

TEST(SamplingPlanner, ReactiveNeverDrivesIntoAPersonRightAhead) {
  const auto sogm = test::empty_sogm();
  const SamplingParams p;
  const SamplingPlanner planner(PeopleCost::kReactive, p, kLimits);
  perception::DetectionList people;
  people.push_back(person_now(1.0, 0.0));
  const auto grid = grid_at({});  // free all around (the window spans the whole run)
  // This tick: the chosen rollout does not touch the person.
  {
    const hal::VelocityCommand c = planner.plan(at({}), {3.0, 0.0}, *grid, people, *sogm);
    for (double t = p.step_s; t <= p.horizon_s + 1e-9; t += p.step_s) {
      const hal::Point2 q = rollout({}, c, t);
      EXPECT_GE(std::hypot(q.x_m - 1.0, q.y_m) - 0.25 - p.robot_radius_m, 0.0) << t;
    }
  }
  // Closed loop on an ideal unicycle for 8 s: it never touches them and still makes
  // progress past them.
  hal::OdometrySample odometry = at({});
  double closest = 1e9;
  for (int tick = 0; tick < 160; ++tick) {
    const hal::VelocityCommand c = planner.plan(odometry, {3.0, 0.0}, *grid, people, *sogm);
    odometry.pose.yaw_rad += c.angular_radps * 0.05;
    odometry.pose.x_m += c.linear_mps * 0.05 * std::cos(odometry.pose.yaw_rad);
    odometry.pose.y_m += c.linear_mps * 0.05 * std::sin(odometry.pose.yaw_rad);
    odometry.linear_mps = c.linear_mps;
    odometry.angular_radps = c.angular_radps;
    closest = std::min(closest, std::hypot(odometry.pose.x_m - 1.0, odometry.pose.y_m));
  }
  EXPECT_GT(closest, 0.25 + p.robot_radius_m);
  EXPECT_GT(odometry.pose.x_m, 1.5);  // went around
}

// A person now 1.5 m to the right of the robot's way, walking left at 1.5 m/s: the
// forecast has them on the path 0.6 m ahead at 1.0 s, just when the robot (0.5 m/s)
// would be there.
struct Crossing {
  std::unique_ptr<perception::Sogm> sogm = test::empty_sogm();
  perception::DetectionList now;
  static constexpr double kX = 0.6, kY0 = -1.5, kVy = 1.5;
  static hal::Point2 at_time(double t) { return {kX, kY0 + kVy * t}; }
  Crossing() {
    for (size_t step = 0; step < kSogmSteps; ++step) {
      const hal::Point2 c = at_time(perception::Sogm::step_time_s(step));
      test::stamp_person(*sogm, step, c.x_m, c.y_m, 0.9f);
    }
    now.push_back(person_now(kX, kY0));
  }
};

TEST(SamplingPlanner, AnticipatoryAvoidsAForecastCrossingThatReactiveDrivesInto) {
  const Crossing crossing;
  const auto grid = grid_at({});
  const SamplingParams p;
  const hal::VelocityCommand reactive =
      SamplingPlanner(PeopleCost::kReactive, p, kLimits).plan(at({}), {3.0, 0.0}, *grid, crossing.now, *crossing.sogm);
  const hal::VelocityCommand anticipatory = SamplingPlanner(PeopleCost::kAnticipatory, p, kLimits)
                                                .plan(at({}), {3.0, 0.0}, *grid, crossing.now, *crossing.sogm);
  const double contact = p.robot_radius_m + p.person_radius_m;
  auto gap_at = [&](const hal::VelocityCommand& c, double t) {
    const hal::Point2 q = rollout({}, c, t), person = Crossing::at_time(t);
    return std::hypot(q.x_m - person.x_m, q.y_m - person.y_m);
  };
  // Reactive ignores the forecast: straight on at full speed, into the crossing at 1 s.
  EXPECT_NEAR(reactive.linear_mps, kLimits.max_linear_mps, 1e-9);
  EXPECT_NEAR(reactive.angular_radps, 0.0, 1e-9);
  EXPECT_LT(gap_at(reactive, 1.0), contact);
  // Anticipatory slows or deviates: no contact at any forecast step within the
  // forecast-collision horizon.
  EXPECT_TRUE(anticipatory.linear_mps < reactive.linear_mps - 0.05 || std::abs(anticipatory.angular_radps) > 0.1)
      << anticipatory.linear_mps << " " << anticipatory.angular_radps;
  for (double t : {0.5, 1.0, 1.5}) EXPECT_GE(gap_at(anticipatory, t), contact) << t;
}

TEST(SamplingPlanner, ReactiveIgnoresTheForecastEntirely) {
  const Crossing crossing;
  const auto grid = grid_at({});
  const auto empty = test::empty_sogm();
  const SamplingPlanner reactive(PeopleCost::kReactive, {}, kLimits);
  for (const hal::Point2 guide : {hal::Point2{3.0, 0.0}, hal::Point2{2.0, -2.0}}) {
    const hal::VelocityCommand with = reactive.plan(at({}), guide, *grid, crossing.now, *crossing.sogm);
    const hal::VelocityCommand without = reactive.plan(at({}), guide, *grid, crossing.now, *empty);
    EXPECT_EQ(std::memcmp(&with.linear_mps, &without.linear_mps, sizeof(double)), 0);
    EXPECT_EQ(std::memcmp(&with.angular_radps, &without.angular_radps, sizeof(double)), 0);
  }
  // While the anticipatory one does not: the forecast changes its command.
  const SamplingPlanner anticipatory(PeopleCost::kAnticipatory, {}, kLimits);
  const hal::VelocityCommand with = anticipatory.plan(at({}), {3.0, 0.0}, *grid, crossing.now, *crossing.sogm);
  const hal::VelocityCommand without = anticipatory.plan(at({}), {3.0, 0.0}, *grid, crossing.now, *empty);
  EXPECT_TRUE(with.linear_mps != without.linear_mps || with.angular_radps != without.angular_radps);
}

TEST(SamplingPlanner, SameInputSameCommandBits) {
  const Crossing crossing;
  const auto grid = grid_at({0.2, -0.1, 0.3});
  const hal::OdometrySample odometry = at({0.2, -0.1, 0.3}, 0.31, -0.2);
  for (PeopleCost mode : {PeopleCost::kReactive, PeopleCost::kAnticipatory}) {
    const hal::VelocityCommand a =
        SamplingPlanner(mode, {}, kLimits).plan(odometry, {3.0, 0.5}, *grid, crossing.now, *crossing.sogm);
    const SamplingPlanner planner(mode, {}, kLimits);
    for (int i = 0; i < 3; ++i) {
      const hal::VelocityCommand b = planner.plan(odometry, {3.0, 0.5}, *grid, crossing.now, *crossing.sogm);
      EXPECT_EQ(std::memcmp(&a.linear_mps, &b.linear_mps, sizeof(double)), 0);
      EXPECT_EQ(std::memcmp(&a.angular_radps, &b.angular_radps, sizeof(double)), 0);
      EXPECT_EQ(a.stamp_ns, b.stamp_ns);
    }
  }
}

}  // namespace
}  // namespace ahead::planning
