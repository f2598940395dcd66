#include "perception/local_grid.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace ahead::perception {
namespace {
constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr auto kSide = static_cast<int32_t>(LocalGrid::kN);
}  // namespace

int32_t LocalGrid::cell_of(double x, double y) const noexcept {
  const int32_t col = lattice_index(x) - origin_.ix, row = lattice_index(y) - origin_.iy;
  return col < 0 || row < 0 || col >= kSide || row >= kSide ? -1 : row * kSide + col;
}

Point2 LocalGrid::center(int32_t cell) const noexcept {
  return {lattice_center_m(origin_.ix + cell % kSide), lattice_center_m(origin_.iy + cell / kSide)};
}

void LocalGrid::build(const DepthScan& scan, double clearance_m) noexcept {
  min_clearance_m_ = clearance_m;
  origin_ = scan.bev_origin();
  const hal::Pose2D& pose = scan.pose();
  robot_ = {pose.x_m, pose.y_m};
  robot_cell_ = cell_of(pose.x_m, pose.y_m);
  state_.fill(kUnknown);
  // Free along every image column up to the structure it sees.
  // Marched in window cell units (half a cell per step) from the robot's position.
  const double col0 = pose.x_m / kSogmCellM - origin_.ix, row0 = pose.y_m / kSogmCellM - origin_.iy;
  for (size_t column = 0; column < scan.column_count(); ++column) {
    const int steps = static_cast<int>(2.0 * scan.column_free_range_m(column) / kSogmCellM);
    const double a = pose.yaw_rad + scan.column_azimuth_rad(column);
    const double dc = 0.5 * std::cos(a), dr = 0.5 * std::sin(a);
    double col = col0, row = row0;
    for (int i = 0; i <= steps; ++i, col += dc, row += dr) {
      if (col < 0.0 || row < 0.0 || col >= kSide || row >= kSide) break;
      state_[static_cast<size_t>(static_cast<int32_t>(row) * kSide + static_cast<int32_t>(col))] = kFree;
    }
  }
  for (size_t row = 0; row < kN; ++row) {
    for (size_t col = 0; col < kN; ++col) {
      if (scan.structure_cell(col, row)) state_[row * kN + col] = kOccupied;
    }
  }
  if (robot_cell_ >= 0) state_[static_cast<size_t>(robot_cell_)] = kFree;

  // Clearance: two-pass chamfer distance (1, sqrt 2) to the structure cells.
  constexpr float kDiag = 1.41421356f;
  for (size_t i = 0; i < kCells; ++i) clearance_[i] = state_[i] == kOccupied ? 0.0f : kInf;
  float* const dist = clearance_.data();
  for (int32_t row = 0; row < kSide; ++row) {  // forward: the neighbours above and to the left
    for (int32_t col = 0; col < kSide; ++col) {
      const int32_t i = row * kSide + col;
      float v = dist[i];
      if (row > 0) {
        const float* up = dist + i - kSide;
        v = std::min(v, up[0] + 1.0f);
        if (col > 0) v = std::min(v, up[-1] + kDiag);
        if (col < kSide - 1) v = std::min(v, up[1] + kDiag);
      }
      if (col > 0) v = std::min(v, dist[i - 1] + 1.0f);
      dist[i] = v;
    }
  }
  for (int32_t row = kSide - 1; row >= 0; --row) {  // backward: below and to the right
    for (int32_t col = kSide - 1; col >= 0; --col) {
      const int32_t i = row * kSide + col;
      float v = dist[i];
      if (row < kSide - 1) {
        const float* down = dist + i + kSide;
        v = std::min(v, down[0] + 1.0f);
        if (col < kSide - 1) v = std::min(v, down[1] + kDiag);
        if (col > 0) v = std::min(v, down[-1] + kDiag);
      }
      if (col < kSide - 1) v = std::min(v, dist[i + 1] + 1.0f);
      dist[i] = v;
    }
  }
  for (float& c : clearance_) c = c == kInf ? kInf : (c - 0.5f) * static_cast<float>(kSogmCellM);

  // Geodesic distance from the robot: Dijkstra with a bucket queue of width one cell
  // (Dial). Every step costs one or sqrt 2 cells, so a cell taken from bucket b can only
  // improve cells of buckets b + 1 and b + 2: the cells of a bucket are final when it is
  // reached, three circular buckets suffice and the search is linear in the cells.
  geodesic_.fill(kInf);
  parent_.fill(kNone);
  queued_bucket_.fill(kNotQueued);
  bucket_size_.fill(0);
  if (robot_cell_ < 0) return;
  const float cell_m = static_cast<float>(kSogmCellM);
  size_t pending = 0;
  auto enqueue = [&](size_t v) {
    const auto b = static_cast<int32_t>(geodesic_[v] / cell_m);
    if (queued_bucket_[v] == b) return;  // already there, with a larger distance now fixed
    queued_bucket_[v] = b;
    const auto slot = static_cast<size_t>(b % kBuckets);
    buckets_[slot][bucket_size_[slot]++] = static_cast<uint16_t>(v);
    ++pending;
  };
  geodesic_[static_cast<size_t>(robot_cell_)] = 0.0f;
  enqueue(static_cast<size_t>(robot_cell_));
  for (int32_t b = 0; pending > 0; ++b) {
    const auto slot = static_cast<size_t>(b % kBuckets);
    for (size_t i = 0; i < bucket_size_[slot]; ++i) {  // may grow while scanned (rounding)
      const uint16_t u = buckets_[slot][i];
      --pending;
      if (queued_bucket_[u] != b) continue;  // moved to an earlier bucket and settled there
      queued_bucket_[u] = kSettled;
      const int32_t row = u / kSide, col = u % kSide;
      for (int32_t dr = -1; dr <= 1; ++dr) {
        for (int32_t dc = -1; dc <= 1; ++dc) {
          if (dr == 0 && dc == 0) continue;
          const int32_t r2 = row + dr, c2 = col + dc;
          if (r2 < 0 || c2 < 0 || r2 >= kSide || c2 >= kSide) continue;
          const size_t v = static_cast<size_t>(r2 * kSide + c2);
          if (state_[v] != kFree || clearance_[v] < min_clearance_m_ || queued_bucket_[v] == kSettled) continue;
          const float d = geodesic_[u] + cell_m * (dr != 0 && dc != 0 ? kDiag : 1.0f);
          if (d >= geodesic_[v]) continue;
          geodesic_[v] = d;
          parent_[v] = u;
          enqueue(v);
        }
      }
    }
    bucket_size_[slot] = 0;
  }
}

