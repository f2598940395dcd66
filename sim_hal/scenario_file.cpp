#include "sim_hal/scenario_file.hpp"

#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <optional>
#include <queue>
#include <set>
#include <sstream>

namespace ahead::sim {

Point2 Door::min_m() const {
  const Point2 half = along_x ? Point2{depth_m / 2, width_m / 2} : Point2{width_m / 2, depth_m / 2};
  return center_m - half;
}
Point2 Door::max_m() const {
  const Point2 half = along_x ? Point2{depth_m / 2, width_m / 2} : Point2{width_m / 2, depth_m / 2};
  return center_m + half;
}

namespace {

constexpr double kMaxCoordinateM = 1e4;
constexpr size_t kMaxLowBoxes = 64;

std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", v);
  return buf;
}
std::string fmt(const Point2& p) { return "(" + fmt(p.x_m) + ", " + fmt(p.y_m) + ")"; }

// Reads one file's YAML: every getter checks type, finiteness and range, and the first
// problem becomes the error "SOURCE:LINE: FIELD: why".
class Reader {
 public:
  Reader(const std::string& source, std::string& error) : source_(source), error_(error) {}

  // The line of `at`, or of the last node read when `at` is not in the file (a missing key).
  bool fail(const YAML::Node& at, const std::string& field, const std::string& why) {
    const int line = at.IsDefined() && at.Mark().line >= 0 ? at.Mark().line : last_line_;
    error_ = source_ + ":" + std::to_string(line + 1) + ": " + (field.empty() ? "(file)" : field) + ": " + why;
    return false;
  }
  void seen(const YAML::Node& node) {
    if (node.IsDefined() && node.Mark().line >= 0) last_line_ = node.Mark().line;
  }

  // A map whose keys are all allowed and none given twice.
  bool map(const YAML::Node& node, const std::string& field, const std::vector<std::string>& allowed) {
    seen(node);
    if (!node.IsMap()) return fail(node, field, "expected a map of keys to values");
    std::set<std::string> seen;
    for (const auto& entry : node) {
      const std::string key = entry.first.IsScalar() ? entry.first.Scalar() : "";
      const std::string where = field.empty() ? key : field + "." + key;
      if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
        std::string list;
        for (const std::string& a : allowed) list += (list.empty() ? "" : ", ") + a;
        return fail(entry.first, where, "unknown key (allowed here: " + list + ")");
      }
      if (!seen.insert(key).second) return fail(entry.first, where, "given twice");
    }
    return true;
  }

  bool number(const YAML::Node& node, const std::string& field, double lo, double hi, double& out) {
    if (!node.IsScalar()) return fail(node, field, "expected a number");
    double v = 0.0;
    try {
      v = node.as<double>();
    } catch (const YAML::Exception&) {
      return fail(node, field, "'" + node.Scalar() + "' is not a number");
    }
    if (!std::isfinite(v)) return fail(node, field, "must be finite");
    if (v < lo || v > hi) return fail(node, field, node.Scalar() + " is outside [" + num(lo) + ", " + num(hi) + "]");
    out = v;
    return true;
  }
  bool optional_number(const YAML::Node& parent, const char* key, const std::string& field, double lo, double hi,
                       double& out) {
    const YAML::Node node = parent[key];
    return !node.IsDefined() || number(node, sub(field, key), lo, hi, out);
  }
  bool integer(const YAML::Node& node, const std::string& field, long long lo, long long hi, long long& out) {
    if (!node.IsScalar()) return fail(node, field, "expected a whole number");
    try {
      out = node.as<long long>();
    } catch (const YAML::Exception&) {
      return fail(node, field, "'" + node.Scalar() + "' is not a whole number");
    }
    if (out < lo || out > hi)
      return fail(node, field, node.Scalar() + " is outside [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    return true;
  }
  bool boolean(const YAML::Node& node, const std::string& field, bool& out) {
    try {
      if (node.IsScalar()) {
        out = node.as<bool>();
        return true;
      }
    } catch (const YAML::Exception&) {
    }
    return fail(node, field, "expected true or false");
  }
  bool text(const YAML::Node& node, const std::string& field, std::string& out) {
    if (!node.IsScalar()) return fail(node, field, "expected text");
    out = node.Scalar();
    return true;
  }
  bool point(const YAML::Node& node, const std::string& field, Point2& out) {
    if (!node.IsSequence() || node.size() != 2) return fail(node, field, "expected a point [x, y] (metres)");
    return number(node[0], field + "[0]", -kMaxCoordinateM, kMaxCoordinateM, out.x_m) &&
           number(node[1], field + "[1]", -kMaxCoordinateM, kMaxCoordinateM, out.y_m);
  }
  bool points(const YAML::Node& node, const std::string& field, size_t min_count, std::vector<Point2>& out) {
    if (!node.IsSequence() || node.size() < min_count)
      return fail(node, field, "expected a list of at least " + std::to_string(min_count) + " points [x, y]");
    out.resize(node.size());
    for (size_t i = 0; i < node.size(); ++i) {
      if (!point(node[i], field + "[" + std::to_string(i) + "]", out[i])) return false;
    }
    return true;
  }
  // [x0, y0, x1, y1] with x0 < x1 and y0 < y1.
  bool rect(const YAML::Node& node, const std::string& field, Point2& lo, Point2& hi) {
    if (!node.IsSequence() || node.size() != 4) return fail(node, field, "expected a rectangle [x0, y0, x1, y1]");
    double v[4];
    for (size_t i = 0; i < 4; ++i) {
      if (!number(node[i], field + "[" + std::to_string(i) + "]", -kMaxCoordinateM, kMaxCoordinateM, v[i]))
        return false;
    }
    if (!(v[2] > v[0] && v[3] > v[1])) return fail(node, field, "needs x0 < x1 and y0 < y1");
    lo = {v[0], v[1]};
    hi = {v[2], v[3]};
    return true;
  }

  static std::string sub(const std::string& field, const std::string& key) {
    return field.empty() ? key : field + "." + key;
  }
  static std::string num(double v) {
    std::ostringstream ss;
    ss << v;
    return ss.str();
  }

 private:
  const std::string& source_;
  std::string& error_;
  int last_line_ = 0;
};

// A person's place at the start and where they are in the file (for the checks).
struct Placed {
  Point2 position_m;
  double radius_m = 0.25;
  bool present_at_start = true;  // false: a scripted entrant waiting for its start time
  YAML::Node node;
  std::string field;
};

struct Loader {
  Reader& r;
  Scenario& out;
  CrowdParams crowd;  // the defaults a person's unset radius and speed take
  std::vector<Placed> placed;
  std::vector<std::tuple<std::vector<Point2>, double, YAML::Node, std::string>> paths;  // waypoints, radius
  std::vector<std::tuple<Region, double, YAML::Node, std::string>> regions;             // regions people need room in
  size_t people = 0;
  int walking_groups = 0;

