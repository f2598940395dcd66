// Matterport3D worlds and HA-R2R / R2R episodes from ../shared/data (read at run time).
//
// World of an episode: the floor layer of its start viewpoint. Floors are clusters of
// included viewpoints by floor height (camera z - camera height above the floor), split
// where sorted heights jump by more than layer_gap_m. Free space = discs around the
// layer's viewpoints plus corridors along its navigable edges; everything else is wall.
// Episodes whose path leaves the start layer (stairs) are excluded and counted — multi-
// floor worlds are not supported yet.
//
// People: the HA-VLN annotations of the layer (activity text -> standing, pacing or a
// small group), plus the background crowd the simulator adds.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "sim_hal/episode.hpp"

namespace ahead::sim {

struct Mp3dWorldParams {
  double resolution_m = 0.05;
  double disc_radius_m = 1.0;     // free disc around each viewpoint
  double corridor_width_m = 1.0;  // free corridor along each navigable edge
  double layer_gap_m = 0.5;       // floor-height jump that separates two floors
  double ceiling_height_m = 2.5;
  double crowd_density_per_m2 =
      0.02;  // background walkers per m^2 of free space (~10 people per episode with the annotated ones)
};

enum class EpisodeFormat { kHaR2rDe, kR2r };

// One record of an R2R-style episode file (set-up time only).
struct EpisodeRecord {
  int index = 0;  // position in the file
  std::string scan;
  int path_id = 0;
  std::vector<std::string> path;  // viewpoint ids
  double heading_rad = 0.0;       // Matterport convention: from +y, positive toward +x
  std::vector<std::string> instructions;
  double distance_m = -1.0;  // path length from the file (absent in R2R test)
};

// Reads a whole episode file; false with a one-line error naming the file otherwise.
[[nodiscard]] bool read_episode_file(const std::string& path, std::vector<EpisodeRecord>& out, std::string& error);
// The same from the file's text (name: the file, for the errors); out changes only on success.
[[nodiscard]] bool parse_episode_json(const std::string& text, const std::string& name, std::vector<EpisodeRecord>& out,
                                      std::string& error);

struct ScanViewpoint {
  std::string id;
  Point2 position_m;
  double camera_z_m = 0.0;
  double floor_z_m = 0.0;
  bool included = false;
  int layer = -1;
};

struct ScanGraph {
  std::string scan;
  std::vector<ScanViewpoint> viewpoints;
  std::vector<std::pair<int, int>> edges;  // navigable, both ends included, i < j
  std::unordered_map<std::string, int> index;
  int layer_count = 0;
};

struct AnnotatedHuman {
  std::string viewpoint;
  std::string description;  // "region:activity"
  double heading_deg = 0.0;
};

// A viewpoint's coordinates and camera height are within this of the origin (a building;
// a file that says otherwise is refused rather than turned into a world of that size).
inline constexpr double kMaxMp3dCoordinateM = 10'000.0;

// The parsers of the dataset's JSON files, from their text (name: the file, for the
// errors); out changes only on success. Mp3dDataset reads the files with them.
[[nodiscard]] bool parse_connectivity_json(const std::string& text, const std::string& name, const std::string& scan,
                                           double layer_gap_m, ScanGraph& out, std::string& error);
[[nodiscard]] bool parse_annotations_json(const std::string& text, const std::string& name,
                                          std::map<std::string, std::vector<AnnotatedHuman>>& out, std::string& error);

enum class BuildOutcome { kOk, kExcluded, kError };

class Mp3dDataset {
 public:
  Mp3dDataset(std::string data_dir, Mp3dWorldParams params);
  // Loads the HA-VLN annotations (needed for people); false with an error otherwise.
  [[nodiscard]] bool load_annotations(std::string& error);
  // Loads (and caches) a scan's connectivity graph.
  [[nodiscard]] bool scan_graph(const std::string& scan, const ScanGraph*& out, std::string& error);
  // Builds the episode of one record (instruction 0). kExcluded: message says why.
  BuildOutcome build_episode(const EpisodeRecord& record, const std::string& source, Episode& out,
                             std::string& message);

  const std::string& data_dir() const { return data_dir_; }
  std::string connectivity_path(const std::string& scan) const;
  std::string annotations_path() const;

 private:
  struct Layer {
    std::shared_ptr<WorldMap> map;
    std::shared_ptr<WalkGraph> graph;
    std::vector<int> viewpoints;          // scan viewpoint index per graph node
    std::vector<double> node_distance_m;  // scratch for shortest paths
  };
  const Layer& layer(const ScanGraph& graph, int layer_id);
  double graph_distance_m(const Layer& layer, int from_vp, int to_vp) const;

  std::string data_dir_;
  Mp3dWorldParams params_;
  std::map<std::string, std::unique_ptr<ScanGraph>> graphs_;
  std::map<std::pair<std::string, int>, Layer> layers_;
  std::map<std::string, std::vector<AnnotatedHuman>> humans_;
  bool annotations_loaded_ = false;
};

// Maps an annotation's activity text to people: behaviour and group size.
struct ActivityMotion {
  PersonBehavior behavior = PersonBehavior::kStanding;
  int group_size = 1;
  double speed_factor = 1.0;
};
ActivityMotion activity_motion(const std::string& description);

// Resolves an --episodes FILE: as given if it exists, else under the data folder's
// HA-R2R-DE (ha-r2r-de) or R2R (r2r) directory.
std::string resolve_episode_file(const std::string& data_dir, EpisodeFormat format, const std::string& file);

}  // namespace ahead::sim
