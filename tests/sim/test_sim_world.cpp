// SimWorld as a HAL: determinism, collision counting end to end, discrete actions,
// the route hint, frames.
#include <gtest/gtest.h>

#include <cstring>
#include <numbers>

#include "firmware_like/sim_episode.hpp"
#include "sim_hal/scenarios.hpp"
#include "sim_hal/sim_world.hpp"
#include "tests/sim/sim_test_worlds.hpp"

namespace ahead::sim {
namespace {

Episode scenario(const std::string& name) {
  Episode e;
  std::string error;
  EXPECT_TRUE(make_builtin_scenario(name, e, error)) << error;
  return e;
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof(double)) == 0; }

struct RunRecord {
  std::vector<hal::Pose2D> robot;
  std::vector<Point2> people_final;
  EpisodeMetrics metrics;
};

RunRecord run_episode(const Episode& e, uint64_t seed) {
  firmware::SimEpisode run;
  firmware::EpisodeOptions options;
  options.seed = seed;
  EXPECT_TRUE(run.setup(e, options));
  RunRecord r;
  r.metrics = run.run().metrics;
  r.robot = run.world().trace().robot;
  for (const PersonState& p : run.world().people()) r.people_final.push_back(p.position_m);
  return r;
}

TEST(SimWorld, SameSeedGivesBitIdenticalTrajectoryAndMetrics) {
  const Episode e = scenario("dense_lobby");
  const RunRecord a = run_episode(e, 42), b = run_episode(e, 42), c = run_episode(e, 43);
  ASSERT_EQ(a.robot.size(), b.robot.size());
  for (size_t i = 0; i < a.robot.size(); ++i) {
    ASSERT_TRUE(same_bits(a.robot[i].x_m, b.robot[i].x_m) && same_bits(a.robot[i].y_m, b.robot[i].y_m) &&
                same_bits(a.robot[i].yaw_rad, b.robot[i].yaw_rad))
        << "step " << i;
  }
  ASSERT_EQ(a.people_final.size(), b.people_final.size());
  for (size_t i = 0; i < a.people_final.size(); ++i) {
    EXPECT_TRUE(same_bits(a.people_final[i].x_m, b.people_final[i].x_m) &&
                same_bits(a.people_final[i].y_m, b.people_final[i].y_m));
  }
  EXPECT_TRUE(same_bits(a.metrics.NE_m, b.metrics.NE_m));
  EXPECT_EQ(a.metrics.collisions, b.metrics.collisions);
  EXPECT_TRUE(same_bits(a.metrics.min_human_dist_m, b.metrics.min_human_dist_m));
  // Another seed is another crowd.
  bool differs = a.people_final.size() != c.people_final.size();
  for (size_t i = 0; !differs && i < a.people_final.size(); ++i) differs = a.people_final[i] != c.people_final[i];
  EXPECT_TRUE(differs);
}

TEST(SimWorld, DrivingIntoAWallForOneSecondCountsFourCollisions) {
  const Episode e = testing::room_episode(4, 4, {3.85, 2.0, 0.0}, Point2{1, 2});
  SimWorld world;
  ASSERT_TRUE(world.configure({}, e, 1));
  ASSERT_TRUE(world.enable());
  for (int i = 0; i < 20; ++i) {  // 1 s at 20 Hz, always pushing into the wall x = 4
    EXPECT_TRUE(world.send_velocity({.linear_mps = 0.3}));
    world.step();
  }
  EXPECT_TRUE(world.send_velocity({.stop_episode = true}));
  const EpisodeMetrics m = world.metrics();
  EXPECT_TRUE(m.stopped);
  // The first 0.1 m of travel is free (clearance 0.15 m at the start), then every
  // 0.25 s window is blocked.
  EXPECT_GE(m.collisions_wall, 3);
  EXPECT_LE(m.collisions_wall, 4);
  EXPECT_EQ(m.collisions_human, 0);
  EXPECT_EQ(m.collisions, m.collisions_wall);
}

TEST(SimWorld, OdometryDriftMovesTheReportedPoseAwayFromTheTruthAndOnlyWithDrift) {
  const Episode e = testing::room_episode(12, 12, {1.0, 6.0, 0.0}, Point2{11, 6});
  auto drive = [&](const OdometryDrift& drift, hal::Pose2D& reported, hal::Pose2D& truth, hal::Pose2D& framed) {
    SimConfig config;
    config.odometry_drift = drift;
    SimWorld world;
    ASSERT_TRUE(world.configure(config, e, 1));
    ASSERT_TRUE(world.enable());
    for (int i = 0; i < 200; ++i) {  // 10 s at 0.5 m/s, turning gently
      EXPECT_TRUE(world.send_velocity({.linear_mps = 0.5, .angular_radps = 0.05}));
      world.step();
    }
    hal::OdometrySample odometry;
    ASSERT_TRUE(world.read_odometry(odometry));
    reported = odometry.pose;
    truth = world.trace().robot.back();
    hal::PanoramaFrame frame;
    frame.allocate(config.camera);
    ASSERT_TRUE(world.read_panorama(frame));
    framed = frame.pose;
  };
  hal::Pose2D reported, truth, framed;
  drive({}, reported, truth, framed);  // no drift: odometry is the truth, bit for bit
  EXPECT_TRUE(reported.x_m == truth.x_m && reported.y_m == truth.y_m && reported.yaw_rad == truth.yaw_rad);
  drive({.yaw_bias_radps = 0.01, .scale_error = 0.05}, reported, truth, framed);
  EXPECT_NEAR(hal::wrap_angle(reported.yaw_rad - truth.yaw_rad), 0.1, 0.01);       // 0.01 rad/s for 10 s
  EXPECT_GT(std::hypot(reported.x_m - truth.x_m, reported.y_m - truth.y_m), 0.2);  // 5 % of about 5 m, and more
  EXPECT_TRUE(framed.x_m == reported.x_m && framed.y_m == reported.y_m) << "frames carry the odometry pose";
}

TEST(SimWorld, DiscreteActionsFollowHaVlnAndTakeAQuarterSecond) {
  const Episode e = testing::room_episode(6, 6, {1.0, 3.0, 0.0}, Point2{2.0, 3.0});
  SimWorld world;
  ASSERT_TRUE(world.configure({}, e, 1));
  world.apply_discrete_action(SimWorld::DiscreteAction::kForward);
  world.apply_discrete_action(SimWorld::DiscreteAction::kForward);
  world.apply_discrete_action(SimWorld::DiscreteAction::kTurnLeft);
  EXPECT_NEAR(world.robot_pose().x_m, 1.5, 1e-9);
  EXPECT_NEAR(world.robot_pose().yaw_rad, 15.0 * std::numbers::pi / 180.0, 1e-12);
  EXPECT_NEAR(world.time_s(), 0.75, 1e-9);
  world.apply_discrete_action(SimWorld::DiscreteAction::kStop);
  const EpisodeMetrics m = world.metrics();
  EXPECT_TRUE(m.stopped);
  EXPECT_TRUE(m.success);
  EXPECT_NEAR(m.NE_m, 0.5, 1e-9);
  EXPECT_NEAR(m.steps, 3.0, 1e-9);
}

TEST(SimWorld, RouteHintOnlyThroughTheMissionAndCanBeTurnedOff) {
  const Episode e = scenario("corridor_oncoming");
  SimWorld world;
  ASSERT_TRUE(world.configure({}, e, 1));
  EXPECT_EQ(world.mission().route.size(), e.route.size());
  EXPECT_EQ(world.mission().instruction.view(), e.instruction);
  SimConfig no_hint;
  no_hint.route_hint = false;
  ASSERT_TRUE(world.configure(no_hint, e, 1));
  EXPECT_TRUE(world.mission().route.empty());
  EXPECT_FALSE(world.mission().route_hint_enabled);
}

TEST(SimWorld, PanoramaFramesAtTheCameraRateWithOdometryPose) {
  const Episode e = scenario("standing_group");
  SimWorld world;
  ASSERT_TRUE(world.configure({}, e, 1));
  hal::PanoramaFrame frame;
  frame.allocate(world.camera_spec());
  EXPECT_TRUE(world.read_panorama(frame));
  EXPECT_EQ(world.read_panorama(frame).code(), rt::StatusCode::kUnavailable);  // same instant
  world.step();
  EXPECT_EQ(world.read_panorama(frame).code(), rt::StatusCode::kUnavailable);  // 50 ms < 100 ms
  world.step();
  EXPECT_TRUE(world.read_panorama(frame));
  EXPECT_EQ(frame.sequence, 2u);
  EXPECT_EQ(frame.stamp_ns, 100'000'000);
  hal::PanoramaFrame wrong;
  hal::CameraSpec small;
  small.width_px = 8;
  small.height_px = 8;
  wrong.allocate(small);
  world.step();
  world.step();
  EXPECT_EQ(world.read_panorama(wrong).code(), rt::StatusCode::kInvalidArgument);
}

TEST(SimWorld, RejectsNonFiniteCommandsAndStopsTheBase) {
  const Episode e = testing::room_episode(6, 6, {1.0, 3.0, 0.0}, Point2{2.0, 3.0});
  SimWorld world;
  ASSERT_TRUE(world.configure({}, e, 1));
  ASSERT_TRUE(world.enable());
  EXPECT_TRUE(world.send_velocity({.linear_mps = 0.4}));
  for (int i = 0; i < 9; ++i) world.step();  // within the command timeout
  EXPECT_FALSE(world.send_velocity({.linear_mps = std::nan("")}));
  for (int i = 0; i < 20; ++i) world.step();
  hal::OdometrySample odom;
  ASSERT_TRUE(world.read_odometry(odom));
  EXPECT_EQ(odom.linear_mps, 0.0);
}

// The hal::Base contract (hal/base.hpp) on the simulated base.
TEST(SimWorld, TheBaseMovesOnlyWhileEnabledAndStopsByItselfWithoutCommands) {
  const Episode e = testing::room_episode(8, 8, {1.0, 4.0, 0.0}, Point2{7.0, 4.0});
  SimConfig config;
  config.command_timeout_ns = 500'000'000;
  SimWorld world;
  ASSERT_TRUE(world.configure(config, e, 1));
  hal::BaseStatus status;
  ASSERT_TRUE(world.read_status(status));
  EXPECT_EQ(status.state, hal::BaseState::kDisabled);
  EXPECT_EQ(world.send_velocity({.linear_mps = 0.4}).code(), rt::StatusCode::kUnavailable);  // not enabled
  world.step();
  EXPECT_EQ(world.commanded_linear_mps(), 0.0);

  ASSERT_TRUE(world.enable());
  ASSERT_TRUE(world.send_velocity({.linear_mps = 0.4}));
  for (int i = 0; i < 9; ++i) world.step();  // 450 ms without a new command: still going
  EXPECT_EQ(world.commanded_linear_mps(), 0.4);
  world.step();  // 500 ms: the base's watchdog
  ASSERT_TRUE(world.read_status(status));
  EXPECT_EQ(status.state, hal::BaseState::kFault);
  EXPECT_EQ(status.fault_bits & hal::kBaseFaultLostContact, hal::kBaseFaultLostContact);
  EXPECT_EQ(world.commanded_linear_mps(), 0.0);
  // It ramps down at its own deceleration and stays stopped: the fault is latched.
  EXPECT_EQ(world.send_velocity({.linear_mps = 0.4}).code(), rt::StatusCode::kUnavailable);
  for (int i = 0; i < 20; ++i) world.step();
  hal::OdometrySample odom;
  ASSERT_TRUE(world.read_odometry(odom));
  EXPECT_EQ(odom.linear_mps, 0.0);
  EXPECT_FALSE(world.enable());
  ASSERT_TRUE(world.clear_faults());
  ASSERT_TRUE(world.enable());
  EXPECT_TRUE(world.send_velocity({.linear_mps = 0.2}));
  EXPECT_EQ(world.commanded_linear_mps(), 0.2);
  ASSERT_TRUE(world.disable());
  EXPECT_EQ(world.commanded_linear_mps(), 0.0);
  EXPECT_EQ(world.send_velocity({.linear_mps = 0.2}).code(), rt::StatusCode::kUnavailable);
}

TEST(SimWorld, InjectedHalFaultsStartAtTheirTime) {
  const Episode e = testing::room_episode(8, 8, {1.0, 4.0, 0.0}, Point2{7.0, 4.0});
  SimWorld world;
  ASSERT_TRUE(world.configure({}, e, 1));
  const FaultInjection faults[] = {{FaultKind::kOdometryFreeze, 500'000'000},
                                   {FaultKind::kCameraNan, 500'000'000},
                                   {FaultKind::kBaseEstop, 1'000'000'000},
                                   {FaultKind::kWorkerThrow, 0}};  // not the HAL's: ignored here
  world.schedule_faults(faults, 4);
  ASSERT_TRUE(world.enable());
  hal::PanoramaFrame frame;
  frame.allocate(world.camera_spec());
  hal::OdometrySample odom;
  for (int i = 0; i < 9; ++i) {
    ASSERT_TRUE(world.send_velocity({.linear_mps = 0.3}));
    world.step();
    (void)world.read_panorama(frame);
  }
  ASSERT_TRUE(world.read_odometry(odom));
  EXPECT_EQ(odom.stamp_ns, world.time_ns());
  EXPECT_FALSE(std::isnan(frame.depth_m[0].at<float>(32, 32)));
  world.step();  // 0.5 s
  ASSERT_TRUE(world.read_odometry(odom));
  const hal::OdometrySample frozen = odom;
  ASSERT_TRUE(world.read_panorama(frame));
  EXPECT_TRUE(std::isnan(frame.depth_m[0].at<float>(32, 32)));
  for (int i = 0; i < 10; ++i) {  // to 1.0 s, when the e-stop is pressed
    ASSERT_TRUE(world.send_velocity({.linear_mps = 0.3}));
    world.step();
  }
  ASSERT_TRUE(world.read_odometry(odom));
  EXPECT_EQ(odom.stamp_ns, frozen.stamp_ns);  // frozen: the stamp tells
  EXPECT_EQ(odom.pose.x_m, frozen.pose.x_m);
  EXPECT_GT(world.robot_pose().x_m, frozen.pose.x_m);  // while the robot moves on
  hal::BaseStatus status;
  ASSERT_TRUE(world.read_status(status));
  EXPECT_EQ(status.state, hal::BaseState::kEStop);
  EXPECT_EQ(world.send_velocity({.linear_mps = 0.3}).code(), rt::StatusCode::kUnavailable);
  EXPECT_FALSE(world.enable());
}

TEST(SimWorld, EpisodeEndsAtTheTimeLimit) {
  const Episode e = testing::room_episode(6, 6, {1.0, 3.0, 0.0}, Point2{5.0, 3.0});
  SimConfig config;
  config.episode_limit_s = 2.0;
  SimWorld world;
  ASSERT_TRUE(world.configure(config, e, 1));
  int steps = 0;
  while (!world.done() && steps < 1000) {
    world.step();
    ++steps;
  }
  EXPECT_EQ(steps, 40);
  const EpisodeMetrics m = world.metrics();
  EXPECT_TRUE(m.timed_out);
  EXPECT_FALSE(m.success);
}

}  // namespace
}  // namespace ahead::sim
