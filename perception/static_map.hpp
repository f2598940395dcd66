// StaticMapper: the 3D static map, an octomap::OcTree, and the 2D occupancy grid of its
// obstacle band (floor + 0.1 m .. 1.8 m) on the SOGM lattice. Runs on the mapping
// thread only (it allocates); the loop sees its grids through the MappingWorker.
//
// Integration: structure returns are marked occupied; free space is carved along every
// n-th ray from the camera (sparse carving keeps an update to a few milliseconds).
// Updates are lazy (inner nodes are brought up to date only before saving) and the
// occupied voxels of the band are indexed with their probability, so extracting the grid
// visits only those instead of every free leaf of the window.
#pragma once

#include <memory>
#include <string>

#include "perception/depth_scan.hpp"
#include "perception/grid.hpp"

namespace octomap {
class OcTree;
}

namespace ahead::perception {

struct MappingParams {
  double resolution_m = 0.1;
  double band_min_m = 0.1;
  double band_max_m = 1.8;
  double camera_height_m = 1.5;
  int carve_every = 16;  // carve free space along one ray in this many
  double max_range_m = 6.0;
  int64_t period_ns = 500'000'000;            // integrate about 2 Hz
  int64_t modelled_latency_ns = 300'000'000;  // lockstep: map visible this long after the scan
};

class StaticMapper {
 public:
  explicit StaticMapper(const MappingParams& params = {});
  ~StaticMapper();
  // A fresh, empty map with these parameters.
  void configure(const MappingParams& params);
  // Integrates structure points seen from the pose (world frame, z above the floor).
  void integrate(const hal::Pose2D& pose, const MapPoint* points, size_t count);
  // The obstacle band of the octree in the window centred on (x, y).
  void extract(double center_x_m, double center_y_m, StaticGrid& out) const;
  // Standard OctoMap binary file (readable by octovis, binvox tools, the OctoMap API).
  bool save(const std::string& path) const;
  size_t leaf_count() const;
  const MappingParams& params() const { return params_; }

 private:
  struct OccupiedBand;  // keys of the occupied voxels in the obstacle band

  MappingParams params_;
  std::unique_ptr<octomap::OcTree> tree_;
  std::unique_ptr<OccupiedBand> band_;
};

}  // namespace ahead::perception
