// DepthScan: structure ranges against the room's geometry, person-like cells where the
// people are, bad pixels counted.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "perception/depth_scan.hpp"
#include "tests/perception/perception_test_scenes.hpp"

namespace ahead::perception {
namespace {

constexpr double kBinRad = 2 * std::numbers::pi / kHeatAngleBins;

TEST(DepthScan, StructureRangePerBinMatchesTheRoom) {
  const auto map = sim::testing::room(8.0, 6.0);
  const hal::Pose2D pose{3.0, 2.0, 0.3};
  const hal::PanoramaFrame frame = testing::render(*map, {}, pose);
  DepthScan scan;
  scan.configure(frame.spec, {});
  const DepthScanStats stats = scan.process(frame);
  EXPECT_FALSE(stats.empty);
  EXPECT_EQ(stats.pixels, 12u * 64 * 64);
  for (size_t b = 0; b < kHeatAngleBins; ++b) {
    const double a = pose.yaw_rad + b * kBinRad;
    const sim::RayHit hit = map->raycast(hal::Point2{pose.x_m, pose.y_m}, hal::Point2{std::cos(a), std::sin(a)}, 20);
    // A bin spans +-1.5 deg: the nearest return in it can be a little closer.
    EXPECT_LE(scan.structure_range_m()[b], hit.distance_m + 0.02) << "bin " << b;
    EXPECT_GE(scan.structure_range_m()[b], hit.distance_m * 0.9 - 0.05) << "bin " << b;
  }
}

TEST(DepthScan, PeopleAreCandidatesAndWallsAreStructure) {
  const auto map = sim::testing::room(8.0, 6.0);
  const hal::Pose2D pose{2.0, 3.0, 0.0};
  const hal::PanoramaFrame frame =
      testing::render(*map, {testing::person_at(4.5, 3.0), testing::person_at(2.0, 1.0, 1)}, pose);
  DepthScan scan;
  scan.configure(frame.spec, {});
  scan.process(frame);
  const GridIndex o = scan.bev_origin();
  auto col = [&](double x) { return static_cast<size_t>(lattice_index(x) - o.ix); };
  auto row = [&](double y) { return static_cast<size_t>(lattice_index(y) - o.iy); };
  // The near surface of each person is person-like, not structure.
  EXPECT_TRUE(scan.candidate_cell(col(4.5 - 0.22), row(3.0)));
  EXPECT_FALSE(scan.structure_cell(col(4.5 - 0.22), row(3.0)));
  EXPECT_TRUE(scan.candidate_cell(col(2.0), row(1.0 + 0.22)));
  // Walls are structure; open floor is neither.
  EXPECT_TRUE(scan.structure_cell(col(5.0), row(5.98)));  // the wall y = 6
  EXPECT_FALSE(scan.candidate_cell(col(5.0), row(5.98)));
  EXPECT_TRUE(scan.structure_cell(col(1.0), row(0.05)));  // the wall y = 0
  EXPECT_FALSE(scan.structure_cell(col(3.3), row(4.0)) || scan.candidate_cell(col(3.3), row(4.0)));
  // People are not structure: the free range toward the first one is the wall behind.
  EXPECT_GT(scan.structure_range_m()[0], 5.5);
  // Map points are structure returns, in the obstacle band, none on a person.
  ASSERT_FALSE(scan.map_points().empty());
  for (const MapPoint& p : scan.map_points()) {
    EXPECT_GE(p.z_m, 0.1f);
    EXPECT_LE(p.z_m, 1.8f);
    EXPECT_GT(std::hypot(p.x_m - 4.5, p.y_m - 3.0), 0.4);
  }
}

TEST(DepthScan, PersonAgainstAWallIsStillPersonLike) {
  const auto map = sim::testing::room(8.0, 6.0);
  const hal::Pose2D pose{2.0, 3.0, 0.0};
  // 5 cm from the wall x = 8: the cells of the person and the wall overlap.
  const hal::PanoramaFrame frame = testing::render(*map, {testing::person_at(8.0 - 0.3, 3.0)}, pose);
  DepthScan scan;
  scan.configure(frame.spec, {});
  scan.process(frame);
  const GridIndex o = scan.bev_origin();
  bool person = false;
  for (double dy = -0.2; dy <= 0.2; dy += 0.12) {
    person |= scan.candidate_cell(static_cast<size_t>(lattice_index(7.5) - o.ix),
                                  static_cast<size_t>(lattice_index(3.0 + dy) - o.iy));
  }
  EXPECT_TRUE(person);
}

TEST(DepthScan, NearRangeSeesAPersonTouchingTheRobot) {
  const auto map = sim::testing::room(8.0, 6.0);
  const hal::Pose2D pose{3.0, 3.0, 0.0};
  auto bin_of = [](double bearing_rad) {
    return static_cast<size_t>(std::lround(bearing_rad / kBinRad + kHeatAngleBins)) % kHeatAngleBins;
  };
  DepthScan scan;
  {
    // A person 1.5 m ahead: the near range there is its surface, elsewhere the walls.
    const hal::PanoramaFrame frame = testing::render(*map, {testing::person_at(4.5, 3.0)}, pose);
    scan.configure(frame.spec, {});
    scan.process(frame);
    EXPECT_NEAR(scan.near_range_m()[bin_of(0.0)], 1.25, 0.05);
    EXPECT_NEAR(scan.near_range_m()[bin_of(std::numbers::pi / 2)], 3.0, 0.1);  // the wall y = 6
  }
  // In contact (centres 0.35 m apart at -50 deg: the surface is at the camera's minimum
  // depth): the person fills the view to the top, so it reads as structure or no return
  // at all; the near range still puts something right there, and nowhere else.
  const double bearing = -50.0 * std::numbers::pi / 180.0;
  const hal::PanoramaFrame frame =
      testing::render(*map, {testing::person_at(3.0 + 0.35 * std::cos(bearing), 3.0 + 0.35 * std::sin(bearing))}, pose);
  scan.process(frame);
  EXPECT_LE(scan.near_range_m()[bin_of(bearing)], 0.15);
  EXPECT_GT(scan.near_range_m()[bin_of(bearing + std::numbers::pi)], 2.5);
  EXPECT_GT(scan.near_range_m()[bin_of(std::numbers::pi / 2)], 2.5);
}

TEST(DepthScan, NanAndMissingPixelsAreCountedAndSkipped) {
  const auto map = sim::testing::room(8.0, 6.0);
  hal::PanoramaFrame frame = testing::render(*map, {}, {4.0, 3.0, 0.0});
  DepthScan scan;
  scan.configure(frame.spec, {});
  for (int r = 0; r < 64; r += 2) {
    for (int c = 0; c < 64; ++c) frame.depth_m[0].at<float>(r, c) = (c % 2) ? std::nanf("") : 0.0f;
  }
  frame.depth_m[1].at<float>(5, 5) = -3.0f;
  frame.depth_m[1].at<float>(6, 5) = std::numeric_limits<float>::infinity();
  const DepthScanStats stats = scan.process(frame);
  EXPECT_EQ(stats.invalid, 32u * 64 + 2);
  EXPECT_FALSE(stats.empty);
  EXPECT_NEAR(scan.structure_range_m()[0], 4.0, 0.05);  // the other rows still see the wall
  for (auto& d : frame.depth_m) d.setTo(std::nanf(""));
  const DepthScanStats empty = scan.process(frame);
  EXPECT_TRUE(empty.empty);
  EXPECT_EQ(empty.invalid, empty.pixels);
  EXPECT_TRUE(scan.map_points().empty());
}

}  // namespace
}  // namespace ahead::perception
