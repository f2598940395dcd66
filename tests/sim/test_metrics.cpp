// HA-VLN metrics on hand-computed cases.
#include <gtest/gtest.h>

#include <cmath>

#include "sim_hal/metrics.hpp"

namespace ahead::sim {
namespace {

MotionOutcome free_move(double m) { return {.commanded_m = m, .actual_m = m}; }
MotionOutcome wall_block() { return {.commanded_m = 0.025, .actual_m = 0.0, .blocked_by_wall = true}; }
MotionOutcome human_block() {
  return {.commanded_m = 0.025, .actual_m = 0.0, .blocked_by_person = true, .blocking_person = 0};
}

TEST(Metrics, OneCollisionPerBlockedQuarterSecondWindow) {
  MetricsAccumulator acc;
  acc.begin({}, {0, 0, 0}, Point2{2, 0}, 2.0, 0.1);
  // 20 steps of 0.05 s = 4 windows of 0.25 s. Window 0: two wall blocks; window 1: none;
  // window 2: one human block and one wall block; window 3: one human block.
  const int blocked_wall[] = {1, 3, 11};
  const int blocked_human[] = {12, 17};
  for (int i = 0; i < 20; ++i) {
    MotionOutcome m = free_move(0.01);
    for (int k : blocked_wall)
      if (i == k) m = wall_block();
    for (int k : blocked_human)
      if (i == k) m = human_block();
    acc.record_step(0.05 * i, 0.05, {0.01 * i, 0, 0}, m, 0.2, 0.0, {});
  }
  const EpisodeMetrics r = acc.finish(true, false, {0.5, 0, 0});
  EXPECT_EQ(r.collisions, 3);        // windows 0, 2, 3
  EXPECT_EQ(r.collisions_wall, 2);   // windows 0, 2
  EXPECT_EQ(r.collisions_human, 2);  // windows 2, 3
  EXPECT_DOUBLE_EQ(r.time_s, 1.0);
  EXPECT_DOUBLE_EQ(r.steps, 4.0);
  EXPECT_NEAR(r.path_length_m, 0.01 * 15, 1e-12);
  EXPECT_NEAR(r.NE_m, 1.5, 1e-12);
  EXPECT_TRUE(r.stopped);
  EXPECT_FALSE(r.success);  // within 3 m but collided
  EXPECT_FALSE(r.success_h);
}

TEST(Metrics, SuccessNeedsStopWithinThreeMetresAndNoCollision) {
  MetricsAccumulator acc;
  acc.begin({}, {0, 0, 0}, Point2{5, 0}, 5.0, 0.1);
  for (int i = 0; i < 10; ++i) acc.record_step(0.05 * i, 0.05, {0.3 * i, 0, 0}, free_move(0.3), 0.5, 0, {});
  EpisodeMetrics copy_check;
  {
    MetricsAccumulator a = acc;
    copy_check = a.finish(true, false, {2.1, 0, 0});  // NE 2.9 m
  }
  EXPECT_TRUE(copy_check.success);
  EXPECT_NEAR(copy_check.SPL, 5.0 / 5.0, 1e-12);  // path 3.0 < shortest 5.0: SPL capped at 1
  MetricsAccumulator b = acc;
  EXPECT_FALSE(b.finish(true, false, {1.9, 0, 0}).success);  // NE 3.1 m
  MetricsAccumulator c = acc;
  EXPECT_FALSE(c.finish(false, true, {4.9, 0, 0}).success);  // never called STOP
}

TEST(Metrics, HumanOnlySuccessIgnoresWallCollisionsAndSplUsesPathLength) {
  MetricsAccumulator acc;
  acc.begin({}, {0, 0, 0}, Point2{4, 0}, 4.0, 0.1);
  acc.record_step(0.0, 0.05, {0, 0, 0}, wall_block(), 0.0, 0.0, {});
  for (int i = 1; i <= 16; ++i) acc.record_step(0.05 * i, 0.05, {0.5 * i, 0, 0}, free_move(0.5), 0.5, 0.0, {});
  const EpisodeMetrics r = acc.finish(true, false, {8, 0, 0});  // NE 4: too far
  EXPECT_FALSE(r.success_h);
  MetricsAccumulator acc2;
  acc2.begin({}, {0, 0, 0}, Point2{4, 0}, 4.0, 0.1);
  acc2.record_step(0.0, 0.05, {0, 0, 0}, wall_block(), 0.0, 0.0, {});
  for (int i = 1; i <= 16; ++i) acc2.record_step(0.05 * i, 0.05, {0.25 * i, 0, 0}, free_move(0.5), 0.5, 0.0, {});
  const EpisodeMetrics r2 = acc2.finish(true, false, {3.5, 0, 0});
  EXPECT_FALSE(r2.success);
  EXPECT_TRUE(r2.success_h);
  EXPECT_EQ(r2.SPL, 0.0);  // SPL follows the official success
}

TEST(Metrics, SocialZonesMinimumGapAndWaiting) {
  MetricsAccumulator acc;
  acc.begin({}, {0, 0, 0}, Point2{9, 0}, 9.0, 0.1);
  PersonState p;
  p.position_m = Point2{1.0, 0.0};
  p.radius_m = 0.25;
  // Robot at x = 0.5 (gap 0.15: intimate), then x = 0.0 (gap 0.65: personal), then far.
  acc.record_step(0.0, 0.5, {0.5, 0, 0}, free_move(0), 0.0, 0.0, std::span<const PersonState>(&p, 1));
  acc.record_step(0.5, 0.5, {0.0, 0, 0}, free_move(0), 0.3, 0.0, std::span<const PersonState>(&p, 1));
  acc.record_step(1.0, 1.0, {-3.0, 0, 0}, free_move(0), 0.3, 0.0, std::span<const PersonState>(&p, 1));
  const EpisodeMetrics r = acc.finish(false, true, {-3, 0, 0});
  EXPECT_NEAR(r.min_human_dist_m, 0.15, 1e-12);
  EXPECT_NEAR(r.intimate_frac, 0.5 / 2.0, 1e-12);
  EXPECT_NEAR(r.personal_frac, 1.0 / 2.0, 1e-12);
  EXPECT_NEAR(r.wait_time_s, 0.5, 1e-12);
  MetricsAccumulator empty;
  empty.begin({}, {0, 0, 0}, Point2{1, 0}, 1.0, 0.1);
  empty.record_step(0, 0.05, {0, 0, 0}, free_move(0), 0, 0, {});
  EXPECT_TRUE(std::isinf(empty.finish(false, true, {0, 0, 0}).min_human_dist_m));
}

}  // namespace
}  // namespace ahead::sim
