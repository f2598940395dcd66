// The dataset's JSON parsers on their own (no data folder needed): every wrong type or
// value is a one-line error naming the file, never an exception out of the parser (a
// json type_error escaped before these checks and ended `ahead eval`), and a rejected
// file changes nothing. fuzz/targets/{episode,connectivity,annotations}_json.cpp hold
// the same contracts for any input.
#include <gtest/gtest.h>

#include <map>
#include <string>
#include <vector>

#include "sim_hal/mp3d.hpp"

namespace ahead::sim {
namespace {

std::string viewpoint(const std::string& id, const std::string& x, const std::string& included = "true",
                      const std::string& unobstructed = "[false, true]", const std::string& height = "1.5") {
  return R"({"image_id": )" + id + R"(, "pose": [1,0,0,)" + x + R"(, 0,1,0,0, 0,0,1,1.5, 0,0,0,1], "included": )" +
         included + R"(, "unobstructed": )" + unobstructed + R"(, "height": )" + height + "}";
}

TEST(Mp3dParsers, ConnectivityOfWrongTypesOrOutOfBoundsIsAnErrorNotAnException) {
  const std::string good_b = viewpoint(R"("b")", "2.0", "true", "[true, false]");
  ScanGraph graph;
  std::string error;
  ASSERT_TRUE(parse_connectivity_json("[" + viewpoint(R"("a")", "0.5") + ", " + good_b + "]", "scan.json", "s", 0.5,
                                      graph, error))
      << error;
  ASSERT_EQ(graph.viewpoints.size(), 2u);
  EXPECT_EQ(graph.edges.size(), 1u);
  const std::vector<std::string> bad = {
      viewpoint("7", "0.5"),                                             // image_id a number
      viewpoint(R"("a")", R"("x")"),                                     // a coordinate a string
      viewpoint(R"("a")", "1e300"),                                      // past the building's bounds
      viewpoint(R"("a")", "0.5", "1"),                                   // included a number
      viewpoint(R"("a")", "0.5", "true", "[false, 1]"),                  // unobstructed not booleans
      viewpoint(R"("a")", "0.5", "true", "[false]"),                     // unobstructed of the wrong size
      viewpoint(R"("a")", "0.5", "true", "[false, true]", R"("tall")"),  // height a string
  };
  for (const std::string& a : bad) {
    ScanGraph g;
    EXPECT_FALSE(parse_connectivity_json("[" + a + ", " + good_b + "]", "scan.json", "s", 0.5, g, error)) << a;
    EXPECT_EQ(error.rfind("scan.json: viewpoint 0", 0), 0u) << error;
    EXPECT_TRUE(g.viewpoints.empty()) << "nothing kept from a rejected file";
  }
}

TEST(Mp3dParsers, EpisodesWithAPathIdOutsideItsRangeAreAnError) {
  std::vector<EpisodeRecord> out;
  std::string error;
  const auto episode = [](const std::string& path_id) {
    return R"([{"scan": "s", "path_id": )" + path_id +
           R"(, "path": ["a", "b"], "heading": 1.0, "instructions": ["go"]}])";
  };
  ASSERT_TRUE(parse_episode_json(episode("12"), "e.json", out, error)) << error;
  EXPECT_EQ(out.at(0).path_id, 12);
  for (const char* bad : {"-1", "4294967296", "1.5"}) {
    EXPECT_FALSE(parse_episode_json(episode(bad), "e.json", out, error)) << bad;
    EXPECT_NE(error.find("e.json: episode 0"), std::string::npos) << error;
  }
  EXPECT_EQ(out.size(), 1u) << "the last good records kept";
}

TEST(Mp3dParsers, AnnotationsAreKeptOnlyWhenTheWholeFileIsValid) {
  std::map<std::string, std::vector<AnnotatedHuman>> out;
  std::string error;
  ASSERT_TRUE(parse_annotations_json(R"({"s": {"a": ["tv:watching", 1, 90]}})", "h.json", out, error)) << error;
  ASSERT_EQ(out.at("s").size(), 1u);
  EXPECT_FALSE(
      parse_annotations_json(R"({"s": {"a": ["tv:watching", 1, 90]}, "t": {"b": [1, 1, 90]}})", "h.json", out, error));
  EXPECT_EQ(error, "h.json: t/b: expected [description, model, heading_deg]");
  EXPECT_EQ(out.at("s").size(), 1u) << "the earlier annotations, not half of the new file";
  EXPECT_FALSE(parse_annotations_json("{\"s\\n\": 3}", "h.json", out, error));
  EXPECT_EQ(error, "h.json: scan s? is not an object") << "one line";
}

}  // namespace
}  // namespace ahead::sim
