// Panorama depth and colour against analytic geometry.
#include <gtest/gtest.h>

#include <cmath>

#include "sim_hal/renderer.hpp"
#include "tests/sim/sim_test_worlds.hpp"

namespace ahead::sim {
namespace {

struct Rendered {
  hal::CameraSpec camera;
  hal::PanoramaFrame frame;
};

Rendered render(const WorldMap& map, const std::vector<PersonState>& people, const hal::Pose2D& pose,
                const DepthNoise& noise = {}) {
  Rendered r;
  r.frame.allocate(r.camera);
  PanoramaRenderer renderer;
  renderer.configure(r.camera, noise);
  rt::Rng rng(3);
  renderer.render(map, people, pose, r.frame, rng);
  return r;
}

TEST(Renderer, WallDepthIsZDepthToThePlane) {
  // Robot at (2, 2) facing +x in a 6 x 4 room: view 0 looks at the wall x = 6 (4 m).
  const auto map = testing::room(6.0, 4.0);
  const Rendered r = render(*map, {}, {2.0, 2.0, 0.0});
  const cv::Mat& d = r.frame.depth_m[0];
  const int w = r.camera.width_px;
  // A plane perpendicular to the optical axis has the same z-depth in every pixel that
  // sees it: the centre columns of view 0 (within +-26 deg, before the side walls).
  for (int c = w / 4 + 1; c < 3 * w / 4 - 1; ++c) EXPECT_NEAR(d.at<float>(31, c), 4.0, 0.01) << "col " << c;
  // View 3 (90 deg left) looks at y = 4: 2 m; view 6 (behind) at x = 0: 2 m.
  EXPECT_NEAR(r.frame.depth_m[3].at<float>(31, 32), 2.0, 0.01);
  EXPECT_NEAR(r.frame.depth_m[6].at<float>(31, 32), 2.0, 0.01);
  // Walls are grey: B == G == R.
  const cv::Vec3b wall = r.frame.rgb[0].at<cv::Vec3b>(31, 32);
  EXPECT_EQ(wall[0], wall[1]);
  EXPECT_EQ(wall[1], wall[2]);
}

TEST(Renderer, FloorAndCeilingDepthFollowTheCameraGeometry) {
  const auto map = testing::room(20.0, 20.0);
  const Rendered r = render(*map, {}, {10.0, 10.0, 0.0});
  const hal::CameraSpec& cam = r.camera;
  const double f = cam.focal_px();
  // Bottom row, centre column: ray at elevation atan(y / f) below the horizon hits the
  // floor at horizontal range h / tan; z-depth equals the horizontal range there.
  const int row = cam.height_px - 1, col = cam.width_px / 2;
  const double x = (col + 0.5 - cam.center_x_px()) / f;
  const double y_down = (row + 0.5 - cam.center_y_px()) / f;
  const double s = cam.camera_height_m * std::sqrt(1 + x * x) / y_down;
  EXPECT_NEAR(r.frame.depth_m[0].at<float>(row, col), s / std::sqrt(1 + x * x), 1e-4);
  EXPECT_EQ(r.frame.rgb[0].at<cv::Vec3b>(row, col), kFloorColor);
  // Top row: the ceiling 1 m above the camera.
  const double y_up = (cam.center_y_px() - 0.5) / f;
  EXPECT_NEAR(r.frame.depth_m[0].at<float>(0, col), 1.0 / y_up, 1e-4);
  EXPECT_EQ(r.frame.rgb[0].at<cv::Vec3b>(0, col), kCeilingColor);
}

TEST(Renderer, PersonOccludesTheWallAtItsSurface) {
  const auto map = testing::room(8.0, 4.0);
  PersonState person;
  person.position_m = Point2{5.0, 2.0};
  person.radius_m = 0.25;
  person.height_m = 1.7;
  person.id = 3;
  const Rendered r = render(*map, {person}, {2.0, 2.0, 0.0});
  // Centre column of view 0 passes through the person's axis: surface at 3 - 0.25 m.
  const int col = r.camera.width_px / 2 - 1;
  const double f = r.camera.focal_px();
  const double x = (col + 0.5 - r.camera.center_x_px()) / f;
  const double lateral = 3.0 * std::abs(x);  // offset of this column's ray at the person
  const double surface = 3.0 - std::sqrt(0.25 * 0.25 - lateral * lateral);
  EXPECT_NEAR(r.frame.depth_m[0].at<float>(31, col), surface / std::sqrt(1 + x * x) * 1.0, 0.01);
  EXPECT_EQ(r.frame.rgb[0].at<cv::Vec3b>(31, col), person_color(3));
  // A ray that passes over the head (1.7 m) sees the wall behind.
  EXPECT_NEAR(r.frame.depth_m[0].at<float>(27, col), 6.0, 0.02);  // row 27: over the head (1.89 m), below the ceiling
  // The person is not visible behind the robot.
  EXPECT_NEAR(r.frame.depth_m[6].at<float>(31, 32), 2.0, 0.01);
}

TEST(Renderer, OutOfRangeIsNoReturnAndNoiseIsSeeded) {
  const auto map = testing::room(30.0, 4.0);
  const Rendered far = render(*map, {}, {1.0, 2.0, 0.0});
  EXPECT_EQ(far.frame.depth_m[0].at<float>(31, 32), 0.0f);  // 29 m > 10 m max
  DepthNoise noise{.stddev_per_m = 0.02, .dropout_prob = 0.1};
  const Rendered a = render(*map, {}, {1.0, 2.0, 0.0}, noise);
  const Rendered b = render(*map, {}, {1.0, 2.0, 0.0}, noise);
  int zeros = 0, differ_from_clean = 0;
  const Rendered clean = render(*map, {}, {1.0, 2.0, 0.0});
  for (int v = 0; v < 12; ++v) {
    EXPECT_EQ(cv::norm(a.frame.depth_m[v], b.frame.depth_m[v], cv::NORM_INF), 0.0);  // same seed, same noise
    zeros += cv::countNonZero(a.frame.depth_m[v] == 0) - cv::countNonZero(clean.frame.depth_m[v] == 0);
    differ_from_clean += cv::countNonZero(a.frame.depth_m[v] != clean.frame.depth_m[v]);
  }
  EXPECT_GT(zeros, 12 * 64 * 64 / 20);  // ~10 % dropout
  EXPECT_GT(differ_from_clean, 12 * 64 * 64 / 2);
}

}  // namespace
}  // namespace ahead::sim
