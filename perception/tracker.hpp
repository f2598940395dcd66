// Multi-person tracker: constant-velocity Kalman filter per track (state x, y, vx, vy),
// greedy nearest-neighbour association inside a gate, tentative tracks confirmed after
// a few hits and dropped after a coasting timeout. At most kMaxTracks, preallocated.
#pragma once

#include <array>

#include <Eigen/Core>

#include "perception/detector.hpp"
#include "perception/types.hpp"

namespace ahead::perception {

struct TrackerParams {
  double gate_m = 1.0;  // association distance
  double measurement_sigma_m = 0.08;
  double acceleration_sigma_mps2 = 1.0;  // process noise (white acceleration)
  double initial_velocity_sigma_mps = 1.0;
  int confirm_hits = 2;
  double coast_timeout_s = 1.0;  // drop a track not seen for this long
  double moving_on_mps = 0.3;    // speed hysteresis for moving vs standing
  double moving_off_mps = 0.2;
};

class PeopleTracker {
 public:
  explicit PeopleTracker(const TrackerParams& params = {}) : params_(params) {}
  void reset() noexcept;
  // Predicts every track to now_ns and updates with the detections of a frame.
  void update(const DetectionList& detections, int64_t now_ns) noexcept;
  // Current estimates, predicted to now_ns (confirmed tracks only).
  void snapshot(int64_t now_ns, TrackSet& out) const noexcept;
  size_t size() const { return count_; }

 private:
  struct Filter {
    Eigen::Vector4d x = Eigen::Vector4d::Zero();
    Eigen::Matrix4d P = Eigen::Matrix4d::Identity();
    int64_t stamp_ns = 0;        // time of x, P
    int64_t last_update_ns = 0;  // time of the last measurement
    double radius_m = 0.25;
    uint16_t id = 0;
    uint16_t hits = 0;
    bool moving = false;
  };
  void predict(Filter& f, int64_t now_ns) const noexcept;
  Track to_track(const Filter& f, int64_t now_ns) const noexcept;

  TrackerParams params_;
  std::array<Filter, kMaxTracks> filters_{};
  size_t count_ = 0;
  uint16_t next_id_ = 1;
  int64_t last_ns_ = 0;
};

}  // namespace ahead::perception
