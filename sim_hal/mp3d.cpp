#include "sim_hal/mp3d.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <queue>
#include <sstream>

#include <nlohmann/json.hpp>

namespace ahead::sim {
namespace {

using nlohmann::json;

bool read_text_file(const std::string& path, std::string& out, std::string& error) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    error = path + ": cannot open (" + (std::filesystem::exists(path) ? "unreadable" : "no such file") + ")";
    return false;
  }
  out.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  return true;
}

// A key from the file in an error message: one line whatever it holds.
std::string one_line_text(std::string text) {
  for (char& c : text) {
    if (static_cast<unsigned char>(c) < 0x20) c = '?';
  }
  return text;
}

bool parse_json_text(const std::string& text, const std::string& name, json& out, std::string& error) {
  try {
    out = json::parse(text);
  } catch (const json::parse_error& e) {
    error = name + ": malformed or truncated JSON (byte " + std::to_string(e.byte) + ")";
    return false;
  } catch (const json::exception& e) {  // e.g. a number past double's range (out_of_range 406)
    error = name + ": malformed JSON: " + e.what();
    return false;
  }
  return true;
}

bool contains_any(const std::string& text, std::initializer_list<const char*> words) {
  for (const char* w : words) {
    if (text.find(w) != std::string::npos) return true;
  }
  return false;
}

// Matterport heading (from +y, positive toward +x) to REP-103 yaw (from +x, CCW).
double mp3d_heading_to_yaw(double heading_rad) {
  return std::remainder(std::numbers::pi / 2 - heading_rad, 2 * std::numbers::pi);
}

}  // namespace

ActivityMotion activity_motion(const std::string& description) {
  std::string text = description;
  std::transform(text.begin(), text.end(), text.begin(), [](unsigned char c) { return std::tolower(c); });
  const size_t colon = text.find(':');
  if (colon != std::string::npos) text = text.substr(colon + 1);  // drop the region
  ActivityMotion m;
  if (contains_any(text, {"walk",
                          "running",
                          "run ",
                          "pacing",
                          "danc",
                          "vacuum",
                          "jog",
                          "rush",
                          "entering or exiting",
                          "exploring",
                          "searching",
                          "mopping",
                          "sweeping",
                          "chasing",
                          "carrying",
                          "workout",
                          "exercis",
                          "cleaning",
                          "greeting a pet",
                          "looking around"})) {
    m.behavior = PersonBehavior::kPatrol;
    if (contains_any(text, {"running", "rush", "quickly", "jog"})) m.speed_factor = 1.4;
    if (contains_any(text, {"pacing", "vacuum", "cleaning", "mopping", "sweeping", "exploring", "searching"})) {
      m.speed_factor = 0.6;
    }
  }
  if (contains_any(text, {"couple"})) {
    m.group_size = 2;
  } else if (contains_any(text, {"family", "group", "friends", "children", "people", "students", "team"})) {
    m.group_size = 3;
  }
  return m;
}

std::string resolve_episode_file(const std::string& data_dir, EpisodeFormat format, const std::string& file) {
  if (std::filesystem::exists(file)) return file;
  const std::string sub = format == EpisodeFormat::kHaR2rDe ? "HA-VLN/HA-R2R-DE/" : "HA-VLN/R2R/";
  return data_dir + "/" + sub + file;
}

bool read_episode_file(const std::string& path, std::vector<EpisodeRecord>& out, std::string& error) {
  std::string text;
  return read_text_file(path, text, error) && parse_episode_json(text, path, out, error);
}

