#include "firmware_like/config.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <iterator>
#include <set>
#include <sstream>

#include "hal/camera.hpp"
#include "rt/capacities.hpp"

namespace ahead::firmware {
namespace {

// Compile-time sizes a user may look for in the configuration: named in the dump, and a
// clear error when set.
struct FixedValue {
  const char* name;
  double value;
  const char* unit;
  const char* constant;
};
constexpr FixedValue kFixedValues[] = {
    {"perception.max_paths", kMaxPaths, "", "kMaxPaths"},
    {"perception.keypoints", kKeypoints, "", "kKeypoints"},
    {"perception.tracker.max_tracks", kMaxTracks, "", "kMaxTracks"},
    {"perception.detector.max_detections", kMaxDetections, "", "kMaxDetections"},
    {"perception.sogm.steps", kSogmSteps, "", "kSogmSteps"},
    {"perception.sogm.step_s", kSogmStepS, "s", "kSogmStepS"},
    {"perception.sogm.cells", kSogmCells, "", "kSogmCells"},
    {"perception.sogm.cell_m", kSogmCellM, "m", "kSogmCellM"},
    {"perception.mapping.static_grid_cells", kStaticGridCells, "", "kStaticGridCells"},
    {"planning.pra.max_events_per_path", kMaxEventsPerPath, "", "kMaxEventsPerPath"},
    {"planning.max_script_primitives", kMaxScriptPrimitives, "", "kMaxScriptPrimitives"},
};

std::string shortest(double v) {
  char buffer[64];
  const auto r = std::to_chars(buffer, buffer + sizeof buffer, v);
  return std::string(buffer, r.ptr);
}

size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diagonal = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

std::string range_text(const ParamSpec& s) {
  switch (s.type) {
    case ParamType::kReal:
    case ParamType::kInteger: return "[" + shortest(s.min) + ", " + shortest(s.max) + "]";
    case ParamType::kBool: return "true | false";
    case ParamType::kChoice: {
      std::string out;
      for (const std::string& c : s.choices) out += (out.empty() ? "" : " | ") + c;
      return out;
    }
    case ParamType::kText: break;
  }
  return "text";
}

// Parses and stores one value; false with the reason (without the key).
bool set_value(const ParamSpec& s, const std::string& text, Parameters& p, std::string& why) {
  const char* begin = text.data();
  const char* end = begin + text.size();
  switch (s.type) {
    case ParamType::kReal:
    case ParamType::kInteger: {
      double v = 0;
      if (s.type == ParamType::kInteger) {
        long long i = 0;
        const auto r = std::from_chars(begin, end, i);
        if (r.ec != std::errc() || r.ptr != end) {
          why = "expects an integer, got '" + text + "'";
          return false;
        }
        v = static_cast<double>(i);
      } else {
        const auto r = std::from_chars(begin, end, v);
        if (r.ec != std::errc() || r.ptr != end || !std::isfinite(v)) {
          why = "expects a finite number, got '" + text + "'";
          return false;
        }
      }
      if (v < s.min || v > s.max) {
        if (s.max_is_capacity && v > s.max) {
          why = text + " exceeds the fixed capacity " + shortest(s.max) + " (rt/capacities.hpp; a rebuild changes it)";
        } else {
          why = text + " is out of range " + range_text(s) + (s.unit.empty() ? "" : " " + s.unit);
        }
        return false;
      }
      s.set_number(p, v);
      return true;
    }
    case ParamType::kBool: {
      std::string lower = text;
      std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
      if (lower != "true" && lower != "false") {
        why = "expects true or false, got '" + text + "'";
        return false;
      }
      s.set_bool(p, lower == "true");
      return true;
    }
    case ParamType::kChoice:
      if (std::find(s.choices.begin(), s.choices.end(), text) == s.choices.end()) {
        why = "'" + text + "' is not one of " + range_text(s);
        return false;
      }
      s.set_text(p, text);
      return true;
    case ParamType::kText:
      if (s.validate_text) {
        if (std::string invalid = s.validate_text(text); !invalid.empty()) {
          why = "'" + text + "': " + invalid;
          return false;
        }
      }
      s.set_text(p, text);
      return true;
  }
  return false;
}

// "name: why" for a key that is not in the table.
std::string unknown_key(const std::string& name) {
  for (const FixedValue& f : kFixedValues) {
    if (name == f.name) {
      return name + ": fixed at compile time (" + f.constant + " = " + shortest(f.value) +
             " in rt/capacities.hpp); a rebuild changes it";
    }
  }
  return name + ": unknown key (did you mean " + closest_parameter(name) + "?)";
}

bool apply_value(const std::string& name, const std::string& text, Parameters& p, std::string& why) {
  const ParamSpec* s = find_parameter(name);
  if (!s) {
    why = unknown_key(name);
    return false;
  }
  if (!set_value(*s, text, p, why)) {
    why = name + ": " + why;
    return false;
  }
  return true;
}

struct Leaf {
  std::string name;
  std::string text;
  int line;  // 1-based
};

// Flattens nested maps to dotted names; false with "line: why" for a non-scalar leaf.
bool flatten(const YAML::Node& node, const std::string& prefix, std::vector<Leaf>& out, std::string& why) {
  for (const auto& entry : node) {
    const int line = entry.first.Mark().line + 1;
    if (!entry.first.IsScalar()) {
      why = std::to_string(line) + ": a key must be a plain name";
      return false;
    }
    const std::string name = prefix.empty() ? entry.first.Scalar() : prefix + "." + entry.first.Scalar();
    const YAML::Node& value = entry.second;
    if (value.IsMap()) {
      if (!flatten(value, name, out, why)) return false;
    } else if (value.IsScalar()) {
      out.push_back({name, value.Scalar(), line});
    } else if (value.IsSequence()) {
      why = std::to_string(line) + ": " + name + ": expects a single value, not a list";
      return false;
    } else {
      why = std::to_string(line) + ": " + name + ": has no value";
      return false;
    }
  }
  return true;
}

}  // namespace

std::string closest_parameter(const std::string& name) {
  const ParamSpec* best = nullptr;
  size_t best_distance = 0;
  for (const ParamSpec& s : parameter_table()) {
    const size_t d = edit_distance(name, s.name);
    if (!best || d < best_distance) {
      best = &s;
      best_distance = d;
    }
  }
  return best ? best->name : "";
}

namespace {

bool apply_config_document(const std::string& text, const std::string& source, Parameters& p, std::string& error) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    error = source + ":" + std::to_string(e.mark.line + 1) + ": malformed YAML: " + e.msg;
    return false;
  }
  if (root.IsNull()) return true;  // an empty file sets nothing
  if (!root.IsMap()) {
    error = source + ":" + std::to_string(root.Mark().line + 1) + ": expected a map of keys to values";
    return false;
  }
  std::vector<Leaf> leaves;
  std::string why;
  if (!flatten(root, "", leaves, why)) {
    error = source + ":" + why;
    return false;
  }
  Parameters next = p;
  std::set<std::string> seen;
  for (const Leaf& leaf : leaves) {
    if (!seen.insert(leaf.name).second) {
      error = source + ":" + std::to_string(leaf.line) + ": " + leaf.name + ": set twice";
      return false;
    }
    if (!apply_value(leaf.name, leaf.text, next, why)) {
      error = source + ":" + std::to_string(leaf.line) + ": " + why;
      return false;
    }
  }
  p = std::move(next);
  return true;
}

}  // namespace

