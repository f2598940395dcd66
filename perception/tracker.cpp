#include "perception/tracker.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace ahead::perception {

void PeopleTracker::reset() noexcept {
  count_ = 0;
  next_id_ = 1;
  last_ns_ = 0;
}

void PeopleTracker::predict(Filter& f, int64_t now_ns) const noexcept {
  const double dt = static_cast<double>(now_ns - f.stamp_ns) * 1e-9;
  if (dt <= 0) return;
  Eigen::Matrix4d F = Eigen::Matrix4d::Identity();
  F(0, 2) = F(1, 3) = dt;
  const double q = params_.acceleration_sigma_mps2 * params_.acceleration_sigma_mps2;
  Eigen::Matrix4d Q = Eigen::Matrix4d::Zero();
  Q(0, 0) = Q(1, 1) = q * dt * dt * dt / 3.0;
  Q(0, 2) = Q(2, 0) = Q(1, 3) = Q(3, 1) = q * dt * dt / 2.0;
  Q(2, 2) = Q(3, 3) = q * dt;
  f.x = F * f.x;
  f.P = F * f.P * F.transpose() + Q;
  f.stamp_ns = now_ns;
}

void PeopleTracker::update(const DetectionList& detections, int64_t now_ns) noexcept {
  for (size_t i = 0; i < count_; ++i) predict(filters_[i], now_ns);
  // Greedy association: repeatedly take the closest (track, detection) pair in the gate.
  std::array<bool, kMaxTracks> track_used{};
  std::array<bool, kMaxDetections> detection_used{};
  for (;;) {
    double best = params_.gate_m;
    size_t best_t = kMaxTracks, best_d = kMaxDetections;
    for (size_t t = 0; t < count_; ++t) {
      if (track_used[t]) continue;
      for (size_t d = 0; d < detections.size(); ++d) {
        if (detection_used[d]) continue;
        const double dist =
            std::hypot(filters_[t].x(0) - detections[d].position.x_m, filters_[t].x(1) - detections[d].position.y_m);
        if (dist < best) {
          best = dist;
          best_t = t;
          best_d = d;
        }
      }
    }
    if (best_t == kMaxTracks) break;
    track_used[best_t] = detection_used[best_d] = true;
    Filter& f = filters_[best_t];
    // Kalman update with a position measurement.
    const double r = params_.measurement_sigma_m * params_.measurement_sigma_m;
    const Eigen::Vector2d z(detections[best_d].position.x_m, detections[best_d].position.y_m);
    const Eigen::Vector2d innovation = z - f.x.head<2>();
    Eigen::Matrix2d S = f.P.topLeftCorner<2, 2>();
    S(0, 0) += r;
    S(1, 1) += r;
    const Eigen::Matrix<double, 4, 2> K = f.P.leftCols<2>() * S.inverse();
    f.x += K * innovation;
    f.P = (Eigen::Matrix4d::Identity() - K * Eigen::Matrix<double, 2, 4>::Identity()) * f.P;
    f.last_update_ns = now_ns;
    f.radius_m = 0.7 * f.radius_m + 0.3 * detections[best_d].radius_m;
    if (f.hits < 0xffff) ++f.hits;
    const double speed = f.x.tail<2>().norm();
    f.moving = f.moving ? speed > params_.moving_off_mps : speed > params_.moving_on_mps;
  }
  // Drop tracks that coasted too long (compacting keeps the order deterministic).
  size_t kept = 0;
  for (size_t i = 0; i < count_; ++i) {
    if (static_cast<double>(now_ns - filters_[i].last_update_ns) * 1e-9 <= params_.coast_timeout_s) {
      filters_[kept++] = filters_[i];
    }
  }
  count_ = kept;
  // New tentative tracks for the unassociated detections.
  const double v0 = params_.initial_velocity_sigma_mps * params_.initial_velocity_sigma_mps;
  const double r0 = params_.measurement_sigma_m * params_.measurement_sigma_m;
  for (size_t d = 0; d < detections.size() && count_ < kMaxTracks; ++d) {
    if (detection_used[d]) continue;
    Filter& f = filters_[count_++];
    f = Filter{};
    f.x << detections[d].position.x_m, detections[d].position.y_m, 0.0, 0.0;
    f.P = Eigen::Vector4d(r0, r0, v0, v0).asDiagonal();
    f.stamp_ns = f.last_update_ns = now_ns;
    f.radius_m = detections[d].radius_m;
    f.id = next_id_++;
    f.hits = 1;
  }
  last_ns_ = now_ns;
}

Track PeopleTracker::to_track(const Filter& f, int64_t now_ns) const noexcept {
  Filter p = f;
  predict(p, now_ns);
  Track t;
  t.id = p.id;
  t.position = {p.x(0), p.x(1)};
  t.velocity_mps = {p.x(2), p.x(3)};
  t.position_var_m2 = 0.5 * (p.P(0, 0) + p.P(1, 1));
  t.velocity_var_m2ps2 = 0.5 * (p.P(2, 2) + p.P(3, 3));
  t.radius_m = p.radius_m;
  t.last_update_ns = p.last_update_ns;
  t.hits = p.hits;
  t.confirmed = p.hits >= params_.confirm_hits;
  t.moving = p.moving;
  return t;
}

void PeopleTracker::snapshot(int64_t now_ns, TrackSet& out) const noexcept {
  out.stamp_ns = now_ns;
  out.tracks.clear();
  for (size_t i = 0; i < count_; ++i) {
    const Track t = to_track(filters_[i], now_ns);
    if (t.confirmed) out.tracks.push_back(t);
  }
}

}  // namespace ahead::perception
