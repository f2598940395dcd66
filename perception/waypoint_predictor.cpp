#include "perception/waypoint_predictor.hpp"

#include <algorithm>
#include <cmath>

#include "hal/types.hpp"

namespace ahead::perception {
namespace {
constexpr double kBinRad = 2.0 * M_PI / kHeatAngleBins;
constexpr double kDistanceStepM = (kHeatMaxDistanceM - kHeatMinDistanceM) / (kHeatDistanceBins - 1);
constexpr int kOpennessWindowBins = 4;  // +-12 deg
}  // namespace

double WaypointPredictor::bin_angle_rad(size_t bin) { return hal::wrap_angle(static_cast<double>(bin) * kBinRad); }
double WaypointPredictor::distance_bin_m(size_t bin) { return kHeatMinDistanceM + static_cast<double>(bin) * kDistanceStepM; }

void WaypointPredictor::describe(double bearing_rad, double distance_m, double beyond_m, double open_width_deg,
                                 rt::FixedString<63>& out) noexcept {
  static const char* const kSectors[] = {"forward",      "forward-left", "left",  "back-left",
                                         "back",         "back-right",   "right", "forward-right"};
  double deg = bearing_rad * 180.0 / M_PI;
  if (deg < 0) deg += 360.0;
  const size_t sector = static_cast<size_t>(std::lround(deg / 45.0)) % 8;
  const char* what = open_width_deg < 30.0 ? "into a narrow passage"
                     : beyond_m > 1.5      ? "towards an opening"
                                           : "towards a wall";
  out.clear();
  out.appendf("%s, %.1f m, %s", kSectors[sector], distance_m, what);
}

size_t WaypointPredictor::predict(const std::array<float, kHeatAngleBins>& structure_range_m,
                                  rt::FixedVector<Waypoint, kMaxPaths>& out) noexcept {
  out.clear();
  const double rc = params_.clearance_m;
  // Free distance along each bin: where the corridor of half-width rc first meets a
  // structure return (one return per bin, at its nearest range).
  static const auto kDelta = [] {  // cos and |sin| of the angle between two bins, by offset
    std::array<std::pair<double, double>, kHeatAngleBins> t{};
    for (size_t k = 0; k < kHeatAngleBins; ++k) t[k] = {std::cos(bin_angle_rad(k)), std::abs(std::sin(bin_angle_rad(k)))};
    return t;
  }();
  for (size_t i = 0; i < kHeatAngleBins; ++i) {
    double free = structure_range_m[i];
    for (size_t b = 0; b < kHeatAngleBins; ++b) {
      const auto& [cos_d, sin_d] = kDelta[(b + kHeatAngleBins - i) % kHeatAngleBins];
      const double r = structure_range_m[b];
      const double along = r * cos_d, across = r * sin_d;
      if (along <= 0.0 || across >= rc) continue;
      free = std::min(free, along - std::sqrt(rc * rc - across * across));
    }
    free_distance_m_[i] = static_cast<float>(std::max(0.0, free));
  }
  // Heat.
  for (size_t i = 0; i < kHeatAngleBins; ++i) {
    const double free = free_distance_m_[i];
    const double reachable = std::min(free - rc, kHeatMaxDistanceM);
    const double target = std::min(reachable, params_.preferred_distance_m);
    // Openness averaged over the neighbouring bins, so the middle of an opening wins
    // over its edges.
    double around = 0.0;
    for (int k = -kOpennessWindowBins; k <= kOpennessWindowBins; ++k) {
      around += std::min<double>(free_distance_m_[(i + kHeatAngleBins + static_cast<size_t>(k + static_cast<int>(kHeatAngleBins))) %
                                                  kHeatAngleBins],
                                 params_.openness_range_m);
    }
    around /= 2 * kOpennessWindowBins + 1;
    const double openness = 0.5 + 0.5 * around / params_.openness_range_m;
    const double ahead = 1.0 - params_.forward_bias * std::abs(bin_angle_rad(i)) / M_PI;
    for (size_t j = 0; j < kHeatDistanceBins; ++j) {
      const double d = distance_bin_m(j);
      const double z = (d - target) / params_.distance_sigma_m;
      heat_[i][j] = d <= reachable && d >= params_.min_distance_m
                        ? static_cast<float>(std::exp(-0.5 * z * z) * openness * ahead)
                        : 0.0f;
      suppressed_[i][j] = false;
    }
  }
  // Greedy non-maximum suppression.
  const int window_a = static_cast<int>(std::lround(params_.nms_angle_deg * M_PI / 180.0 / kBinRad));
  const int window_d = static_cast<int>(std::lround(params_.nms_distance_m / kDistanceStepM));
  while (!out.full()) {
    size_t best_i = 0, best_j = 0;
    float best = -1.0f;
    for (size_t i = 0; i < kHeatAngleBins; ++i) {
      for (size_t j = 0; j < kHeatDistanceBins; ++j) {
        if (!suppressed_[i][j] && heat_[i][j] > best) {
          best = heat_[i][j];
          best_i = i;
          best_j = j;
        }
      }
    }
    if (best < params_.min_heat) break;
    for (int di = -window_a; di <= window_a; ++di) {
      const size_t ii = (best_i + kHeatAngleBins + static_cast<size_t>(di + static_cast<int>(kHeatAngleBins))) % kHeatAngleBins;
      for (int jj = 0; jj <= std::min(static_cast<int>(best_j) + window_d, static_cast<int>(kHeatDistanceBins) - 1); ++jj) {
        suppressed_[ii][static_cast<size_t>(jj)] = true;
      }
    }
    Waypoint w;
    w.bearing_rad = bin_angle_rad(best_i);
    w.distance_m = distance_bin_m(best_j);
    w.heat = best;
    w.free_range_m = structure_range_m[best_i];
    // Width of the opening: contiguous bins around best_i free at least to the waypoint.
    size_t width_bins = 1;
    for (size_t k = 1; k < kHeatAngleBins / 2 && free_distance_m_[(best_i + k) % kHeatAngleBins] >= w.distance_m; ++k) ++width_bins;
    for (size_t k = 1; k < kHeatAngleBins / 2 && free_distance_m_[(best_i + kHeatAngleBins - k) % kHeatAngleBins] >= w.distance_m; ++k) {
      ++width_bins;
    }
    describe(w.bearing_rad, w.distance_m, w.free_range_m - w.distance_m, static_cast<double>(width_bins) * 3.0, w.direction);
    out.push_back(w);
  }
  return out.size();
}

}  // namespace ahead::perception
