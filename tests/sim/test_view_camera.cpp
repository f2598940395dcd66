// The Brain's views (sim::SimViewCamera): a view is the world of the tick it was asked
// for, not of the tick the planner got to it; its size and direction are the request's;
// a tick older than the kept history is refused with a reason; the loop's capture and a
// planner's render run at once on two threads (ThreadSanitizer runs this too).
#include <gtest/gtest.h>

#include <atomic>
#include <numbers>
#include <thread>
#include <vector>

#include "sim_hal/view_camera.hpp"
#include "tests/sim/sim_test_worlds.hpp"

namespace ahead::sim {
namespace {

constexpr int64_t kPeriodNs = 50'000'000;

PersonState person_at(double x, double y, uint16_t id) {
  PersonState p;
  p.position_m = {x, y};
  p.id = id;
  return p;
}

TEST(SimViewCamera, AViewShowsTheWorldOfItsTickInTheAskedDirectionAndSize) {
  const auto map = testing::room(10.0, 10.0);
  SimViewCamera views;
  views.configure(*map, hal::CameraSpec{}, kPeriodNs, 1'000'000'000);
  const hal::Pose2D robot{2.0, 5.0, 0.0};
  // Tick 1: someone 3 m ahead (+x); tick 2: they have gone; tick 3: someone to the left.
  const std::vector<PersonState> ahead = {person_at(5.0, 5.0, 7)};
  const std::vector<PersonState> left = {person_at(2.0, 8.0, 9)};
  views.capture(1 * kPeriodNs, robot, ahead);
  views.capture(2 * kPeriodNs, robot, {});
  views.capture(3 * kPeriodNs, robot, left);

  cv::Mat bgr;
  std::string why;
  ASSERT_TRUE(views.view(1 * kPeriodNs, 0.0, 96, bgr, why)) << why;
  EXPECT_EQ(bgr.type(), CV_8UC3);
  EXPECT_EQ(bgr.cols, 96);
  EXPECT_EQ(bgr.rows, 96);
  EXPECT_EQ(bgr.at<cv::Vec3b>(48, 48), person_color(7));  // the person of tick 1, straight ahead
  ASSERT_TRUE(views.view(2 * kPeriodNs, 0.0, 96, bgr, why)) << why;
  EXPECT_NE(bgr.at<cv::Vec3b>(48, 48), person_color(7));  // tick 2: only the wall
  // Tick 3 looking ahead misses the person on the left; looking left (+90 deg) sees them.
  ASSERT_TRUE(views.view(3 * kPeriodNs, 0.0, 64, bgr, why)) << why;
  EXPECT_EQ(bgr.cols, 64);
  EXPECT_NE(bgr.at<cv::Vec3b>(32, 32), person_color(9));
  ASSERT_TRUE(views.view(3 * kPeriodNs, std::numbers::pi / 2, 64, bgr, why)) << why;
  EXPECT_EQ(bgr.at<cv::Vec3b>(32, 32), person_color(9));
  // The bearing is from the robot's true heading at that tick: facing 2 rad, the person
  // on +x is 2 rad to the right.
  views.capture(4 * kPeriodNs, {2.0, 5.0, 2.0}, ahead);
  ASSERT_TRUE(views.view(4 * kPeriodNs, 0.0, 96, bgr, why)) << why;
  EXPECT_NE(bgr.at<cv::Vec3b>(48, 48), person_color(7));
  ASSERT_TRUE(views.view(4 * kPeriodNs, -2.0, 96, bgr, why)) << why;
  EXPECT_EQ(bgr.at<cv::Vec3b>(48, 48), person_color(7));
}

TEST(SimViewCamera, ATickOutsideTheKeptHistoryIsRefusedWithAReason) {
  const auto map = testing::room(10.0, 10.0);
  SimViewCamera views;
  views.configure(*map, hal::CameraSpec{}, kPeriodNs, 500'000'000);  // 0.5 s: 10 ticks and 2 spare
  EXPECT_EQ(views.slots(), 12u);
  cv::Mat bgr;
  std::string why;
  EXPECT_FALSE(views.view(kPeriodNs, 0.0, 64, bgr, why));  // nothing captured yet
  EXPECT_NE(why.find("no view of t = 0.05 s was captured"), std::string::npos) << why;
  for (int64_t t = 1; t <= 40; ++t) views.capture(t * kPeriodNs, {2.0, 5.0, 0.0}, {});
  why.clear();
  EXPECT_TRUE(views.view(40 * kPeriodNs, 0.0, 64, bgr, why)) << why;
  EXPECT_TRUE(views.view(29 * kPeriodNs, 0.0, 64, bgr, why)) << why;  // 11 ticks back: still kept
  EXPECT_FALSE(views.view(28 * kPeriodNs, 0.0, 64, bgr, why));        // overwritten by tick 40
  EXPECT_NE(why.find("the view of t = 1.40 s is no longer kept (the last 0.5 s are)"), std::string::npos) << why;
  EXPECT_FALSE(views.view(41 * kPeriodNs, 0.0, 64, bgr, why));  // not yet captured
  EXPECT_NE(why.find("no view of t = 2.05 s was captured"), std::string::npos) << why;
}

// Each tick moves the robot and the person in front of it together, 0.6 m apart from
// the tick before (more than a person's width): a view mixing one tick's pose with
// another's people would miss the person. (ThreadSanitizer runs this test too.)
TEST(SimViewCamera, CaptureOnTheLoopAndRenderOnAPlannerThreadRunAtOnce) {
  const auto map = testing::room(10.0, 10.0);
  SimViewCamera views;
  views.configure(*map, hal::CameraSpec{}, kPeriodNs, 1'000'000'000);
  const auto y_of = [](int64_t t) { return 2.0 + 0.6 * static_cast<double>(t % 10); };
  constexpr int64_t kTicks = 3000;
  constexpr int kLeastRenders = 20;
  std::atomic<int64_t> newest{0};
  std::atomic<int> rendered{0};
  std::thread loop([&] {
    std::vector<PersonState> people = {person_at(5.0, 0.0, 3)};
    for (int64_t t = 1; t <= kTicks; ++t) {
      people[0].position_m.y_m = y_of(t);
      views.capture(t * kPeriodNs, {2.0, y_of(t), 0.0}, people);
      newest.store(t, std::memory_order_release);
      // Halfway, wait (a bounded while) for the planner side to have rendered some views.
      for (int spin = 0; t == kTicks / 2 && rendered.load() < kLeastRenders && spin < 200000; ++spin) {
        std::this_thread::yield();
      }
    }
  });
  cv::Mat bgr;
  std::string why;
  int wrong = 0;
  while (newest.load(std::memory_order_acquire) < kTicks) {
    const int64_t t = newest.load(std::memory_order_acquire);
    if (t == 0) continue;
    // A view either renders its whole tick (the person straight ahead) or is refused.
    if (views.view(t * kPeriodNs, 0.0, 48, bgr, why)) {
      rendered.fetch_add(1);
      wrong += bgr.at<cv::Vec3b>(24, 24) != person_color(3);
    }
  }
  loop.join();
  EXPECT_GE(rendered.load(), kLeastRenders);
  EXPECT_EQ(wrong, 0);
}

}  // namespace
}  // namespace ahead::sim
