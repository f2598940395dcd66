// Detection from rendered panoramas and constant-velocity tracking.
#include <gtest/gtest.h>

#include <cmath>

#include "perception/detector.hpp"
#include "perception/tracker.hpp"
#include "tests/perception/perception_test_scenes.hpp"

namespace ahead::perception {
namespace {

DetectionList detect(const sim::WorldMap& map, const std::vector<sim::PersonState>& people, const hal::Pose2D& pose,
                     const StaticGrid* static_map = nullptr) {
  const hal::PanoramaFrame frame = testing::render(map, people, pose);
  DepthScan scan;
  scan.configure(frame.spec, {});
  scan.process(frame);
  PeopleDetector detector;
  DetectionList out;
  detector.detect(scan, static_map, out);
  return out;
}

TEST(Detector, FindsEachPersonNearItsCentre) {
  const auto map = sim::testing::room(10.0, 8.0);
  const std::vector<sim::PersonState> people = {testing::person_at(5.0, 4.0), testing::person_at(3.0, 6.5, 1),
                                                testing::person_at(1.5, 2.0, 2)};
  const DetectionList dets = detect(*map, people, {3.0, 3.0, 0.4});
  ASSERT_EQ(dets.size(), 3u);
  for (const sim::PersonState& p : people) {
    double best = 1e9;
    for (const Detection& d : dets)
      best = std::min(best, std::hypot(d.position.x_m - p.position_m.x_m, d.position.y_m - p.position_m.y_m));
    EXPECT_LT(best, 0.12) << "person at " << p.position_m.x_m << ", " << p.position_m.y_m;
  }
}

TEST(Detector, TheStaticMapExplainsAwayReturns) {
  const auto map = sim::testing::room(10.0, 8.0);
  const std::vector<sim::PersonState> people = {testing::person_at(5.0, 4.0)};
  const hal::Pose2D pose{3.0, 3.0, 0.0};
  auto grid = std::make_unique<StaticGrid>();
  grid->version = 1;
  grid->occupancy.origin = GridWindow<kStaticGridCells>::centred_on(pose.x_m, pose.y_m);
  for (int32_t dy = -4; dy <= 4; ++dy) {
    for (int32_t dx = -4; dx <= 4; ++dx) {
      const int32_t ix = lattice_index(5.0) + dx - grid->occupancy.origin.ix,
                    iy = lattice_index(4.0) + dy - grid->occupancy.origin.iy;
      grid->occupancy.at(static_cast<size_t>(ix), static_cast<size_t>(iy)) = 1.0f;
    }
  }
  EXPECT_EQ(detect(*map, people, pose, grid.get()).size(), 0u);
  grid->version = 0;  // an empty map explains nothing
  EXPECT_EQ(detect(*map, people, pose, grid.get()).size(), 1u);
}

DetectionList one(double x, double y) {
  DetectionList d;
  Detection det;
  det.position = {x, y};
  d.push_back(det);
  return d;
}

TEST(Tracker, ConvergesOnAConstantVelocityWalker) {
  PeopleTracker tracker;
  rt::Rng rng(4);
  TrackSet tracks;
  for (int i = 0; i <= 30; ++i) {  // 3 s at 10 Hz, 1.2 m/s along x, 5 cm noise
    const double t = 0.1 * i;
    tracker.update(one(1.2 * t + rng.normal(0, 0.05), 2.0 + rng.normal(0, 0.05)), static_cast<int64_t>(t * 1e9));
  }
  tracker.snapshot(3'000'000'000, tracks);
  ASSERT_EQ(tracks.tracks.size(), 1u);
  const Track& t = tracks.tracks[0];
  EXPECT_NEAR(t.velocity_mps.x_m, 1.2, 0.15);
  EXPECT_NEAR(t.velocity_mps.y_m, 0.0, 0.15);
  EXPECT_NEAR(t.position.x_m, 3.6, 0.1);
  EXPECT_TRUE(t.moving);
  EXPECT_TRUE(t.confirmed);
  // Predicted forward in time at the estimated velocity.
  TrackSet later;
  tracker.snapshot(4'000'000'000, later);
  EXPECT_NEAR(later.tracks[0].position.x_m, t.position.x_m + t.velocity_mps.x_m, 1e-9);
  EXPECT_GT(later.tracks[0].position_var_m2, t.position_var_m2);
}

TEST(Tracker, ConfirmsAfterTwoHitsKeepsIdentitiesAndDropsLostTracks) {
  PeopleTracker tracker;
  TrackSet tracks;
  DetectionList two = one(0.0, 0.0);
  Detection second;
  second.position = {3.0, 0.0};
  two.push_back(second);
  tracker.update(two, 0);
  tracker.snapshot(0, tracks);
  EXPECT_EQ(tracks.tracks.size(), 0u);  // tentative
  for (int i = 1; i <= 10; ++i) {
    // Walking toward each other at 1 m/s, still 1 m apart at the end.
    DetectionList d = one(0.1 * i, 0.0);
    Detection other;
    other.position = {3.0 - 0.1 * i, 0.0};
    d.push_back(other);
    tracker.update(d, i * 100'000'000LL);
  }
  tracker.snapshot(1'000'000'000, tracks);
  ASSERT_EQ(tracks.tracks.size(), 2u);
  const Track& a = tracks.tracks[0].position.x_m < tracks.tracks[1].position.x_m ? tracks.tracks[0] : tracks.tracks[1];
  EXPECT_EQ(a.id, 1);  // the track that started at x = 0 is still the left one
  EXPECT_GT(a.velocity_mps.x_m, 0.5);
  tracker.update({}, 2'200'000'000);  // not seen for 1.2 s > the coast timeout
  tracker.snapshot(2'200'000'000, tracks);
  EXPECT_EQ(tracks.tracks.size(), 0u);
  EXPECT_EQ(tracker.size(), 0u);
}

TEST(Tracker, CapacityIsFixed) {
  PeopleTracker tracker;
  for (int frame = 0; frame < 3; ++frame) {
    for (int batch = 0; batch < 2; ++batch) {
      DetectionList d;
      for (size_t i = 0; i < kMaxDetections; ++i) {
        Detection det;
        det.position = {static_cast<double>(i) * 2.0, batch * 10.0};
        d.push_back(det);
      }
      tracker.update(d, frame * 100'000'000LL);
    }
  }
  EXPECT_EQ(tracker.size(), kMaxTracks);
}

TEST(Tracker, StandingPersonIsNotMoving) {
  PeopleTracker tracker;
  rt::Rng rng(9);
  for (int i = 0; i <= 30; ++i)
    tracker.update(one(2 + rng.normal(0, 0.05), 1 + rng.normal(0, 0.05)), i * 100'000'000LL);
  TrackSet tracks;
  tracker.snapshot(3'000'000'000, tracks);
  ASSERT_EQ(tracks.tracks.size(), 1u);
  EXPECT_FALSE(tracks.tracks[0].moving);
}

}  // namespace
}  // namespace ahead::perception
