#include "planning/safety_reflex.hpp"

#include <algorithm>
#include <cmath>

namespace ahead::planning {

bool SafetyReflex::should_stop(const perception::Sogm& sogm, const hal::Pose2D& pose,
                               const hal::VelocityCommand& command) const noexcept {
  if (command.linear_mps < params_.min_speed_mps) return false;
  constexpr auto n = static_cast<int32_t>(perception::Sogm::kN);
  const double people_r = params_.robot_radius_m + params_.person_radius_m;
  const double static_r = params_.robot_radius_m + params_.static_margin_m;
  const auto cells_per_person = static_cast<float>(kSogmCellM * kSogmCellM /
                                                   (M_PI * params_.person_radius_m * params_.person_radius_m));
  for (int i = 1; i <= params_.samples; ++i) {
    const double t = params_.horizon_s * i / params_.samples;
    const double yaw = pose.yaw_rad + command.angular_radps * t;
    const double x = pose.x_m + command.linear_mps * t * std::cos(0.5 * (pose.yaw_rad + yaw));
    const double y = pose.y_m + command.linear_mps * t * std::sin(0.5 * (pose.yaw_rad + yaw));
    float people = 0.0f, wall = 0.0f;
    const double reach = std::max(people_r, static_r);
    for (int32_t iy = perception::lattice_index(y - reach); iy <= perception::lattice_index(y + reach); ++iy) {
      for (int32_t ix = perception::lattice_index(x - reach); ix <= perception::lattice_index(x + reach); ++ix) {
        const int32_t col = ix - sogm.origin.ix, row = iy - sogm.origin.iy;
        if (col < 0 || row < 0 || col >= n || row >= n) continue;
        const double d = std::hypot(perception::lattice_center_m(ix) - x, perception::lattice_center_m(iy) - y);
        const size_t cell = static_cast<size_t>(row * n + col);
        if (d <= people_r) people += sogm.movable[0][cell] + sogm.dynamic[0][cell];
        if (d <= static_r) wall = std::max(wall, sogm.static_occupancy[cell]);
      }
    }
    if (people * cells_per_person >= params_.people_threshold || wall >= params_.static_threshold) return true;
  }
  return false;
}

}  // namespace ahead::planning
