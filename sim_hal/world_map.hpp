// WorldMap: the simulator's static geometry on one floor: a 2D grid of free/wall cells
// (everything not explicitly free is wall), a signed clearance field for collisions and
// forces, exact grid ray casting for the depth renderer, and the floor and ceiling
// heights. Built at episode set-up from free-space primitives (discs, capsules,
// rectangles) and obstacles; read-only (and allocation-free) afterwards.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <opencv2/core.hpp>

#include "hal/types.hpp"

namespace ahead::sim {

using hal::Point2;  // the one 2-D point type (hal/types.hpp)

// An obstacle lower than the ceiling (furniture): it blocks motion like a wall, but the
// camera sees over it (the renderer draws it as a box of this height).
struct LowBox {
  Point2 min_m;
  Point2 max_m;
  double height_m = 0.0;
};

struct RayHit {
  double distance_m = 0.0;  // along the ray, to the wall surface
  bool hit = false;         // false: nothing within max range
  bool x_face = false;      // the wall face hit is perpendicular to x (for shading)
};

class WorldMap {
 public:
  // Starts a map covering [min, max] (metres) at the given cell size, all wall.
  void begin(const Point2& min_m, const Point2& max_m, double resolution_m);
  void add_free_disc(const Point2& center_m, double radius_m);
  void add_free_capsule(const Point2& a_m, const Point2& b_m, double half_width_m);
  void add_free_rect(const Point2& min_m, const Point2& max_m);
  void add_obstacle_rect(const Point2& min_m, const Point2& max_m);
  void add_obstacle_disc(const Point2& center_m, double radius_m);
  // Simple polygons (vertices in order, either winding); cells whose centre is inside.
  void add_free_polygon(std::span<const Point2> vertices_m);
  void add_obstacle_polygon(std::span<const Point2> vertices_m);
  // A box of the given height: full height (a wall) when it reaches the ceiling given to
  // finish(), else a LowBox.
  void add_obstacle_box(const Point2& min_m, const Point2& max_m, double height_m);
  // Computes the clearance field; the map is usable (and immutable) afterwards.
  void finish(double floor_z_m, double ceiling_height_m);

  bool in_bounds(const Point2& p_m) const;
  bool is_free(const Point2& p_m) const;  // the cell at p is free (outside the map: wall)
  // Signed distance from p to the nearest wall surface (negative inside walls),
  // bilinearly interpolated.
  double clearance_m(const Point2& p_m) const;
  // Unit vector pointing away from the nearest wall (finite differences of clearance).
  Point2 clearance_gradient(const Point2& p_m) const;
  // First wall along the ray from origin in direction (unit) dir, up to max_range_m
  // (low boxes do not stop it).
  RayHit raycast(const Point2& origin_m, const Point2& dir, double max_range_m) const noexcept;

  double resolution_m() const { return resolution_m_; }
  double floor_z_m() const { return floor_z_m_; }
  double ceiling_height_m() const { return ceiling_height_m_; }
  double free_area_m2() const { return free_area_m2_; }
  const Point2& origin_m() const { return origin_m_; }
  int width_cells() const { return free_.cols; }
  int height_cells() const { return free_.rows; }
  const cv::Mat& free_mask() const { return free_; }  // CV_8U, 255 = free; row = y, col = x
  Point2 cell_center_m(int col, int row) const;
  std::span<const LowBox> low_boxes() const { return low_boxes_; }

 private:
  bool cell_free(int col, int row) const {
    return col >= 0 && row >= 0 && col < free_.cols && row < free_.rows && free_.at<uint8_t>(row, col) != 0;
  }
  double clearance_cell(int col, int row) const;
  bool cell_stops_ray(int col, int row) const {
    return !cell_free(col, row) && (low_.empty() || !in_cells(col, row) || low_.at<uint8_t>(row, col) == 0);
  }
  bool in_cells(int col, int row) const { return col >= 0 && row >= 0 && col < free_.cols && row < free_.rows; }
  void fill_polygon(std::span<const Point2> vertices_m, uint8_t value);
  void set_obstacle_cell(int col, int row);

  Point2 origin_m_;  // world position of the corner of cell (0, 0)
  double resolution_m_ = 0.05;
  double floor_z_m_ = 0.0;
  double ceiling_height_m_ = 2.5;
  double free_area_m2_ = 0.0;
  cv::Mat free_;       // CV_8U
  cv::Mat clearance_;  // CV_32F, metres, signed
  std::vector<LowBox> low_boxes_;
  std::vector<LowBox> boxes_;  // every box added, sorted out by height at finish()
  cv::Mat box_height_;         // CV_32F while building: the tallest box on a cell that was free (0: none)
  cv::Mat low_;                // CV_8U, 255: a cell rays pass (a low box's); empty without low boxes
};

}  // namespace ahead::sim
