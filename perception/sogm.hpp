// SOGM: the spatio-temporal occupancy grid map M in R^{C x T x H x W}: channels static,
// movable (standing people) and dynamic (moving people), T = 8 steps of 0.5 s ahead
// (0.5 .. 4.0 s), 96 x 96 cells of 0.12 m around the robot (rt/capacities.hpp), as
// occupancy probability. The static channel does not depend on time and is stored once.
//
// The forecaster: static from the mapping thread's grid (and the current frame's
// structure cells while the map is still empty); people from the tracks, moved at
// constant velocity, each a blob whose spread grows with the track's uncertainty and an
// allowance for manoeuvres. Separable Gaussians keep a worst case of 32 tracks cheap.
#pragma once

#include <array>
#include <cstdint>

#include "perception/depth_scan.hpp"
#include "perception/grid.hpp"
#include "perception/types.hpp"

namespace ahead::perception {

enum class SogmChannel : uint8_t { kStatic = 0, kMovable = 1, kDynamic = 2 };

struct Sogm {
  static constexpr size_t kN = kSogmCells;
  static constexpr size_t kCellCount = kN * kN;
  int64_t stamp_ns = 0;  // time "now" of the forecast; step k is at stamp + (k + 1) dt
  GridIndex origin;      // lattice index of cell (0, 0)
  std::array<float, kCellCount> static_occupancy{};
  std::array<std::array<float, kCellCount>, kSogmSteps> movable{};
  std::array<std::array<float, kCellCount>, kSogmSteps> dynamic{};

  static constexpr double step_time_s(size_t step) { return (static_cast<double>(step) + 1.0) * kSogmStepS; }
  float at(SogmChannel channel, size_t step, size_t col, size_t row) const {
    const size_t i = row * kN + col;
    switch (channel) {
      case SogmChannel::kStatic: return static_occupancy[i];
      case SogmChannel::kMovable: return movable[step][i];
      case SogmChannel::kDynamic: return dynamic[step][i];
    }
    return 0.0f;
  }
  // People occupancy (movable or dynamic, probabilistic OR) at a lattice cell.
  float people_at_lattice(size_t step, int32_t ix, int32_t iy) const {
    const int32_t col = ix - origin.ix, row = iy - origin.iy;
    if (col < 0 || row < 0 || col >= static_cast<int32_t>(kN) || row >= static_cast<int32_t>(kN)) return 0.0f;
    const size_t i = static_cast<size_t>(row) * kN + static_cast<size_t>(col);
    return 1.0f - (1.0f - movable[step][i]) * (1.0f - dynamic[step][i]);
  }
  float static_at_lattice(int32_t ix, int32_t iy) const {
    const int32_t col = ix - origin.ix, row = iy - origin.iy;
    if (col < 0 || row < 0 || col >= static_cast<int32_t>(kN) || row >= static_cast<int32_t>(kN)) return 0.0f;
    return static_occupancy[static_cast<size_t>(row) * kN + static_cast<size_t>(col)];
  }
};

struct ForecastParams {
  double manoeuvre_sigma_mps = 0.25;  // unmodelled velocity change, grows the spread with t
  double standing_drift_mps = 0.05;   // standing people may shift a little
  double cutoff_sigmas = 2.5;         // blob window half-width in spreads
  double max_window_m = 2.0;
  float structure_occupancy = 1.0f;  // current-frame structure cells, until a map exists
};

class SogmForecaster {
 public:
  explicit SogmForecaster(const ForecastParams& params = {}) : params_(params) {}
  // scan may be null; static_map may be null or empty.
  void forecast(const TrackSet& tracks, const StaticGrid* static_map, const DepthScan* scan, const hal::Pose2D& pose,
                int64_t now_ns, Sogm& out) noexcept;

 private:
  void stamp(std::array<float, Sogm::kCellCount>& layer, const GridIndex& origin, double x, double y, double radius,
             double sigma2) noexcept;
  ForecastParams params_;
};

}  // namespace ahead::perception