bool apply_config_text(const std::string& text, const std::string& source, Parameters& p, std::string& error) {
  if (apply_config_document(text, source, p, error)) return true;
  // One line, whatever the file held: a key or value echoed in the error may carry
  // control characters (found by fuzzing).
  for (char& c : error) {
    if (static_cast<unsigned char>(c) < 0x20) c = '?';
  }
  return false;
}

bool apply_config_file(const std::string& path, Parameters& p, std::string& error) {
  std::string text;
  if (path == "-") {
    text.assign(std::istreambuf_iterator<char>(std::cin), {});
  } else {
    std::ifstream in(path, std::ios::binary);
    if (!in) {
      error = path + ": cannot read the file";
      return false;
    }
    text.assign(std::istreambuf_iterator<char>(in), {});
  }
  return apply_config_text(text, path, p, error);
}

bool apply_setting(const std::string& assignment, Parameters& p, std::string& error) {
  const size_t eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    error = "--set " + assignment + ": expected name=value";
    return false;
  }
  const std::string name = assignment.substr(0, eq);
  // The value is a YAML scalar, so quoting works as in a file.
  YAML::Node value;
  try {
    value = YAML::Load(assignment.substr(eq + 1));
  } catch (const YAML::Exception& e) {
    error = "--set " + assignment + ": malformed value: " + e.msg;
    return false;
  }
  if (!value.IsScalar()) {
    error = "--set " + assignment + ": expects a single value";
    return false;
  }
  Parameters next = p;
  std::string why;
  if (!apply_value(name, value.Scalar(), next, why)) {
    error = "--set " + assignment + ": " + why;
    return false;
  }
  p = std::move(next);
  return true;
}

