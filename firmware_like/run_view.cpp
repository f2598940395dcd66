#include "firmware_like/run_view.hpp"

#include <yaml-cpp/yaml.h>

#include <zlib.h>
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>

#include <nlohmann/json.hpp>

#include "firmware_like/foxglove_schemas.inc"

namespace ahead::firmware {

namespace {

using nlohmann::json;

// Our own messages, as JSON Schemas (the file declares them; viewers show the fields).
constexpr uint64_t kCameraFramesEveryTicks = 20;  // the cameras' fixed transforms in /tf: 1 Hz at 20 Hz ticks

constexpr std::string_view kRiskSchema = R"json({"title":"ahead.RiskReport","type":"object",
"description":"The PRA's output for one forecast: per candidate path its tactical summary S_k and timed risk events R_k",
"properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}},"required":["sec","nsec"]},
"frame_sequence":{"type":"integer","minimum":0},
"paths":{"type":"array","items":{"type":"object","properties":{
"path_id":{"type":"integer","minimum":0},"direction":{"type":"string"},
"level":{"enum":["none","low","medium","high"]},
"level_probability":{"type":"array","items":{"type":"number"},"minItems":4,"maxItems":4},
"sources":{"type":"array","items":{"enum":["static","movable","dynamic"]}},
"dropped_events":{"type":"integer","minimum":0},
"events":{"type":"array","items":{"type":"object","properties":{
"id":{"type":"integer"},"level":{"enum":["none","low","medium","high"]},"source":{"enum":["static","movable","dynamic"]},
"t_start_s":{"type":"number"},"t_end_s":{"type":"number"},"s_start_m":{"type":"number"},"s_end_m":{"type":"number"},
"peak":{"type":"number"},"description":{"type":"string"}},
"required":["id","level","source","t_start_s","t_end_s","s_start_m","s_end_m","peak","description"]}}},
"required":["path_id","direction","level","level_probability","sources","events"]}}},
"required":["timestamp","frame_sequence","paths"]})json";

constexpr std::string_view kDecisionSchema = R"json({"title":"ahead.Decision","type":"object",
"description":"The plan the hierarchical controller executes: the decision's trigger, the Brain's choice and the selected path's action script",
"properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}},"required":["sec","nsec"]},
"context_id":{"type":"integer","minimum":1},
"reason":{"type":"string","description":"why the decision was requested (start, waypoint_reached, risk_rising, max_age, script_done, no_plan)"},
"brain":{"enum":["none","path","stop"]},"choice":{"type":"integer","minimum":0},"direction":{"type":"string"},
"script":{"type":"array","items":{"type":"object","properties":{"action":{"type":"string"},"value":{"type":"number"}},"required":["action","value"]}}},
"required":["timestamp","context_id","reason","brain","choice","direction","script"]})json";

constexpr std::string_view kCommandSchema = R"json({"title":"ahead.Command","type":"object",
"description":"The velocity command the supervisor sent the base this tick",
"properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}},"required":["sec","nsec"]},
"linear_mps":{"type":"number"},"angular_radps":{"type":"number"},"stop_episode":{"type":"boolean"}},
"required":["timestamp","linear_mps","angular_radps","stop_episode"]})json";

constexpr std::string_view kFailsafeSchema = R"json({"title":"ahead.Failsafe","type":"object",
"description":"The failsafe supervisor's state: published at the start and at every transition",
"properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}},"required":["sec","nsec"]},
"state":{"enum":["NOMINAL","DEGRADED","SAFE_STOP"]},"from":{"type":"string"},"reason":{"type":"string"},
"transitions":{"type":"integer","minimum":0}},
"required":["timestamp","state","from","reason","transitions"]})json";

constexpr std::string_view kStageTimesSchema = R"json({"title":"ahead.StageTimes","type":"object",
"description":"Compute time of each stage that ran this tick before the record stage, in microseconds on CLOCK_MONOTONIC; tick_us: their sum without the simulator's stages (sim, sim_camera)",
"properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}},"required":["sec","nsec"]},
"tick":{"type":"integer","minimum":0},"stages_us":{"type":"object","additionalProperties":{"type":"number","minimum":0}},
"tick_us":{"type":"number","minimum":0}},
"required":["timestamp","tick","stages_us","tick_us"]})json";

