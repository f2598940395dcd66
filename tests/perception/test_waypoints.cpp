// Waypoint predictor on synthetic structure ranges: openings become candidates, NMS
// keeps them apart, blocked directions give none, D_k reads right.
#include <gtest/gtest.h>

#include <cmath>

#include "perception/waypoint_predictor.hpp"

namespace ahead::perception {
namespace {

using Ranges = std::array<float, kHeatAngleBins>;

// Ranges of a robot in the middle of a long corridor of half-width w along +x.
Ranges corridor(double half_width) {
  Ranges r{};
  for (size_t b = 0; b < kHeatAngleBins; ++b) {
    const double a = WaypointPredictor::bin_angle_rad(b);
    const double s = std::abs(std::sin(a));
    r[b] = static_cast<float>(s > 1e-6 ? std::min(8.0, half_width / s) : 8.0);
  }
  return r;
}

double bearing_deg(const Waypoint& w) { return w.bearing_rad * 180 / M_PI; }

TEST(WaypointPredictor, CorridorGivesForwardAndBackwardCandidates) {
  WaypointPredictor predictor;
  rt::FixedVector<Waypoint, kMaxPaths> out;
  ASSERT_GE(predictor.predict(corridor(0.6), out), 2u);
  EXPECT_NEAR(bearing_deg(out[0]), 0.0, 1e-9);  // strongest first; ahead wins the tie
  EXPECT_NEAR(std::abs(bearing_deg(out[1])), 180.0, 1e-9);
  for (size_t i = 2; i < out.size(); ++i) {  // anything else: short, toward the corridor walls
    EXPECT_LT(out[i].distance_m, 1.5);
    EXPECT_LT(out[i].heat, out[1].heat);
  }
  EXPECT_NEAR(out[0].distance_m, 2.5, 0.13);
  EXPECT_EQ(out[0].direction.view().substr(0, 8), "forward,");
  EXPECT_NE(out[0].direction.view().find("2.5 m"), std::string_view::npos);
}

TEST(WaypointPredictor, JunctionOpeningsAndNmsSeparation) {
  // A junction: a room of radius 1.5 m with exits ahead and to the left (+-20 deg).
  Ranges r{};
  r.fill(1.5f);
  for (size_t b = 0; b < kHeatAngleBins; ++b) {
    const double deg = WaypointPredictor::bin_angle_rad(b) * 180 / M_PI;
    if (std::abs(deg) < 20 || std::abs(deg - 90) < 20) r[b] = 6.0f;
  }
  WaypointPredictor predictor;
  rt::FixedVector<Waypoint, kMaxPaths> out;
  predictor.predict(r, out);
  ASSERT_GE(out.size(), 2u);
  bool ahead = false, left = false;
  for (const Waypoint& w : out) {
    ahead |= std::abs(bearing_deg(w)) < 6;
    left |= std::abs(bearing_deg(w) - 90) < 6;
    EXPECT_GE(w.distance_m, 1.0);
  }
  EXPECT_TRUE(ahead);
  EXPECT_TRUE(left);
  for (size_t i = 0; i < out.size(); ++i) {
    for (size_t j = i + 1; j < out.size(); ++j) {
      const double gap = std::abs(hal::wrap_angle(out[i].bearing_rad - out[j].bearing_rad)) * 180 / M_PI;
      const double dist = std::abs(out[i].distance_m - out[j].distance_m);
      EXPECT_TRUE(gap > 21.0 || dist > 1.25) << gap << " deg, " << dist << " m";
    }
  }
}

TEST(WaypointPredictor, EnclosedRobotHasNoCandidates) {
  Ranges r{};
  r.fill(0.4f);  // walls all around at 0.4 m: nothing reachable with 0.25 m clearance
  WaypointPredictor predictor;
  rt::FixedVector<Waypoint, kMaxPaths> out;
  EXPECT_EQ(predictor.predict(r, out), 0u);
}

TEST(WaypointPredictor, OpenSpaceFillsAllFiveSlotsAndHeatsStayInRange) {
  Ranges r{};
  r.fill(8.0f);
  WaypointPredictor predictor;
  rt::FixedVector<Waypoint, kMaxPaths> out;
  EXPECT_EQ(predictor.predict(r, out), kMaxPaths);
  for (const auto& row : predictor.heat()) {
    for (float h : row) {
      EXPECT_GE(h, 0.0f);
      EXPECT_LE(h, 1.0f);
    }
  }
}

TEST(WaypointPredictor, DirectionText) {
  rt::FixedString<63> text;
  WaypointPredictor::describe(40 * M_PI / 180, 1.8, 3.0, 60, text);
  EXPECT_EQ(text, "forward-left, 1.8 m, towards an opening");
  WaypointPredictor::describe(-95 * M_PI / 180, 2.0, 0.4, 60, text);
  EXPECT_EQ(text, "right, 2.0 m, towards a wall");
  WaypointPredictor::describe(178 * M_PI / 180, 1.0, 3.0, 15, text);
  EXPECT_EQ(text, "back, 1.0 m, into a narrow passage");
}

}  // namespace
}  // namespace ahead::perception
