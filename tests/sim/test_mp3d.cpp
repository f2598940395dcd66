// Matterport3D / HA-R2R loaders: the real files in ../shared/data (skipped, saying so,
// when absent) and malformed input (always).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <numbers>

#include "sim_hal/mp3d.hpp"
#include "sim_hal/sim_world.hpp"
#include "tests/sim/world_digest.hpp"
#include "tests/support/data_dir.hpp"

namespace ahead::sim {
namespace {

std::string ha_val_seen() { return test::data_dir() + "/HA-VLN/HA-R2R-DE/HA_val_seen.json"; }

std::filesystem::path temp_file(const std::string& name, const std::string& content) {
  const auto path = std::filesystem::temp_directory_path() / ("ahead_mp3d_" + std::to_string(::getpid()) + "_" + name);
  std::ofstream(path) << content;
  return path;
}

// Recorded at 8f01b35 (before scenario files changed the crowd and the renderer): the
// Matterport worlds unfold as they did then (tests/sim/world_digest.hpp).
TEST(Mp3dData, WorldsUnfoldAsBeforeBitForBit) {
  AHEAD_REQUIRE_DATA();
  std::vector<EpisodeRecord> records;
  std::string error;
  ASSERT_TRUE(read_episode_file(ha_val_seen(), records, error)) << error;
  Mp3dDataset data(test::data_dir(), {});
  ASSERT_TRUE(data.load_annotations(error)) << error;
  const std::pair<const char*, uint64_t> recorded[] = {
      {"ha-r2r-de:5593", 0x758d16dd87b8c8dfull}, {"ha-r2r-de:5051", 0xaf9d002f78735b94ull},
      {"ha-r2r-de:7283", 0x1aa1380d37ad595cull}, {"ha-r2r-de:2327", 0xd31d65323ff03cffull},
      {"ha-r2r-de:851", 0xf69ea0f562877636ull},  {"ha-r2r-de:2828", 0x5cb569d50b6e023aull}};
  size_t next = 0;
  for (size_t i = 0; i < records.size() && next < std::size(recorded); i += 37) {
    Episode e;
    std::string message;
    if (data.build_episode(records[i], ha_val_seen(), e, message) != BuildOutcome::kOk) continue;
    EXPECT_EQ(e.id, recorded[next].first);
    EXPECT_EQ(testing::world_digest(e, 300), recorded[next].second) << e.id;
    ++next;
  }
  EXPECT_EQ(next, std::size(recorded));
}

TEST(Mp3dData, LoadsHaValSeenAndBuildsSingleFloorEpisodes) {
  AHEAD_REQUIRE_DATA();
  std::vector<EpisodeRecord> records;
  std::string error;
  ASSERT_TRUE(read_episode_file(ha_val_seen(), records, error)) << error;
  EXPECT_EQ(records.size(), 340u);
  Mp3dDataset data(test::data_dir(), {});
  ASSERT_TRUE(data.load_annotations(error)) << error;
  int ok = 0, excluded = 0;
  for (const EpisodeRecord& r : records) {
    Episode e;
    std::string message;
    const BuildOutcome outcome = data.build_episode(r, ha_val_seen(), e, message);
    ASSERT_NE(outcome, BuildOutcome::kError) << message;
    if (outcome == BuildOutcome::kExcluded) {
      ++excluded;
      continue;
    }
    ++ok;
    // Start, route and goal lie in free space of the built world.
    EXPECT_GT(e.map->clearance_m(Point2{e.start.x_m, e.start.y_m}), 0.3) << e.id;
    for (const Point2& w : e.route) EXPECT_GT(e.map->clearance_m(w), 0.3) << e.id;
    EXPECT_EQ(e.route.size() + 1, r.path.size());
    // R2R paths are shortest paths on the 3D graph; on the floor plane the distance can
    // only be shorter (no height differences), and not by much.
    if (r.distance_m > 0) {
      EXPECT_LE(e.shortest_path_m, r.distance_m + 0.05) << e.id;
      EXPECT_GE(e.shortest_path_m, 0.75 * r.distance_m) << e.id;
    }
  }
  EXPECT_EQ(ok + excluded, 340);
  EXPECT_GT(ok, 250);  // most paths stay on one floor
  EXPECT_GT(excluded, 0);
  RecordProperty("loaded", ok);
  RecordProperty("excluded", excluded);
}

TEST(Mp3dData, FirstEpisodeMatchesTheFile) {
  AHEAD_REQUIRE_DATA();
  std::vector<EpisodeRecord> records;
  std::string error;
  ASSERT_TRUE(read_episode_file(ha_val_seen(), records, error)) << error;
  Mp3dDataset data(test::data_dir(), {});
  ASSERT_TRUE(data.load_annotations(error));
  Episode e;
  std::string message;
  ASSERT_EQ(data.build_episode(records[0], ha_val_seen(), e, message), BuildOutcome::kOk) << message;
  EXPECT_EQ(e.id, "ha-r2r-de:5593");
  EXPECT_EQ(e.scan, "vyrNrziPKCB");
  // Start: viewpoint c8a5472a... at the file's heading 0.053 rad from +y toward +x.
  const ScanGraph* graph = nullptr;
  ASSERT_TRUE(data.scan_graph("vyrNrziPKCB", graph, error));
  const ScanViewpoint& start = graph->viewpoints[static_cast<size_t>(graph->index.at(records[0].path[0]))];
  EXPECT_DOUBLE_EQ(e.start.x_m, start.position_m.x_m);
  EXPECT_NEAR(e.start.yaw_rad, std::numbers::pi / 2 - 0.053, 1e-12);
  EXPECT_EQ(e.instruction, records[0].instructions[0]);
  // The annotated person of this path's scan is among the people (on this floor).
  bool annotated = false;
  for (const PersonSpec& p : e.people) annotated |= p.annotated;
  EXPECT_TRUE(annotated);
  SimWorld world;
  ASSERT_TRUE(world.configure({}, e, 1));
  EXPECT_GT(world.people().size(), e.people.size());  // plus the background crowd
}

TEST(Mp3dData, UnknownScanAndMissingViewpointAreClearErrors) {
  AHEAD_REQUIRE_DATA();
  Mp3dDataset data(test::data_dir(), {});
  EpisodeRecord r;
  r.scan = "noSuchScan";
  r.path = {"a", "b"};
  r.instructions = {"go"};
  Episode e;
  std::string message;
  EXPECT_EQ(data.build_episode(r, "f.json", e, message), BuildOutcome::kError);
  EXPECT_NE(message.find("unknown scan 'noSuchScan'"), std::string::npos) << message;
  r.scan = "vyrNrziPKCB";
  r.path = {"c8a5472a5ef243319ffa4f88d3ddb4bd", "0000deadbeef"};
  EXPECT_EQ(data.build_episode(r, "f.json", e, message), BuildOutcome::kError);
  EXPECT_NE(message.find("f.json"), std::string::npos);
  EXPECT_NE(message.find("0000deadbeef"), std::string::npos) << message;
}

TEST(Mp3dFiles, MalformedTruncatedAndWrongShapedFilesAreOneLineErrors) {
  std::vector<EpisodeRecord> records;
  std::string error;
  const auto truncated = temp_file("trunc.json", R"([{"scan": "x", "path_id": 1, "path": ["a", "b")");
  EXPECT_FALSE(read_episode_file(truncated.string(), records, error));
  EXPECT_NE(error.find(truncated.string()), std::string::npos);
  EXPECT_NE(error.find("truncated"), std::string::npos);
  EXPECT_EQ(error.find('\n'), std::string::npos);

  const auto not_array = temp_file("obj.json", R"({"scan": "x"})");
  EXPECT_FALSE(read_episode_file(not_array.string(), records, error));
  EXPECT_NE(error.find("array"), std::string::npos);

  const auto missing =
      temp_file("missing.json", R"([{"scan": "x", "path_id": 1, "heading": 0, "instructions": ["go"]}])");
  EXPECT_FALSE(read_episode_file(missing.string(), records, error));
  EXPECT_NE(error.find("episode 0: missing 'path'"), std::string::npos) << error;

  const auto wrong =
      temp_file("wrong.json", R"([{"scan": 3, "path_id": 1, "path": [], "heading": 0, "instructions": []}])");
  EXPECT_FALSE(read_episode_file(wrong.string(), records, error));
  EXPECT_NE(error.find("wrong type"), std::string::npos);

  // A number past double's range is nlohmann's out_of_range, not a parse_error (found by
  // fuzzing the answer parsers): an error, never an exception out of the reader.
  const auto overflow = temp_file("overflow.json", R"([{"scan": "x", "path_id": 1, "heading": 5e999}])");
  EXPECT_FALSE(read_episode_file(overflow.string(), records, error));
  EXPECT_NE(error.find(overflow.string() + ": malformed JSON"), std::string::npos) << error;
  EXPECT_EQ(error.find('\n'), std::string::npos);

  EXPECT_FALSE(read_episode_file("/nonexistent/HA_x.json", records, error));
  EXPECT_NE(error.find("no such file"), std::string::npos);
  EXPECT_TRUE(records.empty());  // nothing partly loaded
  for (const auto& p : {truncated, not_array, missing, wrong, overflow}) std::filesystem::remove(p);
}

TEST(Mp3dFiles, ActivityTextMapsToMotion) {
  EXPECT_EQ(activity_motion("hallway:A child running through the hallway.").behavior, PersonBehavior::kPatrol);
  EXPECT_GT(activity_motion("hallway:A child running through the hallway.").speed_factor, 1.0);
  EXPECT_EQ(activity_motion("living room:Someone talking on the phone while pacing.").behavior,
            PersonBehavior::kPatrol);
  EXPECT_EQ(activity_motion("bedroom:Someone reading a book in bed.").behavior, PersonBehavior::kStanding);
  EXPECT_EQ(activity_motion("dining room:A couple having a candlelit dinner.").group_size, 2);
  EXPECT_EQ(activity_motion("lounge:A group of friends watching a sports game.").group_size, 3);
  EXPECT_EQ(activity_motion("office:An individual cleaning or vacuuming.").behavior, PersonBehavior::kPatrol);
}

}  // namespace
}  // namespace ahead::sim
