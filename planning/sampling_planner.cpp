#include "planning/sampling_planner.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace ahead::planning {

hal::VelocityCommand SamplingPlanner::plan(const hal::OdometrySample& odometry, const hal::Point2& guide,
                                           const perception::LocalGrid& grid, const perception::DetectionList& people,
                                           const perception::Sogm& sogm) const noexcept {
  const SamplingParams& p = params_;
  const hal::Pose2D& pose = odometry.pose;
  const double v0 = odometry.linear_mps, w0 = odometry.angular_radps;
  const double v_lo = std::max(0.0, v0 - limits_.max_linear_accel_mps2 * p.window_s);
  const double v_hi = std::min(limits_.max_linear_mps, v0 + limits_.max_linear_accel_mps2 * p.window_s);
  const double w_lo = std::max(-limits_.max_angular_radps, w0 - limits_.max_angular_accel_radps2 * p.window_s);
  const double w_hi = std::min(limits_.max_angular_radps, w0 + limits_.max_angular_accel_radps2 * p.window_s);
  const double horizon = mode_ == PeopleCost::kAnticipatory ? p.anticipatory_horizon_s : p.horizon_s;
  const double start_goal = std::hypot(guide.x_m - pose.x_m, guide.y_m - pose.y_m);  // once per plan
  const auto person_share =
      static_cast<float>(kSogmCellM * kSogmCellM / (std::numbers::pi * p.person_radius_m * p.person_radius_m));
  const double footprint_m = p.robot_radius_m + p.person_radius_m, footprint_sq = footprint_m * footprint_m;
  const double sogm_age_s = static_cast<double>(odometry.stamp_ns - sogm.stamp_ns) * 1e-9;

  double best_score = -std::numeric_limits<double>::infinity();
  hal::VelocityCommand best;
  best.stamp_ns = odometry.stamp_ns;
  for (int i = 0; i < p.linear_samples; ++i) {
    const double v = p.linear_samples > 1 ? v_lo + (v_hi - v_lo) * i / (p.linear_samples - 1) : v_hi;
    for (int j = 0; j < p.angular_samples; ++j) {
      const double w = p.angular_samples > 1 ? w_lo + (w_hi - w_lo) * j / (p.angular_samples - 1) : 0.0;
      double x = pose.x_m, y = pose.y_m, yaw = pose.yaw_rad;
      double min_clearance = 1e9, people_cost = 0.0, forecast_cost = 0.0;
      bool collides = false;
      for (double t = p.step_s; t <= horizon + 1e-9 && !collides; t += p.step_s) {
        yaw += w * p.step_s;
        x += v * p.step_s * std::cos(yaw);
        y += v * p.step_s * std::sin(yaw);
        const double clearance = grid.clearance_at_m(x, y);
        if (v > 0.0 && clearance < p.min_clearance_m) collides = true;
        min_clearance = std::min(min_clearance, clearance);
        // The forecast step nearest to this instant (the SOGM starts 0.5 s ahead);
        // before it, and over the whole horizon for the reactive mode, the people seen now.
        const double ahead = t + sogm_age_s;
        if (mode_ == PeopleCost::kReactive || ahead < 0.5 * kSogmStepS) {
          for (const perception::Detection& d : people) {
            const double dx = d.position.x_m - x, dy = d.position.y_m - y;
            const double gap = std::sqrt(dx * dx + dy * dy) - d.radius_m - p.robot_radius_m;
            if (gap < 0.0 && v > 0.0) collides = true;
            if (gap < p.inflation_m) people_cost = std::max(people_cost, 1.0 - gap / p.inflation_m);
          }
          continue;
        }
        const size_t step =
            std::min<size_t>(kSogmSteps - 1, static_cast<size_t>(std::max(0.0, std::round(ahead / kSogmStepS) - 1)));
        float mass = 0.0f;
        for (int32_t iy = perception::lattice_index(y - footprint_m); iy <= perception::lattice_index(y + footprint_m);
             ++iy) {
          const double cy = perception::lattice_center_m(iy) - y;
          for (int32_t ix = perception::lattice_index(x - footprint_m);
               ix <= perception::lattice_index(x + footprint_m); ++ix) {
            const double cx = perception::lattice_center_m(ix) - x;
            if (cx * cx + cy * cy <= footprint_sq) mass += sogm.people_at_lattice(step, ix, iy);
          }
        }
        const double share = mass * person_share;  // expected people overlapping the robot
        // Entering where a person is most likely soon is a collision, as in the reactive mode.
        if (v > 0.0 && ahead <= p.forecast_collision_horizon_s && share >= p.forecast_collision_share) collides = true;
        // Nearer in time weighs more (the forecast is surer then).
        forecast_cost += share * p.step_s / (1.0 + ahead);
      }
      if (collides) continue;
      const double progress = start_goal - std::hypot(guide.x_m - x, guide.y_m - y);
      const double score = p.goal_weight * progress + p.clearance_weight * std::min(min_clearance, 0.5) +
                           p.speed_weight * v - p.people_weight * (people_cost + forecast_cost);
      if (score > best_score) {
        best_score = score;
        best.linear_mps = v;
        best.angular_radps = w;
      }
    }
  }
  return best;  // zero when every sample collided
}

}  // namespace ahead::planning
