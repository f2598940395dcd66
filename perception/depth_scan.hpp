// DepthScan: one pass over the depth panorama that turns pixels into what the later
// stages need: the free range of static structure per 3 deg azimuth bin (for the
// waypoint predictor), a bird's-eye-view (BEV) grid of obstacle-band returns split into
// structure and candidate (person-like) cells (for the detector), and a subsampled set
// of structure points in the world frame (for the mapping thread).
//
// Structure vs person-like, by vertical surfaces: within one image column every pixel
// looks along the same horizontal direction, so a vertical surface is a run of rows at
// the same horizontal range. A run whose top is above head height
// (structure_height_m), or that reaches the top of the image, is a wall or other tall
// fixture; a lower run with free space above it (the next rows look farther) is
// person-like. Floor and ceiling returns never form such runs. This assumes the only
// free-standing human-height obstacles are people (true of the simulator's worlds;
// furniture would need the static map to tell it apart).
//
// Bad pixels (0 = no return, NaN, out of range) are skipped and counted; a frame with
// no valid pixel is reported as empty.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "hal/camera.hpp"
#include "perception/grid.hpp"

namespace ahead::perception {

struct DepthScanParams {
  double obstacle_min_height_m = 0.1;  // the obstacle band above the floor
  double obstacle_max_height_m = 1.8;
  double structure_height_m = 1.9;    // a vertical surface reaching above this is structure
  double run_tolerance_m = 0.05;      // range jump that ends a vertical surface ...
  double run_tolerance_per_m = 0.03;  // ... plus this per metre of range (depth noise)
  double max_range_m = 8.0;           // horizontal range considered
  double blind_floor_range_m = 3.0;   // rows that see the floor closer than this ...
  double blind_fraction = 0.25;       // ... and have this share without a return: blind
  int min_points_per_cell = 2;        // fewer returns in a cell are noise
  size_t max_map_points = 2048;       // structure points handed to the mapping thread
};

struct DepthScanStats {
  uint32_t pixels = 0;
  uint32_t valid = 0;
  uint32_t invalid = 0;  // no return, NaN, negative or out of range
  bool empty = true;     // no valid pixel at all
};

struct MapPoint {
  float x_m, y_m, z_m;  // world frame, z above the floor
};

class DepthScan {
 public:
  static constexpr size_t kBevCells = kSogmCells;
  // A cell can hold both: a person standing against a wall.
  enum CellFlags : uint8_t { kStructure = 1, kCandidate = 2 };

  void configure(const hal::CameraSpec& camera, const DepthScanParams& params);  // allocates
  DepthScanStats process(const hal::PanoramaFrame& frame) noexcept;

  // Outputs of the last process() ------------------------------------------------
  // Horizontal range to the nearest structure return per azimuth bin (bin b centred on
  // b * 3 deg counter-clockwise from the robot heading); max_range_m when none.
  const std::array<float, kHeatAngleBins>& structure_range_m() const { return structure_range_m_; }
  // Horizontal range to the nearest return of anything in the obstacle band (structure
  // or person-like) per azimuth bin, for the safety reflex; min_depth_m where the bin is
  // blind (no return where the near floor must be: something closer than the camera's
  // minimum depth, e.g. a person touching the robot); max_range_m when none.
  const std::array<float, kHeatAngleBins>& near_range_m() const { return near_range_m_; }
  // The same per image column (views x width columns, each one horizontal direction):
  // its azimuth relative to the robot heading, and the free range along it: to the
  // nearest structure return, max_range_m when there is none, 0 when the column had no
  // valid pixel (unknown).
  size_t column_count() const { return column_azimuth_rad_.size(); }
  float column_azimuth_rad(size_t column) const { return column_azimuth_rad_[column]; }
  float column_free_range_m(size_t column) const { return column_free_m_[column]; }
  // BEV window around the robot (lattice cells): structure and person-like flags (a cell
  // is person-like with min_points_per_cell person-like returns, whatever else is in it)
  // and obstacle-band return counts.
  GridIndex bev_origin() const { return bev_origin_; }
  bool structure_cell(size_t col, size_t row) const { return (flags_[row * kBevCells + col] & kStructure) != 0; }
  bool candidate_cell(size_t col, size_t row) const { return (flags_[row * kBevCells + col] & kCandidate) != 0; }
  uint16_t band_count(size_t col, size_t row) const { return band_count_[row * kBevCells + col]; }
  // Person-like returns of a cell: their number and the sum of their world positions.
  uint16_t candidate_count(size_t col, size_t row) const { return candidate_count_[row * kBevCells + col]; }
  Point2 candidate_sum(size_t col, size_t row) const {
    return {candidate_sum_x_[row * kBevCells + col], candidate_sum_y_[row * kBevCells + col]};
  }
  const std::vector<MapPoint>& map_points() const { return map_points_; }  // reserved at configure
  const hal::Pose2D& pose() const { return pose_; }
  const DepthScanParams& params() const { return params_; }

 private:
  struct PixelHit {
    int32_t cell;  // BEV cell, -1 outside the window
    bool structure;
    float range_m;
    float x_m, y_m, z_m;  // world position
  };

  hal::CameraSpec camera_;
  DepthScanParams params_;
  std::vector<float> column_offset_rad_;    // per column, relative to the view axis
  std::vector<float> column_range_scale_;   // horizontal range = z-depth * scale
  std::vector<float> pixel_tan_elevation_;  // [col * height + row]
  std::vector<PixelHit> hits_;              // scratch, one per pixel
  std::array<uint16_t, kBevCells * kBevCells> band_count_{};
  std::array<uint16_t, kBevCells * kBevCells> candidate_count_{};
  std::array<double, kBevCells * kBevCells> candidate_sum_x_{};
  std::array<double, kBevCells * kBevCells> candidate_sum_y_{};
  std::array<uint8_t, kBevCells * kBevCells> flags_{};
  std::array<float, kHeatAngleBins> structure_range_m_{};
  std::array<float, kHeatAngleBins> near_range_m_{};
  std::vector<float> column_azimuth_rad_;
  std::vector<float> column_free_m_;
  std::vector<MapPoint> map_points_;
  GridIndex bev_origin_;
  hal::Pose2D pose_;
};

}  // namespace ahead::perception
