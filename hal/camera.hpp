// Camera data: the panorama geometry and frames. Plain data, shared by the HAL
// interface (hal/sensors.hpp) and the perception cores.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <numbers>

#include <opencv2/core.hpp>

#include "hal/types.hpp"

namespace ahead::hal {

// The panorama geometry (VLN-CE convention): `views` pinhole cameras at the camera
// height, view i looking at yaw offset i * view_spacing_rad (counter-clockwise) from the
// robot's heading; square pixels; pitch 0.
struct CameraSpec {
  static constexpr int kMaxViews = 12;
  int views = 12;
  int width_px = 64;
  int height_px = 64;
  double hfov_rad = std::numbers::pi / 2;          // 90 deg
  double view_spacing_rad = std::numbers::pi / 6;  // 30 deg
  double camera_height_m = 1.5;
  double min_depth_m = 0.1;   // closer returns read as 0 (no data)
  double max_depth_m = 10.0;  // farther returns read as 0 (no data)

  double focal_px() const { return 0.5 * width_px / std::tan(0.5 * hfov_rad); }
  double center_x_px() const { return 0.5 * width_px; }
  double center_y_px() const { return 0.5 * height_px; }
  double view_yaw_rad(int view) const { return view * view_spacing_rad; }
  // Pixel geometry, shared by the renderer and the depth scan: the tangent of column c's
  // horizontal angle right of the view axis, and the tangent of pixel (c, r)'s elevation
  // above the horizon (r counts down from the top row).
  double column_tan(int c) const { return (c + 0.5 - center_x_px()) / focal_px(); }
  double tan_elevation(int c, int r) const {
    const double x = column_tan(c);
    return (center_y_px() - (r + 0.5)) / focal_px() / std::sqrt(1.0 + x * x);
  }
};

struct PanoramaFrame {
  int64_t stamp_ns = 0;
  uint64_t sequence = 0;  // increments with every new frame from the sensor
  Pose2D pose;            // odometry pose at capture
  CameraSpec spec;
  // Depth is z-depth (along each view's optical axis) in metres, CV_32FC1; 0 or NaN
  // means no return. RGB is CV_8UC3 (BGR).
  std::array<cv::Mat, CameraSpec::kMaxViews> depth_m;
  std::array<cv::Mat, CameraSpec::kMaxViews> rgb;

  // Configure time: allocates every view once.
  void allocate(const CameraSpec& camera) {
    spec = camera;
    for (int v = 0; v < camera.views; ++v) {
      depth_m[static_cast<size_t>(v)].create(camera.height_px, camera.width_px, CV_32FC1);
      rgb[static_cast<size_t>(v)].create(camera.height_px, camera.width_px, CV_8UC3);
    }
  }
};

}  // namespace ahead::hal