bool parse_episode_json(const std::string& text, const std::string& path, std::vector<EpisodeRecord>& out,
                        std::string& error) {
  json doc;
  if (!parse_json_text(text, path, doc, error)) return false;
  if (!doc.is_array()) {
    error = path + ": expected a JSON array of episodes";
    return false;
  }
  std::vector<EpisodeRecord> records;
  records.reserve(doc.size());
  for (size_t i = 0; i < doc.size(); ++i) {
    const json& e = doc[i];
    const std::string where = path + ": episode " + std::to_string(i);
    if (!e.is_object()) {
      error = where + " is not an object";
      return false;
    }
    for (const char* key : {"scan", "path_id", "path", "heading", "instructions"}) {
      if (!e.contains(key)) {
        error = where + ": missing '" + key + "'";
        return false;
      }
    }
    EpisodeRecord r;
    r.index = static_cast<int>(i);
    if (!e["scan"].is_string() || !e["path_id"].is_number_integer() || !e["path"].is_array() ||
        !e["heading"].is_number() || !e["instructions"].is_array()) {
      error = where + ": wrong type (scan string, path_id integer, path array, heading number, instructions array)";
      return false;
    }
    if (!e["path_id"].is_number_unsigned() || e["path_id"].get<uint64_t>() > static_cast<uint64_t>(INT32_MAX)) {
      error = where + ": path_id must be an integer in [0, 2147483647]";
      return false;
    }
    r.scan = e["scan"].get<std::string>();
    r.path_id = e["path_id"].get<int>();
    r.heading_rad = e["heading"].get<double>();
    for (const json& v : e["path"]) {
      if (!v.is_string()) {
        error = where + ": path entries must be viewpoint id strings";
        return false;
      }
      r.path.push_back(v.get<std::string>());
    }
    if (r.path.size() < 2) {
      error = where + ": path needs at least 2 viewpoints";
      return false;
    }
    for (const json& s : e["instructions"]) {
      if (s.is_string()) r.instructions.push_back(s.get<std::string>());
    }
    if (r.instructions.empty()) {
      error = where + ": no instruction text";
      return false;
    }
    if (e.contains("distance") && e["distance"].is_number()) r.distance_m = e["distance"].get<double>();
    records.push_back(std::move(r));
  }
  out = std::move(records);
  return true;
}

Mp3dDataset::Mp3dDataset(std::string data_dir, Mp3dWorldParams params)
    : data_dir_(std::move(data_dir)), params_(params) {}

std::string Mp3dDataset::connectivity_path(const std::string& scan) const {
  return data_dir_ + "/Matterport3DSimulator/connectivity/" + scan + "_connectivity.json";
}

std::string Mp3dDataset::annotations_path() const {
  return data_dir_ + "/HA-VLN/human-annotations/human_motion_text.json";
}

bool parse_annotations_json(const std::string& text, const std::string& path,
                            std::map<std::string, std::vector<AnnotatedHuman>>& out, std::string& error) {
  json doc;
  if (!parse_json_text(text, path, doc, error)) return false;
  if (!doc.is_object()) {
    error = path + ": expected an object {scan: {viewpoint: [description, model, heading]}}";
    return false;
  }
  std::map<std::string, std::vector<AnnotatedHuman>> humans;  // out changes only when all is valid
  for (const auto& [scan, viewpoints] : doc.items()) {
    if (!viewpoints.is_object()) {
      error = path + ": scan " + one_line_text(scan) + " is not an object";
      return false;
    }
    for (const auto& [vp, entry] : viewpoints.items()) {
      if (!entry.is_array() || entry.size() < 3 || !entry[0].is_string() || !entry[2].is_number()) {
        error = path + ": " + one_line_text(scan) + "/" + one_line_text(vp) +
                ": expected [description, model, heading_deg]";
        return false;
      }
      humans[scan].push_back({vp, entry[0].get<std::string>(), entry[2].get<double>()});
    }
  }
  out = std::move(humans);
  return true;
}

bool Mp3dDataset::load_annotations(std::string& error) {
  if (annotations_loaded_) return true;
  std::string text;
  if (!read_text_file(annotations_path(), text, error) ||
      !parse_annotations_json(text, annotations_path(), humans_, error))
    return false;
  annotations_loaded_ = true;
  return true;
}

bool Mp3dDataset::scan_graph(const std::string& scan, const ScanGraph*& out, std::string& error) {
  if (auto it = graphs_.find(scan); it != graphs_.end()) {
    out = it->second.get();
    return true;
  }
  const std::string path = connectivity_path(scan);
  if (!std::filesystem::exists(path)) {
    error = path + ": unknown scan '" + scan + "' (no connectivity graph)";
    return false;
  }
  std::string text;
  auto graph = std::make_unique<ScanGraph>();
  if (!read_text_file(path, text, error) ||
      !parse_connectivity_json(text, path, scan, params_.layer_gap_m, *graph, error))
    return false;
  out = graph.get();
  graphs_[scan] = std::move(graph);
  return true;
}