constexpr std::string_view kMetricsSchema = R"json({"title":"ahead.SimMetrics","type":"object",
"description":"The episode's end record (simulator metrics and recording counts), once at the end",
"properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}},"required":["sec","nsec"]}},
"required":["timestamp"],"additionalProperties":true})json";

json stamp(int64_t ns) {
  const int64_t t = std::max<int64_t>(ns, 0);
  return {{"sec", t / 1'000'000'000}, {"nsec", t % 1'000'000'000}};
}
json vec3(double x, double y, double z) { return {{"x", x}, {"y", y}, {"z", z}}; }
json yaw_quaternion(double yaw_rad) {
  return {{"x", 0.0}, {"y", 0.0}, {"z", std::sin(0.5 * yaw_rad)}, {"w", std::cos(0.5 * yaw_rad)}};
}
json pose(double x, double y, double z, double yaw_rad = 0.0) {
  return {{"position", vec3(x, y, z)}, {"orientation", yaw_quaternion(yaw_rad)}};
}
json rgba(double r, double g, double b, double a = 1.0) { return {{"r", r}, {"g", g}, {"b", b}, {"a", a}}; }
json finite(double v) { return std::isfinite(v) ? json(v) : json(0.0); }

json entity(int64_t ns, const std::string& id) {
  return {{"timestamp", stamp(ns)},
          {"frame_id", "odom"},
          {"id", id},
          {"lifetime", {{"sec", 0}, {"nsec", 0}}},  // until replaced
          {"frame_locked", false},
          {"metadata", json::array()},
          {"arrows", json::array()},
          {"cubes", json::array()},
          {"spheres", json::array()},
          {"cylinders", json::array()},
          {"lines", json::array()},
          {"triangles", json::array()},
          {"texts", json::array()},
          {"models", json::array()}};
}
// A scene update that replaces everything on its topic.
json scene(int64_t ns, json entities) {
  return {{"deletions", json::array({{{"timestamp", stamp(ns)}, {"type", 1}, {"id", ""}}})},
          {"entities", std::move(entities)}};
}

json person_entity(int64_t ns, const std::string& id, double x, double y, double vx, double vy, double radius_m,
                   double height_m, const json& color, const std::string& label) {
  json e = entity(ns, id);
  e["cylinders"].push_back({{"pose", pose(x, y, 0.5 * height_m)},
                            {"size", vec3(2 * radius_m, 2 * radius_m, height_m)},
                            {"bottom_scale", 1.0},
                            {"top_scale", 1.0},
                            {"color", color}});
  const double speed = std::hypot(vx, vy);
  if (speed > 0.05) {
    e["arrows"].push_back({{"pose", pose(x, y, 0.1, std::atan2(vy, vx))},
                           {"shaft_length", speed},
                           {"shaft_diameter", 0.05},
                           {"head_length", 0.15},
                           {"head_diameter", 0.12},
                           {"color", color}});
  }
  e["texts"].push_back({{"pose", pose(x, y, height_m + 0.2)},
                        {"billboard", true},
                        {"font_size", 14.0},
                        {"scale_invariant", true},
                        {"color", rgba(1, 1, 1)},
                        {"text", label}});
  return e;
}

json level_colour(planning::RiskLevel level) {
  switch (level) {
    case planning::RiskLevel::kNone: return rgba(0.2, 0.8, 0.2);
    case planning::RiskLevel::kLow: return rgba(0.9, 0.9, 0.2);
    case planning::RiskLevel::kMedium: return rgba(1.0, 0.55, 0.0);
    case planning::RiskLevel::kHigh: return rgba(0.9, 0.1, 0.1);
  }
  return rgba(0.5, 0.5, 0.5);
}

std::string base64(const uint8_t* data, size_t size) {
  static constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((size + 2) / 3 * 4);
  for (size_t i = 0; i < size; i += 3) {
    const uint32_t n = static_cast<uint32_t>(data[i]) << 16 |
                       (i + 1 < size ? static_cast<uint32_t>(data[i + 1]) << 8 : 0) | (i + 2 < size ? data[i + 2] : 0u);
    out.push_back(kAlphabet[(n >> 18) & 63]);
    out.push_back(kAlphabet[(n >> 12) & 63]);
    out.push_back(i + 1 < size ? kAlphabet[(n >> 6) & 63] : '=');
    out.push_back(i + 2 < size ? kAlphabet[n & 63] : '=');
  }
  return out;
}

}  // namespace

