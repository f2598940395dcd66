#include "perception/sogm.hpp"

#include <algorithm>
#include <cmath>

namespace ahead::perception {

// Adds one person blob: p(c) = exp(-d^2 / 2 s^2) * min(1, r^2 / 2 s^2), s^2 = sigma2 + r^2 / 2:
// like a disc of radius r when certain (p = 1 in the middle, 0.37 at the rim), spreading
// and fading as the position gets uncertain, its mass (integral) always the disc's
// area pi r^2, so summing p over a region gives the expected share of the person in it.
// Combined with what is there by probabilistic OR.
void SogmForecaster::stamp(std::array<float, Sogm::kCellCount>& layer, const GridIndex& origin, double x, double y,
                           double radius, double sigma2) noexcept {
  constexpr auto n = static_cast<int32_t>(Sogm::kN);
  const double s2 = sigma2 + 0.5 * radius * radius;
  const double peak = std::min(1.0, radius * radius / (2 * s2));
  const double half = std::min(params_.cutoff_sigmas * std::sqrt(s2), params_.max_window_m);
  const int32_t c0 = std::max(0, lattice_index(x - half) - origin.ix);
  const int32_t c1 = std::min(n - 1, lattice_index(x + half) - origin.ix);
  const int32_t r0 = std::max(0, lattice_index(y - half) - origin.iy);
  const int32_t r1 = std::min(n - 1, lattice_index(y + half) - origin.iy);
  if (c0 > c1 || r0 > r1) return;
  float gx[Sogm::kN], gy[Sogm::kN];
  for (int32_t c = c0; c <= c1; ++c) {
    const double dx = lattice_center_m(origin.ix + c) - x;
    gx[c] = static_cast<float>(std::exp(-dx * dx / (2 * s2)));
  }
  for (int32_t r = r0; r <= r1; ++r) {
    const double dy = lattice_center_m(origin.iy + r) - y;
    gy[r] = static_cast<float>(peak * std::exp(-dy * dy / (2 * s2)));
  }
  for (int32_t r = r0; r <= r1; ++r) {
    float* row = layer.data() + static_cast<size_t>(r) * Sogm::kN;
    for (int32_t c = c0; c <= c1; ++c) {
      const float p = gx[c] * gy[r];
      row[c] = 1.0f - (1.0f - row[c]) * (1.0f - p);
    }
  }
}

void SogmForecaster::forecast(const TrackSet& tracks, const StaticGrid* static_map, const DepthScan* scan,
                              const hal::Pose2D& pose, int64_t now_ns, Sogm& out) noexcept {
  out.stamp_ns = now_ns;
  out.origin = GridWindow<Sogm::kN>::centred_on(pose.x_m, pose.y_m);
  const bool have_map = static_map != nullptr && static_map->version > 0;
  const bool scan_aligned = scan != nullptr;
  for (size_t row = 0; row < Sogm::kN; ++row) {
    for (size_t col = 0; col < Sogm::kN; ++col) {
      const int32_t ix = out.origin.ix + static_cast<int32_t>(col), iy = out.origin.iy + static_cast<int32_t>(row);
      float occupancy = have_map ? static_map->occupancy.at_lattice(ix, iy) : 0.0f;
      if (scan_aligned) {
        const int32_t sc = ix - scan->bev_origin().ix, sr = iy - scan->bev_origin().iy;
        if (!have_map && sc >= 0 && sr >= 0 && sc < static_cast<int32_t>(Sogm::kN) &&
            sr < static_cast<int32_t>(Sogm::kN) &&
            scan->structure_cell(static_cast<size_t>(sc), static_cast<size_t>(sr))) {
          occupancy = params_.structure_occupancy;
        }
      }
      out.static_occupancy[row * Sogm::kN + col] = occupancy;
    }
  }
  for (size_t k = 0; k < kSogmSteps; ++k) {
    out.movable[k].fill(0.0f);
    out.dynamic[k].fill(0.0f);
  }
  const double tracks_age_s = static_cast<double>(now_ns - tracks.stamp_ns) * 1e-9;
  for (const Track& t : tracks.tracks) {
    for (size_t k = 0; k < kSogmSteps; ++k) {
      const double dt = Sogm::step_time_s(k) + tracks_age_s;
      if (t.moving) {
        const double spread = params_.manoeuvre_sigma_mps * dt;
        const double sigma2 = t.position_var_m2 + t.velocity_var_m2ps2 * dt * dt + spread * spread;
        stamp(out.dynamic[k], out.origin, t.position.x_m + t.velocity_mps.x_m * dt,
              t.position.y_m + t.velocity_mps.y_m * dt, t.radius_m, sigma2);
      } else {
        const double drift = params_.standing_drift_mps * dt;
        stamp(out.movable[k], out.origin, t.position.x_m, t.position.y_m, t.radius_m,
              t.position_var_m2 + drift * drift);
      }
    }
  }
}

}  // namespace ahead::perception