  // The keys every person takes, then those of its behaviour.
  bool common(const YAML::Node& node, const std::string& field, PersonSpec& spec, const char* default_label) {
    spec.label = default_label;
    if (const YAML::Node n = node["label"]; n.IsDefined() && !r.text(n, field + ".label", spec.label)) return false;
    if (const YAML::Node n = node["radius_m"]; n.IsDefined()) {
      double radius = 0;
      if (!r.number(n, field + ".radius_m", 0.1, 1.0, radius)) return false;
      spec.radius_m = radius;
    }
    if (const YAML::Node n = node["sees_robot"]; n.IsDefined()) {
      bool sees = false;
      if (!r.boolean(n, field + ".sees_robot", sees)) return false;
      spec.see_robot = sees;
    }
    if (const YAML::Node n = node["speed_mps"]; n.IsDefined()) {
      if (!r.number(n, field + ".speed_mps", 0.05, crowd.speed_max_mps, spec.preferred_speed_mps)) return false;
    }
    return true;
  }
  double radius(const PersonSpec& spec) const { return spec.radius_m.value_or(crowd.radius_m); }

  bool add_person(const PersonSpec& spec, bool present, const YAML::Node& node, const std::string& field) {
    out.episode.people.push_back(spec);
    placed.push_back({spec.start_m, radius(spec), present, node, field});
    ++people;
    return true;
  }

  bool scripted(const YAML::Node& node, const std::string& field) {
    if (!r.map(node, field,
               {"behavior", "waypoints", "speed_mps", "start_s", "loop", "label", "radius_m", "sees_robot"}))
      return false;
    PersonSpec p;
    p.behavior = PersonBehavior::kScripted;
    if (!common(node, field, p, "pedestrian")) return false;
    std::vector<Point2> waypoints;
    if (!node["waypoints"].IsDefined()) return r.fail(node, field + ".waypoints", "missing (the first is the start)");
    if (!r.points(node["waypoints"], field + ".waypoints", 2, waypoints)) return false;
    if (!r.optional_number(node, "start_s", field, 0.0, 3600.0, p.start_time_s)) return false;
    if (const YAML::Node n = node["loop"]; n.IsDefined() && !r.boolean(n, field + ".loop", p.loop)) return false;
    p.start_m = waypoints.front();
    p.waypoints.assign(waypoints.begin() + 1, waypoints.end());
    if (p.loop) p.waypoints.push_back(waypoints.front());  // back to the start, then again
    paths.emplace_back(waypoints, radius(p), node["waypoints"], field + ".waypoints");
    return add_person(p, p.start_time_s <= 0.0, node, field);
  }

  bool standing(const YAML::Node& node, const std::string& field) {
    if (!r.map(node, field, {"behavior", "at", "sway_m", "label", "radius_m", "sees_robot"})) return false;
    PersonSpec p;
    p.behavior = PersonBehavior::kStanding;
    if (!common(node, field, p, "standing person")) return false;
    if (!node["at"].IsDefined()) return r.fail(node, field + ".at", "missing");
    if (!r.point(node["at"], field + ".at", p.start_m)) return false;
    if (const YAML::Node n = node["sway_m"]; n.IsDefined()) {
      double sway = 0;
      if (!r.number(n, field + ".sway_m", 0.0, 0.5, sway)) return false;
      p.sway_m = sway;
    }
    return add_person(p, true, node, field);
  }

