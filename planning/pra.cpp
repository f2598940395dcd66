#include "planning/pra.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace ahead::planning {

const char* risk_level_name(RiskLevel level) {
  switch (level) {
    case RiskLevel::kNone: return "none";
    case RiskLevel::kLow: return "low";
    case RiskLevel::kMedium: return "medium";
    case RiskLevel::kHigh: return "high";
  }
  return "?";
}

const char* obstacle_source_name(ObstacleSource source) {
  switch (source) {
    case ObstacleSource::kStatic: return "static";
    case ObstacleSource::kMovable: return "movable";
    case ObstacleSource::kDynamic: return "dynamic";
  }
  return "?";
}

std::array<float, kRiskLevels> level_logits(double peak_risk, const AnalyticPraParams& p) noexcept {
  // Distance from r to each level's band, in units of 0.05: 0 inside the band.
  const double lo[kRiskLevels] = {-1e9, p.low_at, p.medium_at, p.high_at};
  const double hi[kRiskLevels] = {p.low_at, p.medium_at, p.high_at, 1e9};
  std::array<float, kRiskLevels> z{};
  for (size_t c = 0; c < kRiskLevels; ++c) {
    const double outside =
        peak_risk < lo[c] ? lo[c] - peak_risk : (peak_risk >= hi[c] ? peak_risk - hi[c] + 1e-6 : 0.0);
    z[c] = static_cast<float>(-outside / 0.05);
  }
  return z;
}

float arrival_alignment(const AnalyticPraParams& p, double arrival_s, size_t step) noexcept {
  const double sigma = p.arrival_sigma_s + p.arrival_sigma_per_s * std::max(0.0, arrival_s);
  const double dt = perception::Sogm::step_time_s(step) - arrival_s;
  return static_cast<float>(std::exp(-0.5 * dt * dt / (sigma * sigma)));
}

namespace {

// Calls f(cell index) for the SOGM cells whose centre lies within radius of (x, y).
template <typename F>
void for_cells_in_cylinder(const perception::Sogm& sogm, double x, double y, double radius, F&& f) noexcept {
  constexpr auto n = static_cast<int32_t>(perception::Sogm::kN);
  const int32_t c0 = std::max(0, perception::lattice_index(x - radius) - sogm.origin.ix);
  const int32_t c1 = std::min(n - 1, perception::lattice_index(x + radius) - sogm.origin.ix);
  const int32_t r0 = std::max(0, perception::lattice_index(y - radius) - sogm.origin.iy);
  const int32_t r1 = std::min(n - 1, perception::lattice_index(y + radius) - sogm.origin.iy);
  const double r2 = radius * radius;
  for (int32_t row = r0; row <= r1; ++row) {
    const double dy = perception::lattice_center_m(sogm.origin.iy + row) - y;
    for (int32_t col = c0; col <= c1; ++col) {
      const double dx = perception::lattice_center_m(sogm.origin.ix + col) - x;
      if (dx * dx + dy * dy <= r2) f(static_cast<size_t>(row * n + col));
    }
  }
}

}  // namespace

size_t AnalyticPra::associate(const perception::Sogm& sogm, const perception::PathSet& paths,
                              std::array<PraHeads, kMaxPaths>& heads) noexcept {
  const double r_people = people_cylinder_m(), r_static = static_cylinder_m();
  // Cell area over a person's mass in the SOGM (pi r^2): converts summed cells to persons.
  const auto cells_per_person = static_cast<float>(
      kSogmCellM * kSogmCellM / (std::numbers::pi * params_.person_radius_m * params_.person_radius_m));
  // Forecast steps are at sogm time + step_time; paths start at their own stamp.
  const double path_age_s = static_cast<double>(sogm.stamp_ns - paths.stamp_ns) * 1e-9;
  for (size_t k = 0; k < paths.paths.size(); ++k) {
    const perception::CandidatePath& path = paths.paths[k];
    PraHeads& h = heads[k];
    h = PraHeads{};
    std::array<float, kObstacleSources> source_peak{};
    float peak = 0.0f;
    for (size_t l = 0; l < kKeypoints; ++l) {
      const perception::Keypoint& kp = path.keypoints[l];
      const double arrival_s = kp.arrival_s - path_age_s;  // from the forecast's "now"
      float wall = 0.0f;
      for_cells_in_cylinder(sogm, kp.position.x_m, kp.position.y_m, r_static,
                            [&](size_t i) { wall = std::max(wall, sogm.static_occupancy[i]); });
      float best_u = 0.0f;
      for (size_t j = 0; j < kSogmSteps; ++j) {
        float movable = 0.0f, dynamic = 0.0f;
        for_cells_in_cylinder(sogm, kp.position.x_m, kp.position.y_m, r_people, [&](size_t i) {
          movable += sogm.movable[j][i];
          dynamic += sogm.dynamic[j][i];
        });
        movable = std::min(1.0f, movable * cells_per_person);
        dynamic = std::min(1.0f, dynamic * cells_per_person);
        const float sources[kObstacleSources] = {wall, movable, dynamic};
        const float occupied = 1.0f - (1.0f - wall) * (1.0f - movable) * (1.0f - dynamic);
        ObstacleSource dominant = ObstacleSource::kStatic;
        for (size_t c = 1; c < kObstacleSources; ++c) {
          if (sources[c] > sources[static_cast<size_t>(dominant)]) dominant = static_cast<ObstacleSource>(c);
        }
        const float align = arrival_alignment(params_, arrival_s, j);
        h.U[l][j] = occupied;
        h.U_source[l][j] = dominant;
        h.U_aligned[l][j] = occupied * align;
        best_u = std::max(best_u, h.U_aligned[l][j]);
        for (size_t c = 0; c < kObstacleSources; ++c) source_peak[c] = std::max(source_peak[c], sources[c] * align);
      }
      h.u[l] = best_u;
      peak = std::max(peak, best_u);
    }
    h.z_lvl = level_logits(peak, params_);
    for (size_t c = 0; c < kObstacleSources; ++c) {
      // Logit of the source's peak aligned occupancy, shifted so 0 is the flag threshold.
      const double p = std::clamp<double>(source_peak[c], 1e-4, 1.0 - 1e-4);
      h.z_obs[c] = static_cast<float>(std::log(p / (1 - p)) - std::log(params_.source_at / (1 - params_.source_at)));
    }
  }
  return paths.paths.size();
}

}  // namespace ahead::planning
