// SOGM forecaster on hand-made tracks and maps.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "perception/sogm.hpp"

namespace ahead::perception {
namespace {

Track track(double x, double y, double vx, double vy, bool moving) {
  Track t;
  t.position = {x, y};
  t.velocity_mps = {vx, vy};
  t.position_var_m2 = 0.01;
  t.velocity_var_m2ps2 = 0.01;
  t.moving = moving;
  t.confirmed = true;
  return t;
}

// Lattice cell of the maximum of a layer, as a world point.
Point2 peak(const Sogm& sogm, const std::array<float, Sogm::kCellCount>& layer, float* value = nullptr) {
  size_t best = 0;
  for (size_t i = 1; i < layer.size(); ++i) {
    if (layer[i] > layer[best]) best = i;
  }
  if (value) *value = layer[best];
  return {lattice_center_m(sogm.origin.ix + static_cast<int32_t>(best % Sogm::kN)),
          lattice_center_m(sogm.origin.iy + static_cast<int32_t>(best / Sogm::kN))};
}

TEST(Sogm, MovingPersonIsForecastAlongItsVelocityWithGrowingSpread) {
  TrackSet tracks;
  tracks.stamp_ns = 0;
  tracks.tracks.push_back(track(1.0, 0.0, 1.0, 0.5, true));
  auto sogm = std::make_unique<Sogm>();
  SogmForecaster forecaster;
  forecaster.forecast(tracks, nullptr, nullptr, {0, 0, 0}, 0, *sogm);
  float previous_peak = 2.0f;
  for (size_t k = 0; k < kSogmSteps; ++k) {
    const double t = Sogm::step_time_s(k);
    float value = 0;
    const Point2 p = peak(*sogm, sogm->dynamic[k], &value);
    if (1.0 + t > 5.6) break;  // leaves the 11.5 m window
    EXPECT_NEAR(p.x_m, 1.0 + t, kSogmCellM) << "step " << k;
    EXPECT_NEAR(p.y_m, 0.5 * t, kSogmCellM) << "step " << k;
    EXPECT_LT(value, previous_peak);  // more uncertain, lower peak
    previous_peak = value;
    float movable_max = 0;
    peak(*sogm, sogm->movable[k], &movable_max);
    EXPECT_EQ(movable_max, 0.0f);
  }
  EXPECT_GT(sogm->people_at_lattice(1, lattice_index(2.0), lattice_index(0.5)), 0.2f);
  EXPECT_EQ(sogm->people_at_lattice(1, lattice_index(-3.0), lattice_index(0.5)), 0.0f);
}

TEST(Sogm, StandingPersonGoesToTheMovableChannelAndStays) {
  TrackSet tracks;
  tracks.tracks.push_back(track(-2.0, 1.0, 0.0, 0.0, false));
  auto sogm = std::make_unique<Sogm>();
  SogmForecaster().forecast(tracks, nullptr, nullptr, {0, 0, 0}, 0, *sogm);
  for (size_t k = 0; k < kSogmSteps; ++k) {
    float value = 0;
    const Point2 p = peak(*sogm, sogm->movable[k], &value);
    EXPECT_NEAR(p.x_m, -2.0, kSogmCellM);
    EXPECT_NEAR(p.y_m, 1.0, kSogmCellM);
    EXPECT_GT(value, 0.3f);  // a standing person drifts only a little
  }
}

TEST(Sogm, StaticChannelCopiesTheMapOnTheSameLattice) {
  auto grid = std::make_unique<StaticGrid>();
  grid->version = 3;
  grid->occupancy.origin = GridWindow<kStaticGridCells>::centred_on(10.0, 10.0);
  const int32_t ix = lattice_index(11.0), iy = lattice_index(9.0);
  grid->occupancy.at(static_cast<size_t>(ix - grid->occupancy.origin.ix),
                     static_cast<size_t>(iy - grid->occupancy.origin.iy)) = 0.9f;
  auto sogm = std::make_unique<Sogm>();
  SogmForecaster().forecast({}, grid.get(), nullptr, {10.3, 10.1, 0.0}, 5, *sogm);
  EXPECT_FLOAT_EQ(sogm->static_at_lattice(ix, iy), 0.9f);
  EXPECT_FLOAT_EQ(sogm->static_at_lattice(ix + 1, iy), 0.0f);
  EXPECT_EQ(sogm->stamp_ns, 5);
  // Probabilities stay in [0, 1] even with many overlapping people.
  TrackSet crowd;
  for (int i = 0; i < 32; ++i) crowd.tracks.push_back(track(10.3 + 0.01 * i, 10.1, 0.1, 0.0, i % 2 == 0));
  SogmForecaster().forecast(crowd, grid.get(), nullptr, {10.3, 10.1, 0.0}, 0, *sogm);
  for (size_t k = 0; k < kSogmSteps; ++k) {
    for (float v : sogm->dynamic[k]) ASSERT_LE(v, 1.0f);
    for (float v : sogm->movable[k]) ASSERT_LE(v, 1.0f);
  }
}

}  // namespace
}  // namespace ahead::perception

namespace ahead::perception {
namespace {

// The blob's mass is a person's footprint (pi r^2) however uncertain the forecast.
TEST(Sogm, PersonMassIsConservedAsTheForecastSpreads) {
  TrackSet tracks;
  tracks.tracks.push_back(track(0.3, -0.2, 0.4, 0.0, true));
  auto sogm = std::make_unique<Sogm>();
  SogmForecaster().forecast(tracks, nullptr, nullptr, {0, 0, 0}, 0, *sogm);
  const double disc = std::numbers::pi * 0.25 * 0.25;
  for (size_t k = 0; k < kSogmSteps; ++k) {
    double mass = 0;
    for (float v : sogm->dynamic[k]) mass += v * kSogmCellM * kSogmCellM;
    EXPECT_NEAR(mass, disc, 0.12 * disc) << "step " << k;  // within the blob window's cut-off
  }
}

}  // namespace
}  // namespace ahead::perception