  bool random_walk(const YAML::Node& node, const std::string& field) {
    if (!r.map(node, field, {"behavior", "region", "count", "speed_mps", "label", "radius_m", "sees_robot"}))
      return false;
    WalkerGroup group;
    if (!common(node, field, group.person, "random walker")) return false;
    Region region;
    if (!node["region"].IsDefined()) return r.fail(node, field + ".region", "missing");
    if (!r.rect(node["region"], field + ".region", region.min_m, region.max_m)) return false;
    long long count = 1;
    if (const YAML::Node n = node["count"]; n.IsDefined()) {
      if (!r.integer(n, field + ".count", 1, static_cast<long long>(kMaxPeople), count)) return false;
    }
    group.count = static_cast<int>(count);
    out.episode.regions.push_back(region);
    group.region = static_cast<int>(out.episode.regions.size()) - 1;
    regions.emplace_back(region, radius(group.person), node["region"], field + ".region");
    out.episode.walker_groups.push_back(group);
    people += static_cast<size_t>(count);
    return true;
  }

  // 2-4 people: explicit places, or `count` on a circle of `spacing_m` between
  // neighbours around `center`; standing (with sway), or walking `waypoints` (the
  // group's centre path) together, each keeping its offset.
  bool group(const YAML::Node& node, const std::string& field) {
    if (!r.map(node, field,
               {"behavior", "members", "center", "count", "spacing_m", "waypoints", "speed_mps", "start_s", "loop",
                "sway_m", "label", "radius_m", "sees_robot"}))
      return false;
    PersonSpec member;
    if (!common(node, field, member, "group member")) return false;
    std::vector<Point2> places;
    Point2 center{};
    if (node["members"].IsDefined()) {
      if (node["center"].IsDefined() || node["count"].IsDefined() || node["spacing_m"].IsDefined())
        return r.fail(node["members"], field + ".members", "give either members or center, count and spacing_m");
      if (!r.points(node["members"], field + ".members", 2, places)) return false;
      if (places.size() > 4) return r.fail(node["members"], field + ".members", "a group has 2 to 4 members");
      for (const Point2& p : places) center += p / static_cast<double>(places.size());
    } else {
      if (!node["center"].IsDefined()) return r.fail(node, field, "needs members, or center and count");
      if (!r.point(node["center"], field + ".center", center)) return false;
      long long count = 3;
      if (const YAML::Node n = node["count"]; n.IsDefined() && !r.integer(n, field + ".count", 2, 4, count))
        return false;
      double spacing_m = 0.7;
      if (!r.optional_number(node, "spacing_m", field, 0.3, 3.0, spacing_m)) return false;
      const double ring_m = spacing_m / (2.0 * std::sin(std::numbers::pi / static_cast<double>(count)));
      for (long long k = 0; k < count; ++k) {
        const double a = 2.0 * std::numbers::pi * static_cast<double>(k) / static_cast<double>(count);
        places.push_back(center + ring_m * Point2{std::cos(a), std::sin(a)});
      }
    }
    std::vector<Point2> route;
    if (node["waypoints"].IsDefined()) {
      if (!r.points(node["waypoints"], field + ".waypoints", 1, route)) return false;
      if (node["sway_m"].IsDefined()) return r.fail(node["sway_m"], field + ".sway_m", "only for a standing group");
    } else {
      for (const char* key : {"start_s", "loop", "speed_mps"}) {
        if (node[key].IsDefined())
          return r.fail(node[key], field + "." + key, "only for a walking group (one with waypoints)");
      }
    }
    double start_s = 0.0, sway = -1.0;
    bool loop = false;
    const int group_id = route.empty() ? -1 : walking_groups++;
    if (!r.optional_number(node, "start_s", field, 0.0, 3600.0, start_s)) return false;
    if (const YAML::Node n = node["loop"]; n.IsDefined() && !r.boolean(n, field + ".loop", loop)) return false;
    if (!r.optional_number(node, "sway_m", field, 0.0, 0.5, sway)) return false;
    for (size_t m = 0; m < places.size(); ++m) {
      PersonSpec p = member;
      p.start_m = places[m];
      const std::string member_field = field + ".members[" + std::to_string(m) + "]";
      if (route.empty()) {
        p.behavior = PersonBehavior::kStanding;
        if (sway >= 0) p.sway_m = sway;
        if (!add_person(p, true, node, member_field)) return false;
        continue;
      }
      p.behavior = PersonBehavior::kScripted;
      p.start_time_s = start_s;
      p.loop = loop;
      p.group = group_id;
      p.group_offset_m = places[m] - center;
      std::vector<Point2> path{p.start_m};
      for (const Point2& w : route) path.push_back(w + (places[m] - center));
      p.waypoints.assign(path.begin() + 1, path.end());
      if (loop) p.waypoints.push_back(p.start_m);
      paths.emplace_back(path, radius(p), node["waypoints"], member_field + " (its share of " + field + ".waypoints)");
      if (!add_person(p, start_s <= 0.0, node, member_field)) return false;
    }
    return true;
  }