bool check_consistency(const Parameters& p, std::string& error) {
  struct Order {
    const char* low_name;
    double low;
    const char* high_name;
    double high;
  };
  const sim::CrowdParams& crowd = p.sim.crowd;
  const Order orders[] = {
      {"sim.crowd.speed_min_mps", crowd.speed_min_mps, "sim.crowd.speed_max_mps", crowd.speed_max_mps},
      {"perception.scan.obstacle_min_height_m", p.perception.scan.obstacle_min_height_m,
       "perception.scan.obstacle_max_height_m", p.perception.scan.obstacle_max_height_m},
      {"perception.mapping.band_min_m", p.perception.mapping.band_min_m, "perception.mapping.band_max_m",
       p.perception.mapping.band_max_m},
      {"perception.tracker.moving_off_mps", p.perception.tracker.moving_off_mps, "perception.tracker.moving_on_mps",
       p.perception.tracker.moving_on_mps},
      {"planning.pra.low_at", p.pra.low_at, "planning.pra.medium_at", p.pra.medium_at},
      {"planning.pra.medium_at", p.pra.medium_at, "planning.pra.high_at", p.pra.high_at},
      {"planning.risk_compiler.grow_at", p.risk_compiler.grow_at, "planning.risk_compiler.seed_at",
       p.risk_compiler.seed_at},
      {"planning.pra.learned.grow_at", p.learned_risk_compiler.grow_at, "planning.pra.learned.seed_at",
       p.learned_risk_compiler.seed_at},
      {"camera.min_depth_m", p.sim.camera.min_depth_m, "camera.max_depth_m", p.sim.camera.max_depth_m},
      {"loop.period_s", static_cast<double>(p.sim.period_ns), "sim.camera_period_s",
       static_cast<double>(p.sim.camera_period_ns)},
      {"loop.tick_deadline_ms", static_cast<double>(p.tick_deadline_ns), "loop.period_s",
       static_cast<double>(p.sim.period_ns)},
      {"sim.camera_period_s", static_cast<double>(p.sim.camera_period_ns), "safety.max_scan_age_ms",
       static_cast<double>(p.failsafe.max_scan_age_ns)},
      // An answer that cannot come back young enough would never be executed.
      {"planning.latency.brain_s", static_cast<double>(p.planner_timing.brain_latency_ns),
       "planning.controller.max_answer_age_s", static_cast<double>(p.controller.max_answer_age_ns)},
      {"planning.latency.cerebellum_s", static_cast<double>(p.planner_timing.cerebellum_latency_ns),
       "planning.controller.max_answer_age_s", static_cast<double>(p.controller.max_answer_age_ns)},
      {"planning.llm.request_deadline_ms", static_cast<double>(p.openai.request_deadline_ms) * 1e6,
       "planning.controller.max_answer_age_s", static_cast<double>(p.controller.max_answer_age_ns)},
  };
  for (const Order& o : orders) {
    if (o.low > o.high) {
      error = std::string(o.low_name) + " must not exceed " + o.high_name;
      return false;
    }
  }
  // The emulated base sends motion and odometry every 20 ms: its loop must hit that.
  if (constexpr int32_t kFramePeriodUs = 20'000;
      kFramePeriodUs % p.base_firmware.loop_period_us != 0 || p.base_firmware.loop_period_us % 1000 != 0) {
    error = "emulator.loop_period_us must be whole milliseconds dividing 20000 (the base's 20 ms frame period)";
    return false;
  }
  for (size_t i = 0; i < kTaskCount; ++i) {
    if (p.stage_budget_ns[i] > p.sim.period_ns) {
      error = std::string("loop.budget_ms.") + task_spec(static_cast<Task>(i)).name + " must not exceed loop.period_s";
      return false;
    }
  }
  return true;
}

