// OctoMap static map: integration, the 2D band grid, the .bt file, and the mapping
// thread's lockstep visibility.
#include <gtest/gtest.h>

#include <filesystem>
#include <memory>

#include <octomap/OcTree.h>

#include "perception/mapping_worker.hpp"
#include "perception/static_map.hpp"
#include "tests/perception/perception_test_scenes.hpp"

namespace ahead::perception {
namespace {

// Structure points of a wall x = 4 (y in 0..3, z in 0.2..1.6), seen from (1, 1.5).
std::vector<MapPoint> wall_points() {
  std::vector<MapPoint> points;
  for (double y = 0.0; y <= 3.0; y += 0.05) {
    for (double z = 0.2; z <= 1.6; z += 0.2) points.push_back({4.0f, static_cast<float>(y), static_cast<float>(z)});
  }
  return points;
}

TEST(StaticMap, WallBecomesOccupiedBandCells) {
  StaticMapper mapper;
  const auto points = wall_points();
  for (int i = 0; i < 3; ++i) mapper.integrate({1.0, 1.5, 0.0}, points.data(), points.size());
  auto grid = std::make_unique<StaticGrid>();
  mapper.extract(1.0, 1.5, *grid);
  EXPECT_GT(grid->occupancy.at_lattice(lattice_index(4.03), lattice_index(1.5)), 0.5f);
  EXPECT_EQ(grid->occupancy.at_lattice(lattice_index(2.5), lattice_index(1.5)), 0.0f);   // free (carved) in between
  EXPECT_EQ(grid->occupancy.at_lattice(lattice_index(4.03), lattice_index(5.0)), 0.0f);  // unknown
}

TEST(StaticMap, SavedFileIsAStandardOctomapBinary) {
  StaticMapper mapper;
  const auto points = wall_points();
  mapper.integrate({1.0, 1.5, 0.0}, points.data(), points.size());
  const auto path = std::filesystem::temp_directory_path() / ("ahead_map_" + std::to_string(::getpid()) + ".bt");
  ASSERT_TRUE(mapper.save(path.string()));
  octomap::OcTree loaded(0.1);
  ASSERT_TRUE(loaded.readBinary(path.string()));
  EXPECT_DOUBLE_EQ(loaded.getResolution(), 0.1);
  EXPECT_GT(loaded.getNumLeafNodes(), 0u);
  const octomap::OcTreeNode* node = loaded.search(4.0, 1.5, 0.8);
  ASSERT_NE(node, nullptr);
  EXPECT_TRUE(loaded.isNodeOccupied(node));
  std::filesystem::remove(path);
  EXPECT_FALSE(mapper.save("/nonexistent-dir/map.bt"));
}

TEST(MappingWorker, LockstepGridBecomesVisibleExactlyAfterTheModelledLatency) {
  const auto map = sim::testing::room(6.0, 4.0);
  const hal::PanoramaFrame frame = testing::render(*map, {}, {2.0, 2.0, 0.0});
  DepthScan scan;
  scan.configure(frame.spec, {});
  scan.process(frame);
  MappingParams params;
  params.modelled_latency_ns = 300'000'000;
  MappingWorker worker;
  worker.start(params, rt::TimingMode::kLockstep);
  ASSERT_TRUE(worker.maybe_submit(scan, 1'000'000'000));
  EXPECT_FALSE(worker.maybe_submit(scan, 1'050'000'000));  // busy, and within the period
  auto grid = std::make_unique<StaticGrid>();
  EXPECT_FALSE(worker.poll(1'250'000'000, *grid));  // not yet visible, however fast the thread
  ASSERT_TRUE(worker.poll(1'300'000'000, *grid));
  EXPECT_EQ(grid->version, 1u);
  EXPECT_EQ(grid->stamp_ns, 1'000'000'000);
  EXPECT_GT(grid->occupancy.at_lattice(lattice_index(6.02), lattice_index(2.0)), 0.5f);  // the wall x = 6
  EXPECT_FALSE(worker.poll(1'400'000'000, *grid));                                       // nothing new
  EXPECT_TRUE(worker.stop());
}

TEST(MappingWorker, RealTimeResultArrivesWithoutWaitingTheLoop) {
  const auto map = sim::testing::room(6.0, 4.0);
  const hal::PanoramaFrame frame = testing::render(*map, {}, {2.0, 2.0, 0.0});
  DepthScan scan;
  scan.configure(frame.spec, {});
  scan.process(frame);
  MappingWorker worker;
  worker.start({}, rt::TimingMode::kRealTime);
  ASSERT_TRUE(worker.maybe_submit(scan, 0));
  auto grid = std::make_unique<StaticGrid>();
  bool got = false;
  for (int i = 0; i < 2000 && !got; ++i) {  // poll never blocks; give the thread up to 2 s
    got = worker.poll(0, *grid);
    if (!got) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  EXPECT_TRUE(got);
  worker.stop();
}

}  // namespace
}  // namespace ahead::perception