  bool flow(const YAML::Node& node, const std::string& field) {
    if (!r.map(node, field,
               {"behavior", "from", "to", "rate_per_min", "max_active", "start_s", "end_s", "jitter", "speed_mps",
                "label", "radius_m", "sees_robot"}))
      return false;
    FlowSpec f;
    if (!common(node, field, f.person, "passer-by")) return false;
    for (const char* key : {"from", "to", "rate_per_min"}) {
      if (!node[key].IsDefined()) return r.fail(node, field + "." + key, "missing");
    }
    if (!r.rect(node["from"], field + ".from", f.from.min_m, f.from.max_m)) return false;
    if (!r.rect(node["to"], field + ".to", f.to.min_m, f.to.max_m)) return false;
    double rate_per_min = 0;
    if (!r.number(node["rate_per_min"], field + ".rate_per_min", 0.1, 600.0, rate_per_min)) return false;
    f.rate_per_s = rate_per_min / 60.0;
    long long max_active = 8;
    if (const YAML::Node n = node["max_active"]; n.IsDefined()) {
      if (!r.integer(n, field + ".max_active", 1, static_cast<long long>(kMaxPeople), max_active)) return false;
    }
    f.max_active = static_cast<int>(max_active);
    if (!r.optional_number(node, "start_s", field, 0.0, 3600.0, f.start_s)) return false;
    if (!r.optional_number(node, "end_s", field, 0.0, 3600.0, f.end_s)) return false;
    if (node["end_s"].IsDefined() && f.end_s < f.start_s)
      return r.fail(node["end_s"], field + ".end_s", "is before start_s");
    if (!r.optional_number(node, "jitter", field, 0.0, 1.0, f.jitter)) return false;
    regions.emplace_back(f.from, radius(f.person), node["from"], field + ".from");
    regions.emplace_back(f.to, radius(f.person), node["to"], field + ".to");
    out.episode.flows.push_back(f);
    people += static_cast<size_t>(max_active);
    return true;
  }