bool parse_connectivity_json(const std::string& text, const std::string& path, const std::string& scan,
                             double layer_gap_m, ScanGraph& out, std::string& error) {
  json doc;
  if (!parse_json_text(text, path, doc, error)) return false;
  if (!doc.is_array() || doc.empty()) {
    error = path + ": expected a non-empty array of viewpoints";
    return false;
  }
  ScanGraph built;
  ScanGraph* graph = &built;
  graph->scan = scan;
  const size_t n = doc.size();
  const auto number = [](const json& j) { return j.is_number() && std::abs(j.get<double>()) <= kMaxMp3dCoordinateM; };
  for (size_t i = 0; i < n; ++i) {
    const json& v = doc[i];
    bool ok = v.is_object() && v.contains("image_id") && v["image_id"].is_string() && v.contains("pose") &&
              v["pose"].is_array() && v["pose"].size() == 16 && v.contains("included") && v["included"].is_boolean() &&
              v.contains("unobstructed") && v["unobstructed"].is_array() && v["unobstructed"].size() == n &&
              v.contains("height") && number(v["height"]);
    for (size_t k : {3, 7, 11}) ok = ok && number(v["pose"][k]);
    for (size_t j = 0; ok && j < n; ++j) ok = v["unobstructed"][j].is_boolean();
    if (!ok) {
      error = path + ": viewpoint " + std::to_string(i) + " lacks image_id (text), pose[16] (numbers within " +
              std::to_string(static_cast<int>(kMaxMp3dCoordinateM)) + " m), included (true/false), unobstructed[" +
              std::to_string(n) + "] (true/false) or height";
      return false;
    }
    ScanViewpoint vp;
    vp.id = v["image_id"].get<std::string>();
    const json& pose = v["pose"];
    vp.position_m = Point2{pose[3].get<double>(), pose[7].get<double>()};
    vp.camera_z_m = pose[11].get<double>();
    vp.floor_z_m = vp.camera_z_m - v["height"].get<double>();
    vp.included = v["included"].get<bool>();
    graph->index[vp.id] = static_cast<int>(i);
    graph->viewpoints.push_back(vp);
  }
  for (size_t i = 0; i < n; ++i) {
    const json& row = doc[i]["unobstructed"];
    for (size_t j = i + 1; j < n; ++j) {
      if (row[j].get<bool>() && graph->viewpoints[i].included && graph->viewpoints[j].included) {
        graph->edges.emplace_back(static_cast<int>(i), static_cast<int>(j));
      }
    }
  }
  // Floors: cluster included viewpoints by floor height.
  std::vector<int> order;
  for (size_t i = 0; i < n; ++i) {
    if (graph->viewpoints[i].included) order.push_back(static_cast<int>(i));
  }
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return graph->viewpoints[static_cast<size_t>(a)].floor_z_m < graph->viewpoints[static_cast<size_t>(b)].floor_z_m;
  });
  int layer = -1;
  double previous = -std::numeric_limits<double>::infinity();
  for (int i : order) {
    ScanViewpoint& vp = graph->viewpoints[static_cast<size_t>(i)];
    if (vp.floor_z_m - previous > layer_gap_m) ++layer;
    vp.layer = layer;
    previous = vp.floor_z_m;
  }
  graph->layer_count = layer + 1;
  out = std::move(built);
  return true;
}