// Written here rather than by OpenCV's codecs, whose start-up (GDAL among its plugins)
// takes locks in an order ThreadSanitizer reports; this small a need does not warrant them.
void encode_png(const cv::Mat& bgr, std::vector<uint8_t>& raw, std::vector<uint8_t>& png) {
  const auto w = static_cast<uint32_t>(bgr.cols), h = static_cast<uint32_t>(bgr.rows);
  raw.clear();
  raw.reserve(static_cast<size_t>(h) * (1 + 3 * static_cast<size_t>(w)));
  for (uint32_t r = 0; r < h; ++r) {
    raw.push_back(0);  // filter: none
    const uint8_t* row = bgr.ptr<uint8_t>(static_cast<int>(r));
    for (uint32_t c = 0; c < w; ++c) raw.insert(raw.end(), {row[3 * c + 2], row[3 * c + 1], row[3 * c]});
  }
  const auto put32 = [&](uint32_t v) {
    for (int shift = 24; shift >= 0; shift -= 8) png.push_back(static_cast<uint8_t>(v >> shift));
  };
  const auto chunk = [&](const char* type, const uint8_t* data, size_t size) {
    put32(static_cast<uint32_t>(size));
    const size_t start = png.size();
    png.insert(png.end(), type, type + 4);
    png.insert(png.end(), data, data + size);
    put32(static_cast<uint32_t>(crc32(0L, png.data() + start, static_cast<uInt>(size + 4))));
  };
  png.assign({0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'});
  const uint8_t header[13] = {static_cast<uint8_t>(w >> 24),
                              static_cast<uint8_t>(w >> 16),
                              static_cast<uint8_t>(w >> 8),
                              static_cast<uint8_t>(w),
                              static_cast<uint8_t>(h >> 24),
                              static_cast<uint8_t>(h >> 16),
                              static_cast<uint8_t>(h >> 8),
                              static_cast<uint8_t>(h),
                              8,  // bit depth
                              2,  // colour type: RGB
                              0,
                              0,
                              0};
  chunk("IHDR", header, sizeof header);
  uLongf size = compressBound(static_cast<uLong>(raw.size()));
  std::vector<uint8_t> deflated(size);
  if (compress2(deflated.data(), &size, raw.data(), static_cast<uLong>(raw.size()), 1) != Z_OK) {
    throw std::runtime_error("PNG: zlib compress2 failed");
  }
  chunk("IDAT", deflated.data(), size);
  chunk("IEND", nullptr, 0);
}

namespace {

// An occupancy window on the world lattice as a Grid of UINT8 (probability x 255).
template <size_t N>
json occupancy_grid(int64_t ns, perception::GridIndex origin, const float* cells, std::vector<uint8_t>& bytes) {
  bytes.resize(N * N);
  for (size_t i = 0; i < N * N; ++i) {
    const float p = std::isfinite(cells[i]) ? std::clamp(cells[i], 0.0f, 1.0f) : 0.0f;
    bytes[i] = static_cast<uint8_t>(std::lround(p * 255.0f));
  }
  return {{"timestamp", stamp(ns)},
          {"frame_id", "odom"},
          {"pose", pose(origin.ix * kSogmCellM, origin.iy * kSogmCellM, 0.0)},
          {"column_count", N},
          {"cell_size", {{"x", kSogmCellM}, {"y", kSogmCellM}}},
          {"row_stride", N},
          {"cell_stride", 1},
          {"fields", json::array({{{"name", "occupancy"}, {"offset", 0}, {"type", 1}}})},
          {"data", base64(bytes.data(), bytes.size())}};
}

}  // namespace

void RunViewEncoder::declare(mcap::Writer& writer, const hal::CameraSpec& camera) {
  camera_ = camera;
  const auto foxglove = [&](std::string_view name, std::string_view schema) {
    return writer.add_schema(name, "jsonschema", schema);
  };
  const uint16_t transforms = foxglove("foxglove.FrameTransforms", kFoxgloveFrameTransformsSchema);
  const uint16_t odometry = foxglove("foxglove.Odometry", kFoxgloveOdometrySchema);
  const uint16_t compressed = foxglove("foxglove.CompressedImage", kFoxgloveCompressedImageSchema);
  const uint16_t raw = foxglove("foxglove.RawImage", kFoxgloveRawImageSchema);
  const uint16_t scene_update = foxglove("foxglove.SceneUpdate", kFoxgloveSceneUpdateSchema);
  const uint16_t grid = foxglove("foxglove.Grid", kFoxgloveGridSchema);
  const auto channel = [&](uint16_t schema, const std::string& topic) {
    return writer.add_channel(schema, topic, "json");
  };
  tf_ = channel(transforms, "/tf");
  odom_ = channel(odometry, "/odom");
  rgb_.clear();
  depth_.clear();
  for (int v = 0; v < camera.views; ++v) {
    rgb_.push_back(channel(compressed, "/camera/rgb/" + std::to_string(v)));
    depth_.push_back(channel(raw, "/camera/depth/" + std::to_string(v)));
  }
  people_ = channel(scene_update, "/perception/people");
  paths_ = channel(scene_update, "/perception/paths");
  sogm_.clear();
  sogm_.push_back(channel(grid, "/perception/sogm/static/0"));
  for (const char* name : {"movable", "dynamic"}) {
    for (size_t k = 0; k < kSogmSteps; ++k)
      sogm_.push_back(channel(grid, std::string("/perception/sogm/") + name + "/" + std::to_string(k)));
  }
  map_ = channel(grid, "/map/static");
  risk_ = channel(writer.add_schema("ahead.RiskReport", "jsonschema", kRiskSchema), "/planning/risk");
  decision_ = channel(writer.add_schema("ahead.Decision", "jsonschema", kDecisionSchema), "/planning/decision");
  command_ = channel(writer.add_schema("ahead.Command", "jsonschema", kCommandSchema), "/control/command");
  failsafe_ = channel(writer.add_schema("ahead.Failsafe", "jsonschema", kFailsafeSchema), "/safety/failsafe");
  stages_ = channel(writer.add_schema("ahead.StageTimes", "jsonschema", kStageTimesSchema), "/rt/stage_times");
  truth_ = channel(scene_update, "/sim/truth/people");
  metrics_ = channel(writer.add_schema("ahead.SimMetrics", "jsonschema", kMetricsSchema), "/sim/metrics");
}

void RunViewEncoder::write_json(uint16_t channel, int64_t stamp_ns, const std::string& text, mcap::Writer& writer) {
  const auto t = static_cast<uint64_t>(std::max<int64_t>(stamp_ns, 0));
  writer.write_message(channel, t, t, reinterpret_cast<const uint8_t*>(text.data()), text.size());
}

void RunViewEncoder::encode(const ViewTick& v, const ImageSlot* const* images, size_t image_count, const SogmSlot* sogm,
                            const MapSlot* map, mcap::Writer& writer) {
  const int64_t t = v.release_ns;
  last_release_ns_ = t;
  const auto put = [&](uint16_t channel, const json& message) { write_json(channel, t, message.dump(), writer); };
  const hal::Pose2D& p = v.odometry.pose;
  json transforms = json::array({{{"timestamp", stamp(t)},
                                  {"parent_frame_id", "odom"},
                                  {"child_frame_id", "base_link"},
                                  {"translation", vec3(p.x_m, p.y_m, 0.0)},
                                  {"rotation", yaw_quaternion(p.yaw_rad)}}});
  // The cameras' optical frames (z along the view, x right, y down) once a second: fixed
  // on the robot, so a viewer that seeks finds them within a second.
  if (v.tick % kCameraFramesEveryTicks == 0) {
    for (int view = 0; view < camera_.views; ++view) {
      const double half = 0.5 * camera_.view_yaw_rad(view), s = std::sin(half), c = std::cos(half);
      // yaw(view) x optical, the optical rotation being (x, y, z, w) = (-1/2, 1/2, -1/2, 1/2).
      const double ox = -0.5, oy = 0.5, oz = -0.5, ow = 0.5;
      transforms.push_back(
          {{"timestamp", stamp(t)},
           {"parent_frame_id", "base_link"},
           {"child_frame_id", "camera_" + std::to_string(view)},
           {"translation", vec3(0.0, 0.0, camera_.camera_height_m)},
           {"rotation",
            {{"x", c * ox - s * oy}, {"y", c * oy + s * ox}, {"z", c * oz + s * ow}, {"w", c * ow - s * oz}}}});
    }
  }
  put(tf_, {{"transforms", std::move(transforms)}});
  put(odom_, {{"timestamp", stamp(t)},
              {"frame_id", "odom"},
              {"body_frame_id", "base_link"},
              {"pose", pose(p.x_m, p.y_m, 0.0, p.yaw_rad)},
              {"linear_velocity", vec3(finite(v.odometry.linear_mps), 0.0, 0.0)},
              {"angular_velocity", vec3(0.0, 0.0, finite(v.odometry.angular_radps))}});
  put(command_, {{"timestamp", stamp(t)},
                 {"linear_mps", finite(v.command.linear_mps)},
                 {"angular_radps", finite(v.command.angular_radps)},
                 {"stop_episode", v.command.stop_episode}});
  if (v.failsafe_transitions != last_transitions_) {
    last_transitions_ = v.failsafe_transitions;
    const bool any = v.failsafe_transitions > 0;
    put(failsafe_, {{"timestamp", stamp(any ? v.last_transition.t_ns : t)},
                    {"state", failsafe_state_name(static_cast<FailsafeState>(v.failsafe_state))},
                    {"from", any ? failsafe_state_name(v.last_transition.from) : ""},
                    {"reason", any ? failsafe_reason_name(v.last_transition.reason) : "start"},
                    {"transitions", v.failsafe_transitions}});
  }
  json stages = json::object();
  double tick_us = 0.0;
  for (uint32_t i = 0; i < v.stage_count; ++i) {
    if (v.stage_time_ns[i] < 0 || v.stage_names[i] == nullptr) continue;
    const double us = static_cast<double>(v.stage_time_ns[i]) * 1e-3;
    stages[v.stage_names[i]] = us;
    if ((v.simulator_stages & (1u << i)) == 0) tick_us += us;
  }
  put(stages_, {{"timestamp", stamp(t)}, {"tick", v.tick}, {"stages_us", stages}, {"tick_us", tick_us}});

  // Stamp 0: nothing computed yet.
  if (v.has_perception && v.tracks.stamp_ns > 0 && v.tracks.stamp_ns != last_tracks_stamp_ns_) {
    last_tracks_stamp_ns_ = v.tracks.stamp_ns;
    json entities = json::array();
    for (const perception::Track& k : v.tracks.tracks) {
      if (!k.confirmed) continue;
      entities.push_back(person_entity(
          t, "track " + std::to_string(k.id), k.position.x_m, k.position.y_m, k.velocity_mps.x_m, k.velocity_mps.y_m,
          k.radius_m, 1.7, k.moving ? rgba(1.0, 0.3, 0.2, 0.8) : rgba(0.9, 0.6, 0.1, 0.8), std::to_string(k.id)));
    }
    put(people_, scene(t, std::move(entities)));
  }
  if (v.has_perception && v.paths.stamp_ns > 0 && v.paths.stamp_ns != last_paths_stamp_ns_) {
    last_paths_stamp_ns_ = v.paths.stamp_ns;
    json entities = json::array();
    for (const perception::CandidatePath& c : v.paths.paths) {
      planning::RiskLevel level = planning::RiskLevel::kNone;
      bool known = false;
      if (v.has_risk && v.risk.frame_sequence == v.paths.frame_sequence) {
        for (const planning::PathRisk& r : v.risk.paths) {
          if (r.path_id == c.id) {
            level = r.summary.level;
            known = true;
          }
        }
      }
      const json colour = known ? level_colour(level) : rgba(0.6, 0.6, 0.9);
      json e = entity(t, "path " + std::to_string(c.id));
      json points = json::array({vec3(v.paths.origin.x_m, v.paths.origin.y_m, 0.05)});
      for (const perception::Keypoint& k : c.keypoints) {
        points.push_back(vec3(k.position.x_m, k.position.y_m, 0.05));
        e["spheres"].push_back({{"pose", pose(k.position.x_m, k.position.y_m, 0.05)},
                                {"size", vec3(0.12, 0.12, 0.12)},
                                {"color", colour}});
      }
      e["lines"].push_back({{"type", 0},  // LINE_STRIP
                            {"pose", pose(0, 0, 0)},
                            {"thickness", 0.05},
                            {"scale_invariant", false},
                            {"points", std::move(points)},
                            {"color", colour},
                            {"colors", json::array()},
                            {"indices", json::array()}});
      const std::string label = "D" + std::to_string(c.id) + ": " + std::string(c.direction.view()) +
                                (known ? std::string(" [") + planning::risk_level_name(level) + "]" : "");
      e["texts"].push_back({{"pose", pose(c.waypoint.x_m, c.waypoint.y_m, 0.4)},
                            {"billboard", true},
                            {"font_size", 12.0},
                            {"scale_invariant", true},
                            {"color", colour},
                            {"text", label}});
      e["metadata"].push_back({{"key", "direction"}, {"value", std::string(c.direction.view())}});
      entities.push_back(std::move(e));
    }
    put(paths_, scene(t, std::move(entities)));
  }
  if (v.has_risk && v.risk.stamp_ns > 0 && v.risk.stamp_ns != last_risk_stamp_ns_) {
    last_risk_stamp_ns_ = v.risk.stamp_ns;
    json paths = json::array();
    for (const planning::PathRisk& r : v.risk.paths) {
      std::string direction;
      for (const perception::CandidatePath& c : v.paths.paths) {
        if (c.id == r.path_id && v.paths.frame_sequence == v.risk.frame_sequence) direction = c.direction.view();
      }
      json sources = json::array();
      for (size_t s = 0; s < planning::kObstacleSources; ++s) {
        if (r.summary.sources[s])
          sources.push_back(planning::obstacle_source_name(static_cast<planning::ObstacleSource>(s)));
      }
      json events = json::array();
      for (const planning::RiskEvent& e : r.events) {
        events.push_back({{"id", e.id},
                          {"level", planning::risk_level_name(e.level)},
                          {"source", planning::obstacle_source_name(e.source)},
                          {"t_start_s", e.t_start_s},
                          {"t_end_s", e.t_end_s},
                          {"s_start_m", e.s_start_m},
                          {"s_end_m", e.s_end_m},
                          {"peak", finite(e.peak)},
                          {"description", std::string(e.description.view())}});
      }
      json probability = json::array();
      for (float q : r.summary.level_probability) probability.push_back(finite(q));
      paths.push_back({{"path_id", r.path_id},
                       {"direction", direction},
                       {"level", planning::risk_level_name(r.summary.level)},
                       {"level_probability", std::move(probability)},
                       {"sources", std::move(sources)},
                       {"dropped_events", r.dropped_events},
                       {"events", std::move(events)}});
    }
    put(risk_, {{"timestamp", stamp(t)}, {"frame_sequence", v.risk.frame_sequence}, {"paths", std::move(paths)}});
  }
  if (v.has_plan && v.plan_context != 0 && v.plan_context != last_plan_context_) {
    last_plan_context_ = v.plan_context;
    json script = json::array();
    for (const planning::Primitive& q : v.script)
      script.push_back({{"action", planning::action_name(q.action)}, {"value", q.value}});
    // The Brain's answer when it is this plan's (a fallback plan has none).
    const bool answered = v.brain.context_id == v.plan_context;
    const char* brain = !answered                                              ? "none"
                        : v.brain.kind == planning::BrainDecision::Kind::kPath ? "path"
                        : v.brain.kind == planning::BrainDecision::Kind::kStop ? "stop"
                                                                               : "none";
    put(decision_, {{"timestamp", stamp(t)},
                    {"context_id", v.plan_context},
                    {"reason", planning::decision_reason_name(v.plan_reason)},
                    {"brain", brain},
                    {"choice", answered ? v.brain.choice : 0},
                    {"direction", std::string(v.plan_direction.view())},
                    {"script", std::move(script)}});
  }
  if (v.has_truth) {
    json entities = json::array();
    for (uint32_t i = 0; i < v.truth_count; ++i) {
      const TruthPerson& q = v.truth[i];
      entities.push_back(person_entity(t, "person " + std::to_string(q.id), q.position_m.x_m, q.position_m.y_m,
                                       q.velocity_mps.x_m, q.velocity_mps.y_m, q.radius_m, q.height_m,
                                       rgba(0.3, 0.5, 1.0, 0.5), "truth " + std::to_string(q.id)));
    }
    put(truth_, scene(t, std::move(entities)));
  }

  for (size_t i = 0; i < image_count; ++i) {
    const ImageSlot& s = *images[i];
    const std::string frame = "camera_" + std::to_string(s.view);
    std::vector<uint8_t> png;
    encode_png(s.rgb, bytes_, png);
    write_json(rgb_[s.view], s.stamp_ns,
               json{{"timestamp", stamp(s.stamp_ns)},
                    {"frame_id", frame},
                    {"data", base64(png.data(), png.size())},
                    {"format", "png"}}
                   .dump(),
               writer);
    // Depth as 16UC1 millimetres (0: no return), a quarter of the float's size in the file.
    const int w = s.depth_m.cols, h = s.depth_m.rows;
    bytes_.resize(static_cast<size_t>(w * h) * 2);
    for (int r = 0; r < h; ++r) {
      const float* row = s.depth_m.ptr<float>(r);
      for (int c = 0; c < w; ++c) {
        const float d = row[c];
        const uint16_t mm = std::isfinite(d) && d > 0 ? static_cast<uint16_t>(std::min(d * 1000.0f, 65535.0f)) : 0;
        const size_t at = (static_cast<size_t>(r) * static_cast<size_t>(w) + static_cast<size_t>(c)) * 2;
        bytes_[at] = static_cast<uint8_t>(mm & 0xff);
        bytes_[at + 1] = static_cast<uint8_t>(mm >> 8);
      }
    }
    write_json(depth_[s.view], s.stamp_ns,
               json{{"timestamp", stamp(s.stamp_ns)},
                    {"frame_id", frame},
                    {"width", w},
                    {"height", h},
                    {"encoding", "16UC1"},
                    {"step", w * 2},
                    {"data", base64(bytes_.data(), bytes_.size())}}
                   .dump(),
               writer);
  }
  if (sogm != nullptr) {
    const perception::Sogm& g = sogm->sogm;
    write_json(sogm_[0], g.stamp_ns,
               occupancy_grid<perception::Sogm::kN>(g.stamp_ns, g.origin, g.static_occupancy.data(), bytes_).dump(),
               writer);
    for (size_t k = 0; k < kSogmSteps; ++k) {
      // Stamped at the forecast's time; step k describes (k + 1) x 0.5 s later (its topic says which).
      write_json(sogm_[1 + k], g.stamp_ns,
                 occupancy_grid<perception::Sogm::kN>(g.stamp_ns, g.origin, g.movable[k].data(), bytes_).dump(),
                 writer);
      write_json(sogm_[1 + kSogmSteps + k], g.stamp_ns,
                 occupancy_grid<perception::Sogm::kN>(g.stamp_ns, g.origin, g.dynamic[k].data(), bytes_).dump(),
                 writer);
    }
  }
  if (map != nullptr) {
    const perception::StaticGrid& m = map->map;
    write_json(map_, t,
               occupancy_grid<kStaticGridCells>(t, m.occupancy.origin, m.occupancy.cells.data(), bytes_).dump(),
               writer);
  }
}

void RunViewEncoder::encode_metrics(const std::string& end_yaml, mcap::Writer& writer) {
  json metrics = {{"timestamp", stamp(last_release_ns_)}};
  try {
    const YAML::Node root = YAML::Load(end_yaml);
    for (const auto& item : root) {
      const std::string key = item.first.as<std::string>();
      const std::string text = item.second.as<std::string>();
      if (text == "true" || text == "false") {
        metrics[key] = text == "true";
      } else {
        try {
          size_t used = 0;
          const double number = std::stod(text, &used);
          metrics[key] = used == text.size() ? json(number) : json(text);
        } catch (const std::exception&) {
          metrics[key] = text;
        }
      }
    }
  } catch (const YAML::Exception& e) {
    metrics["error"] = std::string("the end record did not parse: ") + e.what();
  }
  write_json(metrics_, last_release_ns_, metrics.dump(), writer);
}

}  // namespace ahead::firmware