bool load_parameters(const ConfigSources& sources, Parameters& out, std::string& error) {
  Parameters p;
  for (const std::string& file : sources.files) {
    if (!apply_config_file(file, p, error)) return false;
  }
  for (const ParamOverride& o : sources.overrides) {
    std::string why;
    if (!apply_value(o.name, o.value, p, why)) {
      error = o.flag + " " + o.value + ": " + why;
      return false;
    }
  }
  for (const std::string& setting : sources.settings) {
    if (!apply_setting(setting, p, error)) return false;
  }
  if (!check_consistency(p, error)) return false;
  resolve_shared(p);
  out = std::move(p);
  return true;
}

std::string dump_config(const Parameters& p, bool comments) {
  std::ostringstream out;
  if (comments) {
    out << "# AHead configuration (ahead config --dump): every tunable with its effective value.\n"
           "# Each line: key: value  # unit, allowed range: description. Every key is optional;\n"
           "# give this file to --config, or override one key with --set name=value.\n";
  }
  std::vector<std::string> open;  // the map keys open above the current line
  for (const ParamSpec& s : parameter_table()) {
    std::vector<std::string> parts;
    std::stringstream ss(s.name);
    for (std::string part; std::getline(ss, part, '.');) parts.push_back(part);
    size_t common = 0;
    while (common < open.size() && common + 1 < parts.size() && open[common] == parts[common]) ++common;
    open.resize(common);
    for (size_t i = common; i + 1 < parts.size(); ++i) {
      if (comments && i == 0) out << "\n";
      out << std::string(2 * i, ' ') << parts[i] << ":\n";
      open.push_back(parts[i]);
    }
    std::string value = s.format(p);
    if (s.type == ParamType::kText) {  // double-quoted YAML scalar
      std::string quoted = "\"";
      for (char c : value) quoted += (c == '"' || c == '\\') ? std::string("\\") + c : std::string(1, c);
      value = quoted + "\"";
    }
    out << std::string(2 * (parts.size() - 1), ' ') << parts.back() << ": " << value;
    if (comments) {
      out << "  # ";
      if (!s.unit.empty()) out << s.unit << ", ";
      out << range_text(s) << ": " << s.description;
    }
    out << "\n";
  }
  if (comments) {
    out << "\n# Fixed at compile time (rt/capacities.hpp, hal/camera.hpp); not settable:\n";
    for (const FixedValue& f : kFixedValues) {
      out << "#   " << f.name << " = " << shortest(f.value) << (f.unit[0] ? " " : "") << f.unit << "\n";
    }
    out << "#   camera.views <= " << hal::CameraSpec::kMaxViews
        << ", perception.scan.max_map_points <= " << kMaxMapPoints << "\n";
  }
  return out.str();
}

std::string config_digest(const Parameters& p) {
  uint64_t h = 1469598103934665603ull;  // FNV-1a 64
  for (const ParamSpec& s : parameter_table()) {
    for (char c : s.name + "=" + s.format(p) + "\n") {
      h ^= static_cast<unsigned char>(c);
      h *= 1099511628211ull;
    }
  }
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
  return hex;
}

}  // namespace ahead::firmware
