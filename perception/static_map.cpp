#include "perception/static_map.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>

#include <octomap/OcTree.h>

namespace ahead::perception {

StaticMapper::StaticMapper(const MappingParams& params) : params_(params), tree_(std::make_unique<octomap::OcTree>(params.resolution_m)) {}
StaticMapper::~StaticMapper() = default;

void StaticMapper::configure(const MappingParams& params) {
  params_ = params;
  tree_ = std::make_unique<octomap::OcTree>(params.resolution_m);
}

size_t StaticMapper::leaf_count() const { return tree_->getNumLeafNodes(); }

void StaticMapper::integrate(const hal::Pose2D& pose, const MapPoint* points, size_t count) {
  const octomap::point3d origin(static_cast<float>(pose.x_m), static_cast<float>(pose.y_m),
                                static_cast<float>(params_.camera_height_m));
  octomap::KeySet occupied;
  octomap::KeyRay ray;
  for (size_t i = 0; i < count; ++i) {
    const octomap::point3d p(points[i].x_m, points[i].y_m, points[i].z_m);
    if ((p - origin).norm() > params_.max_range_m) continue;
    octomap::OcTreeKey key;
    if (tree_->coordToKeyChecked(p, key)) occupied.insert(key);
    if (params_.carve_every > 0 && i % static_cast<size_t>(params_.carve_every) == 0 &&
        tree_->computeRayKeys(origin, p, ray)) {
      for (const octomap::OcTreeKey& k : ray) {
        if (!occupied.count(k)) tree_->updateNode(k, false, true);
      }
    }
  }
  for (const octomap::OcTreeKey& k : occupied) tree_->updateNode(k, true, true);
  tree_->updateInnerOccupancy();
}

void StaticMapper::extract(double center_x_m, double center_y_m, StaticGrid& out) const {
  auto& grid = out.occupancy;
  grid.origin = GridWindow<kStaticGridCells>::centred_on(center_x_m, center_y_m);
  grid.cells.fill(0.0f);
  const double x0 = grid.origin.ix * kSogmCellM, y0 = grid.origin.iy * kSogmCellM;
  const double extent = kStaticGridCells * kSogmCellM;
  const octomap::point3d lo(static_cast<float>(x0), static_cast<float>(y0), static_cast<float>(params_.band_min_m));
  const octomap::point3d hi(static_cast<float>(x0 + extent), static_cast<float>(y0 + extent),
                            static_cast<float>(params_.band_max_m));
  constexpr auto n = static_cast<int32_t>(kStaticGridCells);
  for (auto it = tree_->begin_leafs_bbx(lo, hi), end = tree_->end_leafs_bbx(); it != end; ++it) {
    if (!tree_->isNodeOccupied(*it)) continue;
    const float p = static_cast<float>(it->getOccupancy());
    const double half = 0.5 * it.getSize() - 1e-6;
    // Every lattice cell the voxel's footprint overlaps (voxel and cell sizes differ).
    const int32_t c0 = std::max(0, lattice_index(it.getX() - half) - grid.origin.ix);
    const int32_t c1 = std::min(n - 1, lattice_index(it.getX() + half) - grid.origin.ix);
    const int32_t r0 = std::max(0, lattice_index(it.getY() - half) - grid.origin.iy);
    const int32_t r1 = std::min(n - 1, lattice_index(it.getY() + half) - grid.origin.iy);
    for (int32_t r = r0; r <= r1; ++r) {
      for (int32_t c = c0; c <= c1; ++c) {
        float& cell = grid.at(static_cast<size_t>(c), static_cast<size_t>(r));
        cell = std::max(cell, p);
      }
    }
  }
}

bool StaticMapper::save(const std::string& path) const {
  std::ofstream out(path, std::ios::binary);  // the stream overload does not print progress
  return out && const_cast<octomap::OcTree&>(*tree_).writeBinary(out) && out.good();
}

}  // namespace ahead::perception