const Mp3dDataset::Layer& Mp3dDataset::layer(const ScanGraph& graph, int layer_id) {
  const auto key = std::make_pair(graph.scan, layer_id);
  if (auto it = layers_.find(key); it != layers_.end()) return it->second;
  Layer layer;
  std::vector<int> node_of(graph.viewpoints.size(), -1);
  Point2 lo{1e9, 1e9}, hi{-1e9, -1e9};
  std::vector<double> floors;
  for (size_t i = 0; i < graph.viewpoints.size(); ++i) {
    const ScanViewpoint& vp = graph.viewpoints[i];
    if (vp.layer != layer_id) continue;
    node_of[i] = static_cast<int>(layer.viewpoints.size());
    layer.viewpoints.push_back(static_cast<int>(i));
    lo = hal::min_corner(lo, vp.position_m);
    hi = hal::max_corner(hi, vp.position_m);
    floors.push_back(vp.floor_z_m);
  }
  std::nth_element(floors.begin(), floors.begin() + static_cast<long>(floors.size() / 2), floors.end());
  const double pad = params_.disc_radius_m + 0.5;
  auto map = std::make_shared<WorldMap>();
  map->begin(lo - Point2{pad, pad}, hi + Point2{pad, pad}, params_.resolution_m);
  for (int vp : layer.viewpoints)
    map->add_free_disc(graph.viewpoints[static_cast<size_t>(vp)].position_m, params_.disc_radius_m);

  const size_t n = layer.viewpoints.size();
  std::vector<std::vector<std::pair<int, double>>> adjacency(n);
  for (const auto& [a, b] : graph.edges) {
    const int na = node_of[static_cast<size_t>(a)], nb = node_of[static_cast<size_t>(b)];
    if (na < 0 || nb < 0) continue;
    const Point2& pa = graph.viewpoints[static_cast<size_t>(a)].position_m;
    const Point2& pb = graph.viewpoints[static_cast<size_t>(b)].position_m;
    map->add_free_capsule(pa, pb, 0.5 * params_.corridor_width_m);
    const double d = norm(pa - pb);
    adjacency[static_cast<size_t>(na)].push_back({nb, d});
    adjacency[static_cast<size_t>(nb)].push_back({na, d});
  }
  map->finish(floors.empty() ? 0.0 : floors[floors.size() / 2], params_.ceiling_height_m);
  layer.map = map;

  // All-pairs next hops: Dijkstra from every target; the parent of v is v's next hop.
  auto walk = std::make_shared<WalkGraph>();
  walk->nodes.resize(n);
  for (size_t i = 0; i < n; ++i) walk->nodes[i] = graph.viewpoints[static_cast<size_t>(layer.viewpoints[i])].position_m;
  walk->next_hop.assign(n * n, WalkGraph::kNoHop);
  std::vector<double> dist(n);
  for (size_t target = 0; target < n; ++target) {
    std::fill(dist.begin(), dist.end(), std::numeric_limits<double>::infinity());
    using Item = std::pair<double, int>;
    std::priority_queue<Item, std::vector<Item>, std::greater<>> queue;
    dist[target] = 0;
    walk->next_hop[target * n + target] = static_cast<uint16_t>(target);
    queue.push({0.0, static_cast<int>(target)});
    while (!queue.empty()) {
      const auto [d, u] = queue.top();
      queue.pop();
      if (d > dist[static_cast<size_t>(u)]) continue;
      for (const auto& [v, w] : adjacency[static_cast<size_t>(u)]) {
        if (d + w < dist[static_cast<size_t>(v)]) {
          dist[static_cast<size_t>(v)] = d + w;
          walk->next_hop[static_cast<size_t>(v) * n + target] = static_cast<uint16_t>(u);
          queue.push({d + w, v});
        }
      }
    }
  }
  layer.graph = walk;
  return layers_.emplace(key, std::move(layer)).first->second;
}

double Mp3dDataset::graph_distance_m(const Layer& layer, int from_vp, int to_vp) const {
  // Follow next hops from -> to along the layer graph.
  const WalkGraph& walk = *layer.graph;
  const auto node = [&](int vp) {
    return static_cast<size_t>(std::find(layer.viewpoints.begin(), layer.viewpoints.end(), vp) -
                               layer.viewpoints.begin());
  };
  size_t u = node(from_vp);
  const size_t target = node(to_vp);
  double total = 0.0;
  for (size_t guard = 0; u != target && guard < walk.size(); ++guard) {
    const uint16_t next = walk.hop(u, target);
    if (next == WalkGraph::kNoHop) return -1.0;
    total += norm(walk.nodes[next] - walk.nodes[u]);
    u = next;
  }
  return u == target ? total : -1.0;
}

