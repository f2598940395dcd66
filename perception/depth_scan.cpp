#include "perception/depth_scan.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>

namespace ahead::perception {
namespace {
constexpr double kBinRad = 2.0 * std::numbers::pi / kHeatAngleBins;
}

void DepthScan::configure(const hal::CameraSpec& camera, const DepthScanParams& params) {
  camera_ = camera;
  params_ = params;
  const int w = camera.width_px, h = camera.height_px;
  column_offset_rad_.resize(static_cast<size_t>(w));
  column_range_scale_.resize(static_cast<size_t>(w));
  pixel_tan_elevation_.resize(static_cast<size_t>(w * h));
  for (int c = 0; c < w; ++c) {
    const double x = camera.column_tan(c);
    column_offset_rad_[static_cast<size_t>(c)] = static_cast<float>(-std::atan(x));
    column_range_scale_[static_cast<size_t>(c)] = static_cast<float>(std::sqrt(1.0 + x * x));
    for (int r = 0; r < h; ++r) {
      pixel_tan_elevation_[static_cast<size_t>(c * h + r)] = static_cast<float>(camera.tan_elevation(c, r));
    }
  }
  hits_.resize(static_cast<size_t>(camera.views * w * h));
  column_azimuth_rad_.resize(static_cast<size_t>(camera.views * w));
  column_free_m_.resize(static_cast<size_t>(camera.views * w));
  for (int v = 0; v < camera.views; ++v) {
    for (int c = 0; c < w; ++c) {
      column_azimuth_rad_[static_cast<size_t>(v * w + c)] =
          static_cast<float>(camera.view_yaw_rad(v) + column_offset_rad_[static_cast<size_t>(c)]);
    }
  }
  map_points_.clear();
  map_points_.reserve(params.max_map_points);
}

DepthScanStats DepthScan::process(const hal::PanoramaFrame& frame) noexcept {
  DepthScanStats stats;
  pose_ = frame.pose;
  bev_origin_ = GridWindow<kBevCells>::centred_on(pose_.x_m, pose_.y_m);
  band_count_.fill(0);
  candidate_count_.fill(0);
  candidate_sum_x_.fill(0.0);
  candidate_sum_y_.fill(0.0);
  const int w = camera_.width_px, h = camera_.height_px;
  const double eye = camera_.camera_height_m;
  const auto n = static_cast<int32_t>(kBevCells);
  size_t hit_count = 0, structure_hits = 0;
  const float max_range = static_cast<float>(params_.max_range_m);
  structure_range_m_.fill(max_range);
  near_range_m_.fill(max_range);
  const float blind_tan = static_cast<float>(-eye / params_.blind_floor_range_m);

  // Locals: the hit stores below could alias the members, which would be reloaded per pixel.
  const DepthScanParams p = params_;
  const double min_depth = camera_.min_depth_m, max_depth = camera_.max_depth_m;
  const hal::Pose2D pose = pose_;
  const GridIndex origin = bev_origin_;
  PixelHit* const hits = hits_.data();
  const float* const tan_elevation_of = pixel_tan_elevation_.data();

  for (int v = 0; v < camera_.views; ++v) {
    const cv::Mat& depth = frame.depth_m[static_cast<size_t>(v)];
    const double view_yaw = camera_.view_yaw_rad(v);
    for (int c = 0; c < w; ++c) {
      const double azimuth = view_yaw + column_offset_rad_[static_cast<size_t>(c)];
      const double world_yaw = pose.yaw_rad + azimuth;
      const double cos_a = std::cos(world_yaw), sin_a = std::sin(world_yaw);
      long bin = std::lround(azimuth / kBinRad) % static_cast<long>(kHeatAngleBins);
      if (bin < 0) bin += static_cast<long>(kHeatAngleBins);
      const float scale = column_range_scale_[static_cast<size_t>(c)];
      const auto column = static_cast<uint16_t>(v * w + c);
      bool column_valid = false;
      float column_structure_m = max_range;  // the nearest structure return of the column
      float column_near_m = max_range;       // ... and of anything in the obstacle band
      int near_floor_pixels = 0, blind_pixels = 0;

      // The current vertical surface (run of rows at one range), bottom to top.
      bool in_run = false;
      double run_range = 0.0, run_top = 0.0;
      size_t run_first_hit = hit_count;
      auto end_run = [&](bool reaches_image_top) {
        if (!in_run) return;
        const bool structure = reaches_image_top || run_top > p.structure_height_m;
        for (size_t i = run_first_hit; i < hit_count; ++i) {
          PixelHit& hit = hits[i];
          hit.structure = structure;
          if (!structure) continue;
          column_structure_m = std::min(column_structure_m, hit.range_m);
          if (hit.cell >= 0) ++structure_hits;
        }
        in_run = false;
      };
      for (int r = h - 1; r >= 0; --r) {
        ++stats.pixels;
        const float z = depth.at<float>(r, c);
        const float tan_elevation = tan_elevation_of[c * h + r];
        const bool near_floor = tan_elevation < blind_tan;
        near_floor_pixels += near_floor;
        if (!(z >= min_depth && z <= max_depth)) {  // also rejects NaN
          ++stats.invalid;
          blind_pixels += near_floor;
          end_run(false);
          continue;
        }
        ++stats.valid;
        column_valid = true;
        const double s = z * scale;
        const double height = eye + s * tan_elevation;
        if (height < p.obstacle_min_height_m || s > p.max_range_m) {  // floor, or too far
          end_run(false);
          continue;
        }
        const double tolerance = p.run_tolerance_m + p.run_tolerance_per_m * s;
        if (!in_run || std::abs(s - run_range) > tolerance) {
          end_run(false);
          in_run = true;
          run_first_hit = hit_count;
          run_top = height;
        }
        run_range = s;
        run_top = std::max(run_top, height);
        if (height <= p.obstacle_max_height_m) {
          column_near_m = std::min(column_near_m, static_cast<float>(s));
          const double x = pose.x_m + s * cos_a, y = pose.y_m + s * sin_a;
          const int32_t col = lattice_index(x) - origin.ix, row = lattice_index(y) - origin.iy;
          const bool inside = col >= 0 && row >= 0 && col < n && row < n;
          hits[hit_count++] = {inside ? row * n + col : -1, true,
                               static_cast<float>(s),       static_cast<float>(x),
                               static_cast<float>(y),       static_cast<float>(height)};
        }
      }
      end_run(true);  // a surface still going at the top row has an unknown (tall) top
      // Per column, not per hit: a chain of read-modify-writes on one bin is slow.
      column_free_m_[column] = column_valid ? column_structure_m : 0.0f;
      structure_range_m_[static_cast<size_t>(bin)] =
          std::min(structure_range_m_[static_cast<size_t>(bin)], column_structure_m);
      if (near_floor_pixels > 0 && blind_pixels >= p.blind_fraction * near_floor_pixels) {
        column_near_m = std::min(column_near_m, static_cast<float>(min_depth));
      }
      near_range_m_[static_cast<size_t>(bin)] = std::min(near_range_m_[static_cast<size_t>(bin)], column_near_m);
    }
  }
  stats.empty = stats.valid == 0;

  for (size_t i = 0; i < hit_count; ++i) {
    const PixelHit& hit = hits_[i];
    if (hit.cell < 0) continue;
    ++band_count_[static_cast<size_t>(hit.cell)];
    if (!hit.structure) {
      ++candidate_count_[static_cast<size_t>(hit.cell)];
      candidate_sum_x_[static_cast<size_t>(hit.cell)] += hit.x_m;
      candidate_sum_y_[static_cast<size_t>(hit.cell)] += hit.y_m;
    }
  }
  for (size_t i = 0; i < flags_.size(); ++i) {
    const uint16_t candidates = candidate_count_[i];
    flags_[i] = static_cast<uint8_t>((band_count_[i] > candidates ? kStructure : 0) |
                                     (candidates >= params_.min_points_per_cell ? kCandidate : 0));
  }
  // A deterministic, even subsample of the structure returns for the map.
  map_points_.clear();
  const size_t stride = std::max<size_t>(1, (structure_hits + params_.max_map_points - 1) / params_.max_map_points);
  size_t skip = 0;  // structure returns until the next map point
  for (size_t i = 0; i < hit_count && map_points_.size() < params_.max_map_points; ++i) {
    const PixelHit& hit = hits_[i];
    if (hit.cell < 0 || !hit.structure) continue;
    if (skip-- == 0) {
      map_points_.push_back({hit.x_m, hit.y_m, hit.z_m});
      skip = stride - 1;
    }
  }
  return stats;
}

}  // namespace ahead::perception