bool LocalGrid::traversable(double x, double y) const noexcept {
  const int32_t cell = cell_of(x, y);
  return cell >= 0 && geodesic_[static_cast<size_t>(cell)] < kInf;
}

double LocalGrid::geodesic_m(double x, double y) const noexcept {
  const int32_t cell = cell_of(x, y);
  return cell < 0 ? kInf : geodesic_[static_cast<size_t>(cell)];
}

double LocalGrid::clearance_at_m(double x, double y) const noexcept {
  const int32_t cell = cell_of(x, y);
  return cell < 0 ? 0.0 : clearance_[static_cast<size_t>(cell)];
}

bool LocalGrid::snap_to_reachable(double x, double y, double radius_m, Point2& out) const noexcept {
  const int32_t reach = static_cast<int32_t>(std::ceil(radius_m / kSogmCellM));
  const int32_t col0 = lattice_index(x) - origin_.ix, row0 = lattice_index(y) - origin_.iy;
  const int32_t col_lo = std::max(0, col0 - reach), col_hi = std::min(kSide - 1, col0 + reach);
  const double radius2 = radius_m * radius_m;
  float best = -1.0f;
  for (int32_t row = std::max(0, row0 - reach); row <= std::min(kSide - 1, row0 + reach); ++row) {
    const double cy = lattice_center_m(origin_.iy + row), dy2 = (cy - y) * (cy - y);
    if (dy2 > radius2) continue;
    for (int32_t col = col_lo; col <= col_hi; ++col) {
      const size_t cell = static_cast<size_t>(row * kSide + col);
      if (geodesic_[cell] == kInf || clearance_[cell] <= best) continue;
      const double cx = lattice_center_m(origin_.ix + col);
      if ((cx - x) * (cx - x) + dy2 > radius2) continue;
      best = clearance_[cell];
      out = {cx, cy};
    }
  }
  return best >= 0.0f;
}

bool LocalGrid::segment_clear(int32_t from, int32_t to) const noexcept {
  const Point2 a = center(from), b = center(to);
  const double length = std::hypot(b.x_m - a.x_m, b.y_m - a.y_m);
  const int steps = std::max(1, static_cast<int>(std::ceil(length / (0.5 * kSogmCellM))));
  for (int i = 1; i < steps; ++i) {
    const double t = static_cast<double>(i) / steps;
    const int32_t cell = cell_of(a.x_m + t * (b.x_m - a.x_m), a.y_m + t * (b.y_m - a.y_m));
    if (cell < 0 || geodesic_[static_cast<size_t>(cell)] == kInf) return false;
  }
  return true;
}

void LocalGrid::path_to(double x, double y, Polyline& out) const noexcept {
  out.clear();
  const int32_t goal = cell_of(x, y);
  if (goal < 0 || geodesic_[static_cast<size_t>(goal)] == kInf) return;
  // The cell chain goal -> robot, reversed into a scratch of cell ids.
  std::array<uint16_t, kCells> chain;
  size_t n = 0;
  for (int32_t c = goal; c >= 0 && n < kCells;
       c = parent_[static_cast<size_t>(c)] == kNone ? -1 : parent_[static_cast<size_t>(c)]) {
    chain[n++] = static_cast<uint16_t>(c);
  }
  std::reverse(chain.begin(), chain.begin() + static_cast<long>(n));
  // String pulling: from each vertex, jump to the farthest cell still in straight sight.
  out.push_back(robot_);
  size_t i = 0;
  while (i + 1 < n && !out.full()) {
    size_t j = n - 1;
    while (j > i + 1 && !segment_clear(chain[i], chain[j])) --j;
    if (j + 1 < n) out.push_back(center(chain[j]));
    i = j;
  }
  if (out.full()) out.pop_back();
  out.push_back({x, y});
}

}  // namespace ahead::perception
