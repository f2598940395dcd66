// Grids on the world-aligned lattice of kSogmCellM cells. A window is identified by the
// lattice index of its first cell, so windows of different sizes (the SOGM around the
// robot, the static map of the mapping thread) line up cell for cell.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>

#include "perception/types.hpp"
#include "rt/capacities.hpp"

namespace ahead::perception {

struct GridIndex {
  int32_t ix = 0;
  int32_t iy = 0;
};

inline int32_t lattice_index(double coord_m) { return static_cast<int32_t>(std::floor(coord_m / kSogmCellM)); }
inline double lattice_center_m(int32_t index) { return (index + 0.5) * kSogmCellM; }

// A square window of N x N cells, row-major (row = y), values in [0, 1].
template <size_t N>
struct GridWindow {
  static constexpr size_t kCells = N;
  GridIndex origin;  // lattice index of cell (0, 0)
  std::array<float, N * N> cells{};

  // The window of N cells whose centre cell contains p.
  static GridIndex centred_on(double x_m, double y_m) {
    return {lattice_index(x_m) - static_cast<int32_t>(N / 2), lattice_index(y_m) - static_cast<int32_t>(N / 2)};
  }
  bool contains(int32_t ix, int32_t iy) const {
    return ix >= origin.ix && iy >= origin.iy && ix < origin.ix + static_cast<int32_t>(N) &&
           iy < origin.iy + static_cast<int32_t>(N);
  }
  float at_lattice(int32_t ix, int32_t iy, float outside = 0.0f) const {
    return contains(ix, iy) ? cells[static_cast<size_t>(iy - origin.iy) * N + static_cast<size_t>(ix - origin.ix)]
                            : outside;
  }
  float& at(size_t col, size_t row) { return cells[row * N + col]; }
  float at(size_t col, size_t row) const { return cells[row * N + col]; }
  Point2 cell_center(size_t col, size_t row) const {
    return {lattice_center_m(origin.ix + static_cast<int32_t>(col)),
            lattice_center_m(origin.iy + static_cast<int32_t>(row))};
  }
};

// The static obstacle map the mapping thread publishes (occupancy probability of the
// obstacle band, 0 where unknown or free).
struct StaticGrid {
  int64_t stamp_ns = 0;
  uint64_t version = 0;  // 0: no map yet
  GridWindow<kStaticGridCells> occupancy;
};

}  // namespace ahead::perception
