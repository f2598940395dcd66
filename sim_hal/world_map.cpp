#include "sim_hal/world_map.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

namespace ahead::sim {

void WorldMap::begin(const Point2& min_m, const Point2& max_m, double resolution_m) {
  resolution_m_ = resolution_m;
  origin_m_ = min_m;
  const int cols = std::max(1, static_cast<int>(std::ceil((max_m.x_m - min_m.x_m) / resolution_m)));
  const int rows = std::max(1, static_cast<int>(std::ceil((max_m.y_m - min_m.y_m) / resolution_m)));
  free_ = cv::Mat::zeros(rows, cols, CV_8U);
  clearance_.release();
  low_.release();
  box_height_.release();
  low_boxes_.clear();
  boxes_.clear();
}

Point2 WorldMap::cell_center_m(int col, int row) const {
  return origin_m_ + Point2{(col + 0.5) * resolution_m_, (row + 0.5) * resolution_m_};
}

namespace {
// Calls f(col, row, center) for every cell whose center lies in the box [lo, hi].
template <typename F>
void for_cells_in_box(const WorldMap& map, const Point2& lo, const Point2& hi, F&& f) {
  const double res = map.resolution_m();
  const int c0 = std::max(0, static_cast<int>(std::floor((lo.x_m - map.origin_m().x_m) / res)));
  const int r0 = std::max(0, static_cast<int>(std::floor((lo.y_m - map.origin_m().y_m) / res)));
  const int c1 = std::min(map.width_cells() - 1, static_cast<int>(std::ceil((hi.x_m - map.origin_m().x_m) / res)));
  const int r1 = std::min(map.height_cells() - 1, static_cast<int>(std::ceil((hi.y_m - map.origin_m().y_m) / res)));
  for (int r = r0; r <= r1; ++r) {
    for (int c = c0; c <= c1; ++c) f(c, r, map.cell_center_m(c, r));
  }
}

bool in_rect(const Point2& p, const Point2& min_m, const Point2& max_m) {
  return p.x_m >= min_m.x_m && p.y_m >= min_m.y_m && p.x_m <= max_m.x_m && p.y_m <= max_m.y_m;
}

double segment_distance(const Point2& p, const Point2& a, const Point2& b) {
  const Point2 ab = b - a;
  const double len2 = squared_norm(ab);
  const double t = len2 > 0 ? std::clamp(dot(p - a, ab) / len2, 0.0, 1.0) : 0.0;
  return norm(p - (a + t * ab));
}
}  // namespace

void WorldMap::add_free_disc(const Point2& center_m, double radius_m) {
  const Point2 r{radius_m, radius_m};
  for_cells_in_box(*this, center_m - r, center_m + r, [&](int c, int row, const Point2& p) {
    if (norm(p - center_m) <= radius_m) free_.at<uint8_t>(row, c) = 255;
  });
}

void WorldMap::add_free_capsule(const Point2& a_m, const Point2& b_m, double half_width_m) {
  const Point2 r{half_width_m, half_width_m};
  for_cells_in_box(*this, hal::min_corner(a_m, b_m) - r, hal::max_corner(a_m, b_m) + r,
                   [&](int c, int row, const Point2& p) {
                     if (segment_distance(p, a_m, b_m) <= half_width_m) free_.at<uint8_t>(row, c) = 255;
                   });
}

void WorldMap::add_free_rect(const Point2& min_m, const Point2& max_m) {
  for_cells_in_box(*this, min_m, max_m, [&](int c, int row, const Point2& p) {
    if (in_rect(p, min_m, max_m)) free_.at<uint8_t>(row, c) = 255;
  });
}

void WorldMap::set_obstacle_cell(int col, int row) {
  free_.at<uint8_t>(row, col) = 0;
  if (!box_height_.empty()) box_height_.at<float>(row, col) = 0.0f;  // a wall over a box's cell: solid again
}

void WorldMap::add_obstacle_rect(const Point2& min_m, const Point2& max_m) {
  for_cells_in_box(*this, min_m, max_m, [&](int c, int row, const Point2& p) {
    if (in_rect(p, min_m, max_m)) set_obstacle_cell(c, row);
  });
}

void WorldMap::add_obstacle_disc(const Point2& center_m, double radius_m) {
  const Point2 r{radius_m, radius_m};
  for_cells_in_box(*this, center_m - r, center_m + r, [&](int c, int row, const Point2& p) {
    if (norm(p - center_m) <= radius_m) set_obstacle_cell(c, row);
  });
}

namespace {
bool point_in_polygon(const Point2& p, std::span<const Point2> v) {
  bool inside = false;
  for (size_t i = 0, j = v.size() - 1; i < v.size(); j = i++) {
    if ((v[i].y_m > p.y_m) != (v[j].y_m > p.y_m) &&
        p.x_m < (v[j].x_m - v[i].x_m) * (p.y_m - v[i].y_m) / (v[j].y_m - v[i].y_m) + v[i].x_m) {
      inside = !inside;
    }
  }
  return inside;
}
}  // namespace

void WorldMap::fill_polygon(std::span<const Point2> vertices_m, uint8_t value) {
  if (vertices_m.size() < 3) return;
  Point2 lo = vertices_m[0], hi = vertices_m[0];
  for (const Point2& v : vertices_m) {
    lo = hal::min_corner(lo, v);
    hi = hal::max_corner(hi, v);
  }
  for_cells_in_box(*this, lo, hi, [&](int c, int row, const Point2& p) {
    if (!point_in_polygon(p, vertices_m)) return;
    if (value == 0) {
      set_obstacle_cell(c, row);
    } else {
      free_.at<uint8_t>(row, c) = value;
    }
  });
}

void WorldMap::add_free_polygon(std::span<const Point2> vertices_m) { fill_polygon(vertices_m, 255); }
void WorldMap::add_obstacle_polygon(std::span<const Point2> vertices_m) { fill_polygon(vertices_m, 0); }

// A box's cells keep the height of the tallest box on them, but only cells that were free
// before any box: a box against a wall leaves the wall whole. Those lower than the
// ceiling (known at finish()) are seen over.
void WorldMap::add_obstacle_box(const Point2& min_m, const Point2& max_m, double height_m) {
  if (box_height_.empty()) box_height_ = cv::Mat::zeros(free_.rows, free_.cols, CV_32F);
  for_cells_in_box(*this, min_m, max_m, [&](int c, int row, const Point2& p) {
    if (!in_rect(p, min_m, max_m)) return;
    float& height = box_height_.at<float>(row, c);
    if (free_.at<uint8_t>(row, c) != 0 || height > 0.0f) height = std::max(height, static_cast<float>(height_m));
    free_.at<uint8_t>(row, c) = 0;
  });
  boxes_.push_back({min_m, max_m, height_m});
}

void WorldMap::finish(double floor_z_m, double ceiling_height_m) {
  floor_z_m_ = floor_z_m;
  ceiling_height_m_ = ceiling_height_m;
  low_boxes_.clear();
  low_.release();
  for (const LowBox& box : boxes_) {
    if (box.height_m < ceiling_height_m) low_boxes_.push_back(box);
  }
  if (!low_boxes_.empty()) {
    low_ = (box_height_ > 0.0f) & (box_height_ < static_cast<float>(ceiling_height_m));
  }
  box_height_.release();
  // The border is always wall, so every ray ends and nothing leaves the map.
  free_.row(0).setTo(0);
  free_.row(free_.rows - 1).setTo(0);
  free_.col(0).setTo(0);
  free_.col(free_.cols - 1).setTo(0);
  if (!low_.empty()) {
    low_.row(0).setTo(0);
    low_.row(low_.rows - 1).setTo(0);
    low_.col(0).setTo(0);
    low_.col(low_.cols - 1).setTo(0);
  }
  free_area_m2_ = cv::countNonZero(free_) * resolution_m_ * resolution_m_;

  // Distance from free cell centres to the nearest wall cell centre, and from wall
  // cells to the nearest free cell; the surface lies half a cell from either centre.
  cv::Mat to_wall, to_free, walls;
  cv::distanceTransform(free_, to_wall, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  cv::bitwise_not(free_, walls);
  cv::distanceTransform(walls, to_free, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  clearance_.create(free_.rows, free_.cols, CV_32F);
  const float half = 0.5f;
  const float res = static_cast<float>(resolution_m_);
  for (int r = 0; r < free_.rows; ++r) {
    for (int c = 0; c < free_.cols; ++c) {
      clearance_.at<float>(r, c) =
          free_.at<uint8_t>(r, c) ? (to_wall.at<float>(r, c) - half) * res : -(to_free.at<float>(r, c) - half) * res;
    }
  }
}

bool WorldMap::in_bounds(const Point2& p_m) const {
  const Point2 q = (p_m - origin_m_) / resolution_m_;
  return q.x_m >= 0 && q.y_m >= 0 && q.x_m < free_.cols && q.y_m < free_.rows;
}

bool WorldMap::is_free(const Point2& p_m) const {
  const Point2 q = (p_m - origin_m_) / resolution_m_;
  return cell_free(static_cast<int>(std::floor(q.x_m)), static_cast<int>(std::floor(q.y_m)));
}

double WorldMap::clearance_cell(int col, int row) const {
  col = std::clamp(col, 0, clearance_.cols - 1);
  row = std::clamp(row, 0, clearance_.rows - 1);
  return clearance_.at<float>(row, col);
}

double WorldMap::clearance_m(const Point2& p_m) const {
  if (!in_bounds(p_m)) return -1.0;
  // Bilinear between the four surrounding cell centres.
  const Point2 q = (p_m - origin_m_) / resolution_m_ - Point2{0.5, 0.5};
  const int c = static_cast<int>(std::floor(q.x_m));
  const int r = static_cast<int>(std::floor(q.y_m));
  const double fx = q.x_m - c, fy = q.y_m - r;
  const double top = (1 - fx) * clearance_cell(c, r) + fx * clearance_cell(c + 1, r);
  const double bottom = (1 - fx) * clearance_cell(c, r + 1) + fx * clearance_cell(c + 1, r + 1);
  return (1 - fy) * top + fy * bottom;
}

Point2 WorldMap::clearance_gradient(const Point2& p_m) const {
  const double h = resolution_m_;
  const Point2 g{(clearance_m(p_m + Point2{h, 0}) - clearance_m(p_m - Point2{h, 0})) / (2 * h),
                 (clearance_m(p_m + Point2{0, h}) - clearance_m(p_m - Point2{0, h})) / (2 * h)};
  const double n = norm(g);
  return n > 1e-9 ? g / n : Point2{};
}

RayHit WorldMap::raycast(const Point2& origin_m, const Point2& dir, double max_range_m) const noexcept {
  // Amanatides-Woo grid traversal: exact distance to the first wall cell's boundary.
  const Point2 q = (origin_m - origin_m_) / resolution_m_;
  int col = static_cast<int>(std::floor(q.x_m));
  int row = static_cast<int>(std::floor(q.y_m));
  RayHit hit;
  if (cell_stops_ray(col, row)) {
    hit.hit = true;
    return hit;
  }
  const double inf = std::numeric_limits<double>::infinity();
  const int step_c = dir.x_m > 0 ? 1 : -1;
  const int step_r = dir.y_m > 0 ? 1 : -1;
  const double t_delta_c = dir.x_m != 0 ? resolution_m_ / std::abs(dir.x_m) : inf;
  const double t_delta_r = dir.y_m != 0 ? resolution_m_ / std::abs(dir.y_m) : inf;
  double t_max_c =
      dir.x_m != 0 ? ((dir.x_m > 0 ? (col + 1 - q.x_m) : (q.x_m - col)) * resolution_m_) / std::abs(dir.x_m) : inf;
  double t_max_r =
      dir.y_m != 0 ? ((dir.y_m > 0 ? (row + 1 - q.y_m) : (q.y_m - row)) * resolution_m_) / std::abs(dir.y_m) : inf;
  for (;;) {
    double t;
    bool x_face;
    if (t_max_c < t_max_r) {
      t = t_max_c;
      t_max_c += t_delta_c;
      col += step_c;
      x_face = true;
    } else {
      t = t_max_r;
      t_max_r += t_delta_r;
      row += step_r;
      x_face = false;
    }
    if (t > max_range_m) {
      hit.distance_m = max_range_m;
      return hit;
    }
    if (cell_stops_ray(col, row)) {
      hit.distance_m = t;
      hit.hit = true;
      hit.x_face = x_face;
      return hit;
    }
  }
}

}  // namespace ahead::sim