  bool person(const YAML::Node& node, const std::string& field) {
    if (!node.IsMap()) return r.fail(node, field, "expected a map with a behavior");
    std::string behavior;
    if (!node["behavior"].IsDefined())
      return r.fail(node, field + ".behavior", "missing (scripted, standing, random_walk, group or flow)");
    if (!r.text(node["behavior"], field + ".behavior", behavior)) return false;
    if (behavior == "scripted") return scripted(node, field);
    if (behavior == "standing") return standing(node, field);
    if (behavior == "random_walk") return random_walk(node, field);
    if (behavior == "group") return group(node, field);
    if (behavior == "flow") return flow(node, field);
    return r.fail(node["behavior"], field + ".behavior",
                  "unknown behaviour '" + behavior + "' (scripted, standing, random_walk, group, flow)");
  }
};

// The robot fits along the segment: every point of it at least radius_m from walls.
// Returns the first point that does not (or nullopt).
std::optional<Point2> blocked_point(const WorldMap& map, const Point2& a, const Point2& b, double radius_m) {
  const double length = norm(b - a);
  const int samples = std::max(1, static_cast<int>(std::ceil(length / (0.5 * map.resolution_m()))));
  for (int i = 0; i <= samples; ++i) {
    const Point2 p = a + (b - a) * (static_cast<double>(i) / samples);
    if (map.clearance_m(p) < radius_m) return p;
  }
  return std::nullopt;
}

// A shortest way from start to goal for a disc of radius_m (8-connected grid, then
// shortened to the corners where the straight line stops fitting). Empty: none.
std::vector<Point2> plan_route(const WorldMap& map, const Point2& start, const Point2& goal, double radius_m) {
  const int w = map.width_cells(), h = map.height_cells();
  auto cell_of = [&](const Point2& p) {
    const Point2 q = (p - map.origin_m()) / map.resolution_m();
    return std::pair{std::clamp(static_cast<int>(std::floor(q.x_m)), 0, w - 1),
                     std::clamp(static_cast<int>(std::floor(q.y_m)), 0, h - 1)};
  };
  const auto start_cell = cell_of(start), goal_cell = cell_of(goal);
  const int sc = start_cell.first, sr = start_cell.second, gc = goal_cell.first, gr = goal_cell.second;
  if (sc == gc && sr == gr) return {goal};
  // The goal's own cell counts as passable: its centre may be closer to a wall than the goal.
  auto passable = [&](int c, int r) {
    return (c == gc && r == gr) || map.clearance_m(map.cell_center_m(c, r)) >= radius_m;
  };
  const size_t n = static_cast<size_t>(w) * static_cast<size_t>(h);
  std::vector<double> cost(n, std::numeric_limits<double>::infinity());
  std::vector<int> parent(n, -1);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> open;
  const int start_index = sr * w + sc, goal_index = gr * w + gc;
  cost[static_cast<size_t>(start_index)] = 0.0;
  open.push({0.0, start_index});
  while (!open.empty()) {
    const auto [d, index] = open.top();
    open.pop();
    if (d > cost[static_cast<size_t>(index)]) continue;
    if (index == goal_index) break;
    const int c = index % w, r = index / w;
    for (int dr = -1; dr <= 1; ++dr) {
      for (int dc = -1; dc <= 1; ++dc) {
        const int nc = c + dc, nr = r + dr;
        if ((dc == 0 && dr == 0) || nc < 0 || nr < 0 || nc >= w || nr >= h || !passable(nc, nr)) continue;
        const double step = (dc != 0 && dr != 0) ? std::sqrt(2.0) : 1.0;
        const int next = nr * w + nc;
        if (d + step < cost[static_cast<size_t>(next)]) {
          cost[static_cast<size_t>(next)] = d + step;
          parent[static_cast<size_t>(next)] = index;
          open.push({d + step, next});
        }
      }
    }
  }
  if (!std::isfinite(cost[static_cast<size_t>(goal_index)])) return {};
  std::vector<Point2> cells;
  for (int index = goal_index; index != start_index; index = parent[static_cast<size_t>(index)])
    cells.push_back(map.cell_center_m(index % w, index / w));
  std::reverse(cells.begin(), cells.end());
  cells.back() = goal;
  // Shortened: from each corner straight to the last cell seen before the first hidden one.
  std::vector<Point2> corners;
  Point2 from = start;
  for (size_t i = 0; i < cells.size();) {
    size_t farthest = i;
    for (size_t j = i + 1; j < cells.size() && !blocked_point(map, from, cells[j], radius_m); ++j) farthest = j;
    corners.push_back(cells[farthest]);
    from = cells[farthest];
    i = farthest + 1;
  }
  return corners;
}

// Counts a YAML stream's documents. Debian's yaml-cpp 0.7 LoadAll() never returns on some
// malformed input: its parser stops consuming at an unexpected token and yields empty
// documents from there forever (jbeder/yaml-cpp#1319; found by fuzzing). A document that
// starts where the one before it did is that state: the stream is malformed there.
class DocumentCounter final : public YAML::EventHandler {
 public:
  // false when the parser stuck, with the (1-based) line where.
  static bool count(const std::string& text, size_t& documents, int& stuck_line) {
    std::istringstream in(text);
    YAML::Parser parser(in);
    DocumentCounter counter;
    documents = 0;
    int previous_pos = -1;
    while (parser.HandleNextDocument(counter)) {
      // (Every document takes at least a character: more than the text has is stuck too.)
      if (counter.start_pos_ == previous_pos || documents > text.size()) {
        stuck_line = counter.start_line_ + 1;
        return false;
      }
      previous_pos = counter.start_pos_;
      ++documents;
    }
    return true;
  }
  void OnDocumentStart(const YAML::Mark& mark) override {
    start_pos_ = mark.pos;
    start_line_ = std::max(0, mark.line);
  }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark&, YAML::anchor_t) override {}
  void OnAlias(const YAML::Mark&, YAML::anchor_t) override {}
  void OnScalar(const YAML::Mark&, const std::string&, YAML::anchor_t, const std::string&) override {}
  void OnSequenceStart(const YAML::Mark&, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {}
  void OnSequenceEnd() override {}
  void OnMapStart(const YAML::Mark&, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {}
  void OnMapEnd() override {}

 private:
  int start_pos_ = -1;
  int start_line_ = 0;
};

bool load(const std::string& text, const std::string& source, const std::string& id_prefix, Scenario& out,
          std::string& error, const ScenarioCheck& check) {
  out = Scenario{};
  YAML::Node root;
  size_t documents = 0;
  int stuck_line = 0;
  try {
    root = YAML::Load(text);  // the first document
    if (!DocumentCounter::count(text, documents, stuck_line)) {
      error = source + ":" + std::to_string(stuck_line) + ": malformed YAML: the parser cannot go on from here";
      return false;
    }
  } catch (const YAML::ParserException& e) {
    error = source + ":" + std::to_string(e.mark.line + 1) + ": malformed YAML: " + e.msg;
    return false;
  }
  if (documents != 1) {
    error = source + ":1: (file): expected one YAML document, found " + std::to_string(documents);
    return false;
  }
  Reader r(source, error);
  if (!r.map(root, "",
             {"name", "summary", "instruction", "time_limit_s", "seed", "resolution_m", "ceiling_m", "free", "doors",
              "obstacles", "robot", "goal", "route", "route_spacing_m", "people"}))
    return false;
  Episode& e = out.episode;
  out.name = std::filesystem::path(source).stem().string();
  if (const YAML::Node n = root["name"]; n.IsDefined() && !r.text(n, "name", out.name)) return false;
  if (out.name.empty() || out.name.find_first_of(" \t,:/#") != std::string::npos)
    return r.fail(root["name"].IsDefined() ? root["name"] : root, "name",
                  "'" + out.name + "' must be one word without , : / or # (set name: when the file's name is not)");
  if (const YAML::Node n = root["summary"]; n.IsDefined() && !r.text(n, "summary", out.summary)) return false;
  for (const char* key : {"instruction", "free", "robot", "goal"}) {
    if (!root[key].IsDefined()) return r.fail(root, key, "missing");
  }
  if (!r.text(root["instruction"], "instruction", e.instruction)) return false;
  if (e.instruction.empty()) return r.fail(root["instruction"], "instruction", "is empty");
  if (!r.optional_number(root, "time_limit_s", "", 1.0, 3600.0, e.time_limit_s)) return false;
  if (const YAML::Node n = root["seed"]; n.IsDefined()) {
    long long seed = 0;
    if (!r.integer(n, "seed", 0, std::numeric_limits<long long>::max(), seed)) return false;
    e.seed = static_cast<uint64_t>(seed);
  }
  double resolution_m = 0.05, ceiling_m = 2.5, spacing_m = 2.0;
  if (!r.optional_number(root, "resolution_m", "", 0.01, 0.5, resolution_m)) return false;
  if (!r.optional_number(root, "ceiling_m", "", 1.8, 20.0, ceiling_m)) return false;
  if (!r.optional_number(root, "route_spacing_m", "", 0.25, 20.0, spacing_m)) return false;

  // Free space (the union of rectangles and polygons; everything else is wall).
  struct Area {
    Point2 lo, hi;
    std::vector<Point2> polygon;  // empty: the rectangle
  };
  std::vector<Area> free_areas;
  const YAML::Node free = root["free"];
  if (!free.IsSequence() || free.size() == 0)
    return r.fail(free, "free", "expected a list of {rect: [x0, y0, x1, y1]} or {polygon: [[x, y], ...]}");
  for (size_t i = 0; i < free.size(); ++i) {
    const std::string field = "free[" + std::to_string(i) + "]";
    const YAML::Node n = free[i];
    if (!r.map(n, field, {"rect", "polygon"})) return false;
    Area a;
    if (n["rect"].IsDefined() == n["polygon"].IsDefined()) return r.fail(n, field, "give one of rect or polygon");
    if (n["rect"].IsDefined()) {
      if (!r.rect(n["rect"], field + ".rect", a.lo, a.hi)) return false;
    } else {
      if (!r.points(n["polygon"], field + ".polygon", 3, a.polygon)) return false;
      a.lo = a.hi = a.polygon.front();
      for (const Point2& p : a.polygon) {
        a.lo = hal::min_corner(a.lo, p);
        a.hi = hal::max_corner(a.hi, p);
      }
    }
    free_areas.push_back(std::move(a));
  }
  if (const YAML::Node doors = root["doors"]; doors.IsDefined()) {
    if (!doors.IsSequence()) return r.fail(doors, "doors", "expected a list of doors");
    for (size_t i = 0; i < doors.size(); ++i) {
      const std::string field = "doors[" + std::to_string(i) + "]";
      const YAML::Node n = doors[i];
      if (!r.map(n, field, {"center", "width_m", "depth_m", "axis"})) return false;
      Door d;
      if (!n["center"].IsDefined()) return r.fail(n, field + ".center", "missing");
      if (!r.point(n["center"], field + ".center", d.center_m)) return false;
      if (!r.optional_number(n, "width_m", field, 0.3, 10.0, d.width_m)) return false;
      if (!r.optional_number(n, "depth_m", field, 0.02, 2.0, d.depth_m)) return false;
      if (const YAML::Node axis = n["axis"]; axis.IsDefined()) {
        std::string a;
        if (!r.text(axis, field + ".axis", a)) return false;
        if (a != "x" && a != "y") return r.fail(axis, field + ".axis", "expected x or y (the way through it)");
        d.along_x = a == "x";
      }
      out.doors.push_back(d);
    }
  }
  Point2 lo = free_areas.front().lo, hi = free_areas.front().hi;
  for (const Area& a : free_areas) {
    lo = hal::min_corner(lo, a.lo);
    hi = hal::max_corner(hi, a.hi);
  }
  for (const Door& d : out.doors) {
    lo = hal::min_corner(lo, d.min_m());
    hi = hal::max_corner(hi, d.max_m());
  }
  if ((hi.x_m - lo.x_m + 1.0) * (hi.y_m - lo.y_m + 1.0) / (resolution_m * resolution_m) > 1.6e7)
    return r.fail(free, "free",
                  "covers " + fmt(hi.x_m - lo.x_m) + " m x " + fmt(hi.y_m - lo.y_m) +
                      " m: too many cells at resolution_m " + Reader::num(resolution_m));
  auto map = std::make_shared<WorldMap>();
  const Point2 margin{0.5, 0.5};
  map->begin(lo - margin, hi + margin, resolution_m);
  for (const Area& a : free_areas) {
    if (a.polygon.empty()) {
      map->add_free_rect(a.lo, a.hi);
    } else {
      map->add_free_polygon(a.polygon);
    }
  }
  for (const Door& d : out.doors) map->add_free_rect(d.min_m(), d.max_m());
  if (const YAML::Node obstacles = root["obstacles"]; obstacles.IsDefined()) {
    if (!obstacles.IsSequence()) return r.fail(obstacles, "obstacles", "expected a list of obstacles");
    for (size_t i = 0; i < obstacles.size(); ++i) {
      const std::string field = "obstacles[" + std::to_string(i) + "]";
      const YAML::Node n = obstacles[i];
      if (!r.map(n, field, {"box", "height_m", "polygon", "wall", "thickness_m"})) return false;
      const int kinds = n["box"].IsDefined() + n["polygon"].IsDefined() + n["wall"].IsDefined();
      if (kinds != 1) return r.fail(n, field, "give one of box, polygon or wall");
      if (n["height_m"].IsDefined() && !n["box"].IsDefined())
        return r.fail(n["height_m"], field + ".height_m", "only a box has a height (walls are full height)");
      if (n["thickness_m"].IsDefined() && !n["wall"].IsDefined())
        return r.fail(n["thickness_m"], field + ".thickness_m", "only a wall has a thickness");
      if (n["box"].IsDefined()) {
        Point2 a, b;
        double height_m = ceiling_m;
        if (!r.rect(n["box"], field + ".box", a, b)) return false;
        if (!r.optional_number(n, "height_m", field, 0.05, 20.0, height_m)) return false;
        map->add_obstacle_box(a, b, height_m);
      } else if (n["polygon"].IsDefined()) {
        std::vector<Point2> polygon;
        if (!r.points(n["polygon"], field + ".polygon", 3, polygon)) return false;
        map->add_obstacle_polygon(polygon);
      } else {
        std::vector<Point2> ends;
        double thickness_m = 0.1;
        if (!r.points(n["wall"], field + ".wall", 2, ends)) return false;
        if (ends.size() != 2) return r.fail(n["wall"], field + ".wall", "expected its two ends [[x0, y0], [x1, y1]]");
        if (!r.optional_number(n, "thickness_m", field, 0.02, 5.0, thickness_m)) return false;
        const Point2 along = ends[1] - ends[0];
        if (norm(along) < 1e-6) return r.fail(n["wall"], field + ".wall", "its ends are the same point");
        const Point2 side = Point2{-along.y_m, along.x_m} * (0.5 * thickness_m / norm(along));
        const std::vector<Point2> polygon{ends[0] + side, ends[1] + side, ends[1] - side, ends[0] - side};
        map->add_obstacle_polygon(polygon);
      }
    }
  }
  map->finish(0.0, ceiling_m);
  if (map->low_boxes().size() > kMaxLowBoxes)
    return r.fail(root["obstacles"], "obstacles",
                  std::to_string(map->low_boxes().size()) + " boxes lower than the ceiling: at most " +
                      std::to_string(kMaxLowBoxes) + " (the camera's cost grows with them)");
  e.map = map;
  e.id = id_prefix + out.name;
  e.scan = out.name;

  // The robot, the goal and the route.
  const YAML::Node robot = root["robot"];
  if (!r.map(robot, "robot", {"start", "yaw_rad", "yaw_deg"})) return false;
  Point2 start;
  if (!robot["start"].IsDefined()) return r.fail(robot, "robot.start", "missing");
  if (!r.point(robot["start"], "robot.start", start)) return false;
  if (map->clearance_m(start) < check.robot_radius_m)
    return r.fail(robot["start"], "robot.start",
                  fmt(start) + " is inside a wall or an obstacle, or closer to one than the robot's radius (" +
                      fmt(check.robot_radius_m) + " m)");
  Point2 goal;
  if (!r.point(root["goal"], "goal", goal)) return false;
  if (map->clearance_m(goal) < check.robot_radius_m)
    return r.fail(root["goal"], "goal",
                  fmt(goal) + " is outside the free space (or too close to a wall for the robot)");
  std::vector<Point2> corners;
  if (const YAML::Node route = root["route"]; route.IsDefined()) {
    if (!r.points(route, "route", 0, corners)) return false;  // []: straight to the goal
    corners.push_back(goal);
    Point2 from = start;
    for (size_t i = 0; i < corners.size(); ++i) {
      const std::string field = i + 1 < corners.size() ? "route[" + std::to_string(i) + "]" : "goal";
      const YAML::Node at = i + 1 < corners.size() ? route[i] : root["goal"];
      if (const auto p = blocked_point(*map, from, corners[i], check.robot_radius_m)) {
        return r.fail(at, field,
                      "the route is not connected: the robot cannot go straight from " + fmt(from) + " to " +
                          fmt(corners[i]) + " (blocked at " + fmt(*p) + ")");
      }
      from = corners[i];
    }
  } else {
    corners = plan_route(*map, start, goal, check.robot_radius_m);
    if (corners.empty())
      return r.fail(root["goal"], "goal",
                    fmt(goal) + " cannot be reached from the start " + fmt(start) + " by a robot of radius " +
                        fmt(check.robot_radius_m) + " m");
  }
  // Sub-goals at most route_spacing_m apart, like Matterport3D viewpoints (about 2 m).
  Point2 prev = start;
  for (const Point2& corner : corners) {
    const double length = norm(corner - prev);
    const int pieces = std::max(1, static_cast<int>(std::ceil(length / spacing_m - 1e-9)));
    for (int i = 1; i <= pieces; ++i) e.route.push_back(prev + (corner - prev) * (static_cast<double>(i) / pieces));
    e.shortest_path_m += length;
    prev = corner;
  }
  e.goal_m = e.route.back();
  double yaw_rad = std::atan2(e.route.front().y_m - start.y_m, e.route.front().x_m - start.x_m);
  if (robot["yaw_rad"].IsDefined() && robot["yaw_deg"].IsDefined())
    return r.fail(robot["yaw_deg"], "robot.yaw_deg", "give one of yaw_rad or yaw_deg");
  if (!r.optional_number(robot, "yaw_rad", "robot", -2 * std::numbers::pi, 2 * std::numbers::pi, yaw_rad)) return false;
  if (robot["yaw_deg"].IsDefined()) {
    double yaw_deg = 0;
    if (!r.number(robot["yaw_deg"], "robot.yaw_deg", -360.0, 360.0, yaw_deg)) return false;
    yaw_rad = yaw_deg * std::numbers::pi / 180.0;
  }
  e.start = {start.x_m, start.y_m, yaw_rad};

  // People, then the checks that need all of them.
  CrowdParams crowd;
  crowd.radius_m = check.person_radius_m;
  Loader loader{r, out, crowd, {}, {}, {}, 0, 0};
  if (const YAML::Node people = root["people"]; people.IsDefined()) {
    if (!people.IsSequence()) return r.fail(people, "people", "expected a list of people");
    for (size_t i = 0; i < people.size(); ++i) {
      if (!loader.person(people[i], "people[" + std::to_string(i) + "]")) return false;
    }
    if (loader.people > kMaxPeople)
      return r.fail(people, "people",
                    std::to_string(loader.people) +
                        " people (random walkers and flow slots counted) is more than the " +
                        std::to_string(kMaxPeople) + " a world holds");
  }
  for (size_t i = 0; i < loader.placed.size(); ++i) {
    const Placed& p = loader.placed[i];
    const double clearance = map->clearance_m(p.position_m);
    if (clearance < p.radius_m)
      return r.fail(p.node, p.field,
                    "starts at " + fmt(p.position_m) + ", outside the free space for a person of radius " +
                        fmt(p.radius_m) + " m (clearance " + fmt(clearance) + " m)");
    if (norm(p.position_m - start) < p.radius_m + check.robot_radius_m)
      return r.fail(p.node, p.field, "starts on the robot's start " + fmt(start));
    if (!p.present_at_start) continue;  // entrants waiting for their time may queue
    for (size_t j = 0; j < i; ++j) {
      const Placed& q = loader.placed[j];
      const double gap_m = norm(p.position_m - q.position_m);
      if (q.present_at_start && gap_m < p.radius_m + q.radius_m)
        return r.fail(p.node, p.field,
                      "overlaps " + q.field + " at the start (" + fmt(gap_m) + " m apart, radii " + fmt(p.radius_m) +
                          " + " + fmt(q.radius_m) + " m)");
    }
  }
  for (const auto& [path, radius_m, node, field] : loader.paths) {
    for (size_t k = 1; k < path.size(); ++k) {
      if (map->clearance_m(path[k]) < radius_m)
        return r.fail(
            node, field,
            "waypoint " + fmt(path[k]) + " is outside the free space for a person of radius " + fmt(radius_m) + " m");
    }
  }
  // People pick random points of a region (64 tries, then its centre): most of it must be free.
  for (const auto& [region, radius_m, node, field] : loader.regions) {
    const Point2 lo_m = hal::max_corner(region.min_m, lo), hi_m = hal::min_corner(region.max_m, hi);
    size_t cells = 0, room = 0;
    for (double y = lo_m.y_m; y <= hi_m.y_m; y += resolution_m) {
      for (double x = lo_m.x_m; x <= hi_m.x_m; x += resolution_m) {
        ++cells;
        room += map->clearance_m(Point2{x, y}) > radius_m + 0.05;
      }
    }
    if (cells == 0) return r.fail(node, field, "lies outside the free space");
    if (room * 4 < cells)
      return r.fail(node, field,
                    "is mostly wall: " + std::to_string(room * 100 / cells) +
                        " % of it has room for a person of radius " + fmt(radius_m) + " m (at least 25 % needed)");
    if (map->clearance_m(0.5 * (region.min_m + region.max_m)) <= radius_m)
      return r.fail(node, field, "its centre (where people go when no random point is free) is in a wall");
  }
  return true;
}

}  // namespace

bool load_scenario_text(const std::string& text, const std::string& source, const std::string& id_prefix, Scenario& out,
                        std::string& error, const ScenarioCheck& check) {
  try {
    if (load(text, source, id_prefix, out, error, check)) return true;
  } catch (const YAML::Exception& e) {  // a shape the checks above did not foresee
    error = source + ":" + std::to_string(std::max(0, e.mark.line) + 1) + ": (file): unreadable: " + e.msg;
  }
  out = Scenario{};  // nothing half-loaded
  // One line, whatever the file held: a key or value echoed in the error may carry
  // control characters (found by fuzzing).
  for (char& c : error) {
    if (static_cast<unsigned char>(c) < 0x20) c = '?';
  }
  return false;
}

bool load_scenario_file(const std::string& path, Scenario& out, std::string& error, const ScenarioCheck& check) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    error = path + ": cannot read the scenario file";
    return false;
  }
  std::stringstream text;
  text << in.rdbuf();
  return load_scenario_text(text.str(), path, "scenario:", out, error, check);
}

bool list_scenario_files(const std::string& path, std::vector<std::string>& files, std::string& error) {
  namespace fs = std::filesystem;
  files.clear();
  std::error_code ec;
  if (fs::is_regular_file(path, ec)) {
    files.push_back(path);
    return true;
  }
  if (!fs::is_directory(path, ec)) {
    error = path + ": no such scenario file or folder";
    return false;
  }
  for (fs::directory_iterator it(path, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string ext = it->path().extension().string();
    std::error_code type_ec;
    if (it->is_regular_file(type_ec) && (ext == ".yaml" || ext == ".yml")) files.push_back(it->path().string());
  }
  if (ec) {
    error = path + ": cannot list the folder: " + ec.message();
    return false;
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) {
    error = path + ": no *.yaml scenario files in this folder";
    return false;
  }
  return true;
}

}  // namespace ahead::sim
