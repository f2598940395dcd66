#include "perception/waypoint_predictor.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "hal/types.hpp"

namespace ahead::perception {
namespace {
constexpr double kBinRad = 2.0 * std::numbers::pi / kHeatAngleBins;
constexpr double kDistanceStepM = (kHeatMaxDistanceM - kHeatMinDistanceM) / (kHeatDistanceBins - 1);
constexpr int kViewWindowBins = 1;  // +-3 deg
}  // namespace

double WaypointPredictor::bin_angle_rad(size_t bin) { return hal::wrap_angle(static_cast<double>(bin) * kBinRad); }
double WaypointPredictor::distance_bin_m(size_t bin) {
  return kHeatMinDistanceM + static_cast<double>(bin) * kDistanceStepM;
}

void WaypointPredictor::describe(double bearing_rad, double distance_m, double beyond_m, double open_width_deg,
                                 rt::FixedString<63>& out) noexcept {
  static const char* const kSectors[] = {"forward", "forward-left", "left",  "back-left",
                                         "back",    "back-right",   "right", "forward-right"};
  double deg = bearing_rad * 180.0 / std::numbers::pi;
  if (deg < 0) deg += 360.0;
  const size_t sector = static_cast<size_t>(std::lround(deg / 45.0)) % 8;
  const char* what = open_width_deg < 30.0 ? "into a narrow passage"
                     : beyond_m > 1.5      ? "towards an opening"
                                           : "towards a wall";
  out.clear();
  out.appendf("%s, %.1f m, %s", kSectors[sector], distance_m, what);
}

size_t WaypointPredictor::predict(const DepthScan& scan, rt::FixedVector<Waypoint, kMaxPaths>& out) noexcept {
  out.clear();
  grid_.build(scan, params_.clearance_m);
  const hal::Pose2D& pose = scan.pose();
  const auto& range = scan.structure_range_m();
  // Heat.
  for (size_t i = 0; i < kHeatAngleBins; ++i) {
    const double a = pose.yaw_rad + bin_angle_rad(i);
    const double c = std::cos(a), s = std::sin(a);
    // Free view along the bearing: the longest of this bin and its neighbours, so the
    // narrow view down a corridor counts in full.
    double view = 0.0;
    for (int k = -kViewWindowBins; k <= kViewWindowBins; ++k) {
      view = std::max<double>(
          view,
          range[(i + kHeatAngleBins + static_cast<size_t>(k + static_cast<int>(kHeatAngleBins))) % kHeatAngleBins]);
    }
    view = std::min(view, params_.openness_range_m);
    const double ahead = 1.0 - params_.forward_bias * std::abs(bin_angle_rad(i)) / std::numbers::pi;
    // Navigable cells of this bearing, and the farthest one: the heat peaks there (up to
    // the preferred distance), so an opening seen only up to its entrance still counts.
    std::array<bool, kHeatDistanceBins> navigable{};
    double reach = 0.0;
    for (size_t j = 0; j < kHeatDistanceBins; ++j) {
      const double d = distance_bin_m(j);
      Point2& p = point_[i][j];
      navigable[j] = d >= params_.min_distance_m &&
                     grid_.snap_to_reachable(pose.x_m + d * c, pose.y_m + d * s, params_.snap_radius_m, p) &&
                     grid_.geodesic_m(p.x_m, p.y_m) <= params_.detour_factor * d + params_.detour_slack_m;
      if (navigable[j]) reach = d;
    }
    const double target = std::min(reach, params_.preferred_distance_m);
    for (size_t j = 0; j < kHeatDistanceBins; ++j) {
      suppressed_[i][j] = false;
      heat_[i][j] = 0.0f;
      if (!navigable[j]) continue;
      const double d = distance_bin_m(j);
      const double x = point_[i][j].x_m, y = point_[i][j].y_m;
      const double z = (d - target) / params_.distance_sigma_m;
      // A long free view along the bearing marks a way on (a corridor, a door, the rest of
      // the room); clearance counts a little.
      const double openness = 0.4 + 0.1 * std::min(1.0, grid_.clearance_at_m(x, y) / params_.open_clearance_m) +
                              0.5 * view / params_.openness_range_m;
      heat_[i][j] = static_cast<float>(std::exp(-0.5 * z * z) * openness * ahead);
    }
  }
  // Greedy non-maximum suppression.
  const int window_a = static_cast<int>(std::lround(params_.nms_angle_deg * std::numbers::pi / 180.0 / kBinRad));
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
      const size_t ii =
          (best_i + kHeatAngleBins + static_cast<size_t>(di + static_cast<int>(kHeatAngleBins))) % kHeatAngleBins;
      for (int jj = 0; jj <= std::min(static_cast<int>(best_j) + window_d, static_cast<int>(kHeatDistanceBins) - 1);
           ++jj) {
        suppressed_[ii][static_cast<size_t>(jj)] = true;
      }
    }
    Waypoint w;
    const Point2& p = point_[best_i][best_j];
    w.bearing_rad = hal::wrap_angle(std::atan2(p.y_m - pose.y_m, p.x_m - pose.x_m) - pose.yaw_rad);
    w.distance_m = std::hypot(p.x_m - pose.x_m, p.y_m - pose.y_m);
    w.heat = best;
    w.free_range_m = range[best_i];
    grid_.path_to(p.x_m, p.y_m, w.path);
    if (w.path.size() < 2) continue;
    // Width of the opening: contiguous bins around best_i whose waypoint at this distance is navigable.
    size_t width_bins = 1;
    for (int side : {1, -1}) {
      for (size_t k = 1; k < kHeatAngleBins / 2; ++k) {
        const size_t b = (best_i + kHeatAngleBins + static_cast<size_t>(side * static_cast<int>(k))) % kHeatAngleBins;
        if (heat_[b][best_j] <= 0.0f) break;
        ++width_bins;
      }
    }
    describe(w.bearing_rad, w.distance_m, w.free_range_m - w.distance_m, static_cast<double>(width_bins) * 3.0,
             w.direction);
    out.push_back(w);
  }
  return out.size();
}

}  // namespace ahead::perception
