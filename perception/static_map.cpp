#include "perception/static_map.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <unordered_map>

#include <octomap/OcTree.h>

namespace ahead::perception {

struct StaticMapper::OccupiedBand {
  std::unordered_map<octomap::OcTreeKey, float, octomap::OcTreeKey::KeyHash> occupancy;  // key -> probability

  void update(const octomap::OcTree& tree, const octomap::OcTreeKey& key, const octomap::OcTreeNode* node) {
    if (node && tree.isNodeOccupied(node)) {
      occupancy[key] = static_cast<float>(node->getOccupancy());
    } else {
      occupancy.erase(key);
    }
  }
};

StaticMapper::StaticMapper(const MappingParams& params) { configure(params); }
StaticMapper::~StaticMapper() = default;

void StaticMapper::configure(const MappingParams& params) {
  params_ = params;
  tree_ = std::make_unique<octomap::OcTree>(params.resolution_m);
  band_ = std::make_unique<OccupiedBand>();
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
        if (occupied.count(k)) continue;
        const octomap::OcTreeNode* node = tree_->updateNode(k, false, true);
        if (band_->occupancy.count(k)) band_->update(*tree_, k, node);
      }
    }
  }
  const octomap::key_type band_lo = tree_->coordToKey(params_.band_min_m),
                          band_hi = tree_->coordToKey(params_.band_max_m);
  for (const octomap::OcTreeKey& k : occupied) {
    const octomap::OcTreeNode* node = tree_->updateNode(k, true, true);
    if (k[2] >= band_lo && k[2] <= band_hi) band_->update(*tree_, k, node);
  }
}

void StaticMapper::extract(double center_x_m, double center_y_m, StaticGrid& out) const {
  auto& grid = out.occupancy;
  grid.origin = GridWindow<kStaticGridCells>::centred_on(center_x_m, center_y_m);
  grid.cells.fill(0.0f);
  constexpr auto n = static_cast<int32_t>(kStaticGridCells);
  const double half = 0.5 * tree_->getResolution() - 1e-6;  // lazy updates never prune: leaves are voxels
  for (const auto& [k, p] : band_->occupancy) {
    const octomap::point3d centre = tree_->keyToCoord(k);
    // Every lattice cell the voxel's footprint overlaps (voxel and cell sizes differ).
    const int32_t c0 = std::max(0, lattice_index(centre.x() - half) - grid.origin.ix);
    const int32_t c1 = std::min(n - 1, lattice_index(centre.x() + half) - grid.origin.ix);
    const int32_t r0 = std::max(0, lattice_index(centre.y() - half) - grid.origin.iy);
    const int32_t r1 = std::min(n - 1, lattice_index(centre.y() + half) - grid.origin.iy);
    if (c0 > c1 || r0 > r1) continue;  // outside the window
    for (int32_t r = r0; r <= r1; ++r) {
      for (int32_t c = c0; c <= c1; ++c) {
        float& cell = grid.at(static_cast<size_t>(c), static_cast<size_t>(r));
        cell = std::max(cell, p);
      }
    }
  }
}

bool StaticMapper::save(const std::string& path) const {
  std::ofstream out(path, std::ios::binary);          // the stream overload does not print progress
  auto& tree = const_cast<octomap::OcTree&>(*tree_);  // saving is the last use of the map
  tree.updateInnerOccupancy();
  return out && tree.writeBinary(out) && out.good();
}

}  // namespace ahead::perception