BuildOutcome Mp3dDataset::build_episode(const EpisodeRecord& record, const std::string& source, Episode& out,
                                        std::string& message) {
  const ScanGraph* graph = nullptr;
  if (!scan_graph(record.scan, graph, message)) return BuildOutcome::kError;
  std::vector<int> path;
  for (const std::string& id : record.path) {
    const auto it = graph->index.find(id);
    if (it == graph->index.end()) {
      message = source + ": episode " + std::to_string(record.index) + " (path_id " + std::to_string(record.path_id) +
                ") references viewpoint " + id + " missing from scan " + record.scan;
      return BuildOutcome::kError;
    }
    path.push_back(it->second);
  }
  const int layer_id = graph->viewpoints[static_cast<size_t>(path.front())].layer;
  for (int vp : path) {
    const ScanViewpoint& v = graph->viewpoints[static_cast<size_t>(vp)];
    if (!v.included) {
      message = "viewpoint " + v.id + " is not included in the simulator's graph";
      return BuildOutcome::kExcluded;
    }
    if (v.layer != layer_id) {
      message = "path changes floor (stairs); multi-floor worlds are not supported yet";
      return BuildOutcome::kExcluded;
    }
  }
  const Layer& world = layer(*graph, layer_id);

  Episode e;
  e.id = std::string(source.find("R2R_") != std::string::npos ? "r2r:" : "ha-r2r-de:") + std::to_string(record.path_id);
  e.scan = record.scan;
  e.instruction = record.instructions.front();
  const Point2 start = graph->viewpoints[static_cast<size_t>(path.front())].position_m;
  e.start = {start.x_m, start.y_m, mp3d_heading_to_yaw(record.heading_rad)};
  for (size_t i = 1; i < path.size(); ++i)
    e.route.push_back(graph->viewpoints[static_cast<size_t>(path[i])].position_m);
  e.goal_m = e.route.back();
  e.shortest_path_m = graph_distance_m(world, path.front(), path.back());
  if (e.shortest_path_m < 0) e.shortest_path_m = record.distance_m;
  e.map = world.map;
  e.graph = world.graph;
  e.crowd_count = -1;
  e.crowd_density_per_m2 = params_.crowd_density_per_m2;

  // Annotated people of this floor.
  if (auto it = humans_.find(record.scan); it != humans_.end()) {
    for (const AnnotatedHuman& h : it->second) {
      const auto vp_it = graph->index.find(h.viewpoint);
      if (vp_it == graph->index.end() || graph->viewpoints[static_cast<size_t>(vp_it->second)].layer != layer_id)
        continue;
      const Point2 anchor = graph->viewpoints[static_cast<size_t>(vp_it->second)].position_m;
      const ActivityMotion motion = activity_motion(h.description);
      const double yaw = std::numbers::pi / 2 - h.heading_deg * std::numbers::pi / 180.0;
      const Point2 axis{std::cos(yaw), std::sin(yaw)};
      for (int k = 0; k < motion.group_size; ++k) {
        PersonSpec p;
        p.label = h.description;
        p.annotated = true;
        p.heading_rad = yaw;
        p.speed_factor = motion.speed_factor;
        p.start_m = anchor;
        if (motion.group_size > 1) {
          const double a = yaw + 2.0 * std::numbers::pi * k / motion.group_size;
          const Point2 candidate = anchor + 0.45 * Point2{std::cos(a), std::sin(a)};
          if (world.map->clearance_m(candidate) > 0.3) p.start_m = candidate;
        }
        p.behavior = motion.behavior;
        if (motion.behavior == PersonBehavior::kPatrol) {
          // Back and forth along the facing direction, up to 1.5 m each way, kept off walls.
          auto reach = [&](const Point2& dir) {
            const RayHit hit = world.map->raycast(p.start_m, dir, 1.5 + 0.4);
            return std::clamp((hit.hit ? hit.distance_m : 1.9) - 0.4, 0.0, 1.5);
          };
          Point2 d = axis;
          if (reach(d) + reach(-d) < 1.0) d = Point2{-axis.y_m, axis.x_m};
          const double forward = reach(d), backward = reach(-d);
          if (forward + backward < 1.0) {
            p.behavior = PersonBehavior::kStanding;
          } else {
            p.waypoints = {p.start_m + forward * d, p.start_m - backward * d};
          }
        }
        e.people.push_back(std::move(p));
      }
    }
  }
  out = std::move(e);
  return BuildOutcome::kOk;
}

}  // namespace ahead::sim
