#include "firmware_like/parameters.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <type_traits>
#include <utility>

#include "rt/capacities.hpp"

namespace ahead::firmware {

void resolve_shared(Parameters& p) {
  const hal::BaseLimits& base = p.sim.base;
  p.sampling.robot_radius_m = base.radius_m;
  p.pra.agent_radius_m = base.radius_m;
  p.controller.reflex.robot_radius_m = base.radius_m;

  p.sim.crowd.radius_m = p.person_radius_m;
  p.perception.detector.person_radius_m = p.person_radius_m;
  p.pra.person_radius_m = p.person_radius_m;
  p.controller.reflex.person_radius_m = p.person_radius_m;
  p.sampling.person_radius_m = p.person_radius_m;

  // The reflex brakes at the base's deceleration; a hold takes effect one tick later.
  p.controller.reflex.brake_mps2 = base.max_linear_accel_mps2;
  p.controller.reflex.reaction_s = static_cast<double>(p.sim.period_ns) / 1e9;
  p.route_follower.max_angular_radps = base.max_angular_radps;
  // The supervisor ramps down at the base's decelerations, and calls the planner stuck
  // once a request is older than any answer it would still execute.
  p.failsafe.decel_mps2 = base.max_linear_accel_mps2;
  p.failsafe.angular_decel_radps2 = base.max_angular_accel_radps2;
  p.failsafe.max_request_age_ns = p.controller.max_answer_age_ns;

  // Scripts are planned (Cerebellum) and paths timed (PRA arrival times) at the speed and
  // turn rate the executor really drives.
  const double cruise_mps = std::min(p.controller.executor.cruise_mps, base.max_linear_mps);
  const double turn_radps = std::min(p.controller.executor.turn_radps, base.max_angular_radps);
  p.cerebellum.cruise_mps = cruise_mps;
  p.cerebellum.turn_radps = turn_radps;
  p.perception.paths.planned_speed_mps = cruise_mps;
  p.perception.paths.planned_turn_radps = turn_radps;

  // The CAN base: the driver and the emulated firmware have the simulated base's limits
  // and watchdog (the firmware in its integer units).
  p.can_base.limits = base;
  p.can_base.command_timeout_ns = p.sim.command_timeout_ns;
  sim::BaseFirmwareParams& fw = p.base_firmware;
  fw.command_timeout_ms = static_cast<int32_t>(p.sim.command_timeout_ns / 1'000'000);
  fw.max_linear_mmps = static_cast<int32_t>(std::lround(base.max_linear_mps * 1e3));
  fw.max_reverse_mmps = static_cast<int32_t>(std::lround(base.max_reverse_mps * 1e3));
  fw.max_angular_mradps = static_cast<int32_t>(std::lround(base.max_angular_radps * 1e3));
  fw.linear_accel_mmps2 = static_cast<int32_t>(std::lround(base.max_linear_accel_mps2 * 1e3));
  fw.angular_accel_mradps2 = static_cast<int32_t>(std::lround(base.max_angular_accel_radps2 * 1e3));
  fw.wheel_track_mm = static_cast<int32_t>(std::lround(p.can_base.wheel_track_m * 1e3));
}

namespace {

template <class T>
using Ref = T& (*)(Parameters&);

// Shortest text that reads back as the same value (0.1 -> "0.1", not 0.1000000000000000055).
template <class T>
std::string shortest(T value) {
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  return std::string(buffer, result.ptr);
}

ParamSpec spec(std::string name, ParamType type, std::string unit, double min, double max, std::string description) {
  ParamSpec s;
  s.name = std::move(name);
  s.type = type;
  s.unit = std::move(unit);
  s.min = min;
  s.max = max;
  s.description = std::move(description);
  return s;
}

template <class T>
ParamSpec real(std::string name, Ref<T> ref, std::string unit, double min, double max, std::string description) {
  static_assert(std::is_floating_point_v<T>);
  ParamSpec s = spec(std::move(name), ParamType::kReal, std::move(unit), min, max, std::move(description));
  s.format = [ref](const Parameters& p) { return shortest(ref(const_cast<Parameters&>(p))); };
  s.set_number = [ref](Parameters& p, double v) { ref(p) = static_cast<T>(v); };
  return s;
}

template <class T>
ParamSpec integer(std::string name, Ref<T> ref, std::string unit, double min, double max, std::string description) {
  static_assert(std::is_integral_v<T>);
  ParamSpec s = spec(std::move(name), ParamType::kInteger, std::move(unit), min, max, std::move(description));
  s.format = [ref](const Parameters& p) { return std::to_string(ref(const_cast<Parameters&>(p))); };
  s.set_number = [ref](Parameters& p, double v) { ref(p) = static_cast<T>(std::llround(v)); };
  return s;
}

// A capacity-bounded count: its maximum is a fixed-size buffer's.
template <class T>
ParamSpec count(std::string name, Ref<T> ref, double min, size_t capacity, std::string description) {
  ParamSpec s = integer(std::move(name), ref, "", min, static_cast<double>(capacity), std::move(description));
  s.max_is_capacity = true;
  return s;
}

// An int64 nanosecond field, written in milliseconds.
ParamSpec milliseconds(std::string name, Ref<int64_t> ref, double min_ms, double max_ms, std::string description) {
  ParamSpec s = spec(std::move(name), ParamType::kReal, "ms", min_ms, max_ms, std::move(description));
  s.format = [ref](const Parameters& p) {
    return shortest(static_cast<double>(ref(const_cast<Parameters&>(p))) / 1e6);
  };
  s.set_number = [ref](Parameters& p, double v) { ref(p) = std::llround(v * 1e6); };
  return s;
}

// A stage's compute budget (task_table.hpp), written in milliseconds.
template <Task task>
ParamSpec stage_budget(const std::string& stage) {
  constexpr Ref<int64_t> ref = [](Parameters& p) -> int64_t& { return p.stage_budget_ns[static_cast<size_t>(task)]; };
  return milliseconds("loop.budget_ms." + stage, ref, 0.01, 200.0,
                      "compute budget of the " + stage + " stage; past it the stage's overrun policy applies");
}

// An int64 nanosecond field, written in seconds.
ParamSpec seconds(std::string name, Ref<int64_t> ref, double min_s, double max_s, std::string description) {
  ParamSpec s = spec(std::move(name), ParamType::kReal, "s", min_s, max_s, std::move(description));
  s.format = [ref](const Parameters& p) {
    return shortest(static_cast<double>(ref(const_cast<Parameters&>(p))) / 1e9);
  };
  s.set_number = [ref](Parameters& p, double v) { ref(p) = std::llround(v * 1e9); };
  return s;
}

ParamSpec flag(std::string name, Ref<bool> ref, std::string description) {
  ParamSpec s = spec(std::move(name), ParamType::kBool, "", 0, 1, std::move(description));
  s.format = [ref](const Parameters& p) -> std::string { return ref(const_cast<Parameters&>(p)) ? "true" : "false"; };
  s.set_bool = [ref](Parameters& p, bool v) { ref(p) = v; };
  return s;
}

// Interface names and peer addresses: letters, digits and . : - _ , (and spaces between
// peers) only: they go into CycloneDDS's XML configuration.
std::string dds_address_error(const std::string& v) {
  for (const char c : v) {
    if (std::isalnum(static_cast<unsigned char>(c)) == 0 && std::strchr(".:-_, ", c) == nullptr)
      return std::string("'") + c + "' is not allowed (letters, digits, '.', ':', '-', '_'; peers separated by ',')";
  }
  return {};
}

ParamSpec text(std::string name, Ref<std::string> ref, std::string description,
               std::function<std::string(const std::string&)> validate = {}) {
  ParamSpec s = spec(std::move(name), ParamType::kText, "", 0, 0, std::move(description));
  s.format = [ref](const Parameters& p) { return ref(const_cast<Parameters&>(p)); };
  s.set_text = [ref](Parameters& p, const std::string& v) { ref(p) = v; };
  s.validate_text = std::move(validate);
  return s;
}

template <class E>
ParamSpec choice(std::string name, Ref<E> ref, std::vector<std::pair<std::string, E>> values, std::string description) {
  ParamSpec s = spec(std::move(name), ParamType::kChoice, "", 0, 0, std::move(description));
  for (const auto& [label, value] : values) s.choices.push_back(label);
  s.format = [ref, values](const Parameters& p) {
    for (const auto& [label, value] : values) {
      if (value == ref(const_cast<Parameters&>(p))) return label;
    }
    return std::string("?");
  };
  s.set_text = [ref, values](Parameters& p, const std::string& v) {
    for (const auto& [label, value] : values) {
      if (label == v) ref(p) = value;
    }
  };
  return s;
}

std::string validate_backend(const std::string& v) {
  if (v == "offline" || v == "openai" || (v.rfind("replay:", 0) == 0 && v.size() > 7)) return "";
  return "expected offline, openai or replay:FILE";
}

// A member path cannot be parenthesised: p.(a.b) is not C++.
// clang-format off
// NOLINTNEXTLINE(bugprone-macro-parentheses)
#define AHEAD_FIELD(path) +[](Parameters& p) -> auto& { return p.path; }
// clang-format on

std::vector<ParamSpec> make_table() {
  constexpr double kBig = 1e6;
  using planning::SchemaPlacement;
  return {
      // The loop and the robot base: shared by every module that needs them.
      seconds("loop.period_s", AHEAD_FIELD(sim.period_ns), 0.01, 0.2,
              "control period (the simulator's lockstep step); perception runs every 2nd tick"),
      stage_budget<Task::kSense>("sense"),
      stage_budget<Task::kScan>("scan"),
      stage_budget<Task::kWaypoints>("waypoints"),
      stage_budget<Task::kTracking>("tracking"),
      stage_budget<Task::kForecast>("forecast"),
      stage_budget<Task::kMapping>("mapping"),
      stage_budget<Task::kPra>("pra"),
      stage_budget<Task::kAgent>("agent"),
      milliseconds("loop.tick_deadline_ms", AHEAD_FIELD(tick_deadline_ns), 1.0, 200.0,
                   "a command ready later than this after the tick's release is late (held one tick, then ramped "
                   "down); at most loop.period_s"),
      real("robot.radius_m", AHEAD_FIELD(sim.base.radius_m), "m", 0.05, 1.0,
           "footprint disc (HA-VLN agent radius); shared by the PRA, the reflex, the baselines and the metrics"),
      real("robot.max_speed_mps", AHEAD_FIELD(sim.base.max_linear_mps), "m/s", 0.05, 3.0,
           "forward speed limit of the base; every planner drives at min(its cruise speed, this)"),
      real("robot.max_reverse_mps", AHEAD_FIELD(sim.base.max_reverse_mps), "m/s", 0.0, 1.0, "reverse speed limit"),
      real("robot.max_angular_radps", AHEAD_FIELD(sim.base.max_angular_radps), "rad/s", 0.1, 6.0, "yaw rate limit"),
      real("robot.max_linear_accel_mps2", AHEAD_FIELD(sim.base.max_linear_accel_mps2), "m/s^2", 0.1, 10.0,
           "linear acceleration and braking limit (the reflex brakes at this)"),
      real("robot.max_angular_accel_radps2", AHEAD_FIELD(sim.base.max_angular_accel_radps2), "rad/s^2", 0.1, 40.0,
           "yaw acceleration limit"),
      milliseconds("robot.command_timeout_ms", AHEAD_FIELD(sim.command_timeout_ns), 10.0, 10000.0,
                   "the base's own watchdog: no valid command this long and it stops by itself (lost-contact "
                   "fault, latched)"),
      real("robot.wheel_track_m", AHEAD_FIELD(can_base.wheel_track_m), "m", 0.05, 2.0,
           "distance between the drive wheels: the CAN base's odometry and the emulated base's plant"),
      real("people.radius_m", AHEAD_FIELD(person_radius_m), "m", 0.1, 0.6,
           "a person's footprint: the simulated people's and the one detector, PRA, reflex and baselines assume"),

      // The CAN base driver (hal/can_base.hpp) and the emulated base (sim_hal/base_firmware.hpp).
      milliseconds("can.status_timeout_ms", AHEAD_FIELD(can_base.status_timeout_ns), 110.0, 10000.0,
                   "no system state frame (0x211, every 100 ms) this long: the base is lost and the loop stops "
                   "(SAFE_STOP)"),
      milliseconds("can.mode_retry_ms", AHEAD_FIELD(can_base.mode_retry_ns), 10.0, 5000.0,
                   "re-send the CAN-control mode frame this often until the base reports CAN control"),
      seconds("can.connect_timeout_s", AHEAD_FIELD(can_connect_timeout_ns), 0.1, 60.0,
              "`ahead robot`: the base must send its first state frame within this, else exit 2 (the whole start stays "
              "within 2 s at the default)"),
      // DDS (`--dds`, docs/dds.md): telemetry and operator commands.
      integer("dds.domain_id", AHEAD_FIELD(dds.domain_id), "", 0, 230, "the DDS domain (ROS_DOMAIN_ID's meaning)"),
      text("dds.interface", AHEAD_FIELD(dds.interface),
           "network interface (name, e.g. lo, or address) DDS uses; empty: CycloneDDS's choice", dds_address_error),
      flag("dds.multicast", AHEAD_FIELD(dds.multicast), "discover over multicast; false: only through dds.peers"),
      text("dds.peers", AHEAD_FIELD(dds.peers),
           "comma-separated addresses for unicast discovery (e.g. 127.0.0.1); empty: none", dds_address_error),
      milliseconds("dds.telemetry_period_ms", AHEAD_FIELD(dds.telemetry_period_ns), 10.0, 10000.0,
                   "telemetry is published this often (rounded up to whole loop periods)"),
      integer("emulator.loop_period_us", AHEAD_FIELD(base_firmware.loop_period_us), "us", 1000, 20000,
              "the emulated base firmware's fixed loop period: whole milliseconds dividing its 20 ms frame period"),
      integer("emulator.battery_dv", AHEAD_FIELD(base_firmware.battery_dv), "0.1 V", 0, 65535,
              "battery voltage the emulated base reports"),

      // MCAP run recordings' viewing channels (`--record-run FILE.mcap`, docs/visualize.md).
      integer("record.view0_every_frames", AHEAD_FIELD(record_view.view0_every_frames), "", 0, 1000,
              "camera view 0's RGB and depth images every this many panoramas (0: none)"),
      integer("record.views_every_frames", AHEAD_FIELD(record_view.views_every_frames), "", 0, 1000,
              "the other camera views' images every this many panoramas (0: none)"),
      integer("record.sogm_every_forecasts", AHEAD_FIELD(record_view.sogm_every_forecasts), "", 0, 1000,
              "the SOGM grids (every channel and step) every this many forecasts (0: none)"),
      seconds("record.map_period_s", AHEAD_FIELD(record_view.map_period_ns), 0.05, 600.0,
              "the static map when it changed, at most this often"),
      seconds("record.chunk_close_s", AHEAD_FIELD(record_view.chunk_close_ns), 0.05, 60.0,
              "an open MCAP chunk is closed (and flushed to the file) after this long at the latest: a crash loses "
              "at most this much of the recording"),
      integer(
          "record.chunk_kib", AHEAD_FIELD(record_view.chunk_kib), "KiB", 16, 65536,
          "MCAP chunk size (uncompressed); chunks also close after record.chunk_close_s, so a crash loses at most the "
          "open chunk"),

      // The failsafe supervisor (firmware_like/failsafe.hpp): NOMINAL -> DEGRADED -> SAFE_STOP.
      milliseconds("safety.max_odometry_age_ms", AHEAD_FIELD(failsafe.max_odometry_age_ns), 1.0, 10000.0,
                   "older odometry (against the tick's release) degrades the loop; the reflex fails closed"),
      milliseconds("safety.max_scan_age_ms", AHEAD_FIELD(failsafe.max_scan_age_ns), 1.0, 10000.0,
                   "no usable scan this long (frozen camera, unusable frames) degrades the loop; at least "
                   "sim.camera_period_s"),
      integer("safety.overruns_to_degraded", AHEAD_FIELD(failsafe.overruns_to_degraded), "", 1, 1000,
              "late agent commands in a row that degrade the loop"),
      seconds("safety.degraded_timeout_s", AHEAD_FIELD(failsafe.degraded_timeout_ns), 0.05, 600.0,
              "a stale input or repeated overruns lasting this long: SAFE_STOP (latched)"),
      seconds("safety.recover_after_s", AHEAD_FIELD(failsafe.recover_after_ns), 0.0, 600.0,
              "DEGRADED returns to NOMINAL after every cause has been clear this long"),

      // The panoramic RGB-D camera (HAL camera spec).
      count("camera.views", AHEAD_FIELD(sim.camera.views), 1, hal::CameraSpec::kMaxViews, "views of the panorama"),
      integer("camera.width_px", AHEAD_FIELD(sim.camera.width_px), "px", 8, 1024, "image width per view"),
      integer("camera.height_px", AHEAD_FIELD(sim.camera.height_px), "px", 8, 1024, "image height per view"),
      real("camera.hfov_rad", AHEAD_FIELD(sim.camera.hfov_rad), "rad", 0.2, 3.0, "horizontal field of view per view"),
      real("camera.view_spacing_rad", AHEAD_FIELD(sim.camera.view_spacing_rad), "rad", 0.1, 3.2,
           "yaw between neighbouring views"),
      real("camera.height_m", AHEAD_FIELD(sim.camera.camera_height_m), "m", 0.2, 2.5,
           "camera height above the floor (the mapping thread uses it too)"),
      real("camera.min_depth_m", AHEAD_FIELD(sim.camera.min_depth_m), "m", 0.0, 2.0, "closer returns read as no data"),
      real("camera.max_depth_m", AHEAD_FIELD(sim.camera.max_depth_m), "m", 1.0, 50.0,
           "farther returns read as no data"),

      // The simulator.
      seconds("sim.camera_period_s", AHEAD_FIELD(sim.camera_period_ns), 0.02, 1.0, "a new panorama this often"),
      real("sim.episode_limit_s", AHEAD_FIELD(sim.episode_limit_s), "s", 1.0, 3600.0,
           "episode time limit (HA-VLN: 500 steps of 0.25 s)"),
      flag("sim.route_hint", AHEAD_FIELD(sim.route_hint), "agents get the route through the mission"),
      real("sim.trail_sample_s", AHEAD_FIELD(sim.trail_sample_s), "s", 0.05, 10.0, "people trails in the trace"),
      real("sim.depth_noise.stddev_per_m", AHEAD_FIELD(sim.depth_noise.stddev_per_m), "", 0.0, 0.2,
           "Gaussian depth noise sigma per metre of depth"),
      real("sim.depth_noise.dropout_prob", AHEAD_FIELD(sim.depth_noise.dropout_prob), "", 0.0, 0.9,
           "probability that a pixel reads no return"),
      real("sim.odometry_drift.yaw_bias_radps", AHEAD_FIELD(sim.odometry_drift.yaw_bias_radps), "rad/s", -0.1, 0.1,
           "odometry heading error per second (gyro bias; 0: odometry is the true pose)"),
      real("sim.odometry_drift.scale_error", AHEAD_FIELD(sim.odometry_drift.scale_error), "", -0.2, 0.2,
           "odometry reads (1 + this) times the distance travelled"),
      real("sim.crowd.height_m", AHEAD_FIELD(sim.crowd.height_m), "m", 0.5, 2.5, "people's height"),
      real("sim.crowd.speed_mean_mps", AHEAD_FIELD(sim.crowd.speed_mean_mps), "m/s", 0.1, 3.0,
           "preferred walking speed ~ N(mean, std), clipped to [min, max]"),
      real("sim.crowd.speed_std_mps", AHEAD_FIELD(sim.crowd.speed_std_mps), "m/s", 0.0, 1.0,
           "spread of the walking speed"),
      real("sim.crowd.speed_min_mps", AHEAD_FIELD(sim.crowd.speed_min_mps), "m/s", 0.0, 3.0, "slowest walking speed"),
      real("sim.crowd.speed_max_mps", AHEAD_FIELD(sim.crowd.speed_max_mps), "m/s", 0.1, 4.0, "fastest walking speed"),
      flag("sim.crowd.see_robot", AHEAD_FIELD(sim.crowd.see_robot), "people avoid the robot (social force)"),
      real("sim.crowd.relaxation_s", AHEAD_FIELD(sim.crowd.relaxation_s), "s", 0.05, 5.0,
           "social force tau: time to reach the desired velocity"),
      real("sim.crowd.person_strength_mps2", AHEAD_FIELD(sim.crowd.person_strength_mps2), "m/s^2", 0.0, 50.0,
           "person-person repulsion strength"),
      real("sim.crowd.person_range_m", AHEAD_FIELD(sim.crowd.person_range_m), "m", 0.01, 5.0,
           "person-person repulsion range"),
      real("sim.crowd.anisotropy", AHEAD_FIELD(sim.crowd.anisotropy), "", 0.0, 1.0,
           "social force lambda: weight of interactions behind a person"),
      real("sim.crowd.wall_strength_mps2", AHEAD_FIELD(sim.crowd.wall_strength_mps2), "m/s^2", 0.0, 100.0,
           "wall repulsion strength"),
      real("sim.crowd.wall_range_m", AHEAD_FIELD(sim.crowd.wall_range_m), "m", 0.01, 5.0, "wall repulsion range"),
      real("sim.crowd.idle_sway_m", AHEAD_FIELD(sim.crowd.idle_sway_m), "m", 0.0, 1.0,
           "amplitude of a standing person's idle motion"),
      real("sim.crowd.waypoint_reached_m", AHEAD_FIELD(sim.crowd.waypoint_reached_m), "m", 0.05, 5.0,
           "a walker's goal counts as reached this close"),
      real("sim.crowd.stuck_timeout_s", AHEAD_FIELD(sim.crowd.stuck_timeout_s), "s", 0.5, 120.0,
           "a walker with no progress this long picks a new goal"),
      real("sim.crowd.background_density_ppm2", AHEAD_FIELD(mp3d.crowd_density_per_m2), "1/m^2", 0.0, 1.0,
           "Matterport3D worlds: background walkers per m^2 of free space (besides the annotated people)"),
      real("sim.mp3d.resolution_m", AHEAD_FIELD(mp3d.resolution_m), "m", 0.01, 0.5, "occupancy raster of the world"),
      real("sim.mp3d.disc_radius_m", AHEAD_FIELD(mp3d.disc_radius_m), "m", 0.2, 5.0, "free disc around each viewpoint"),
      real("sim.mp3d.corridor_width_m", AHEAD_FIELD(mp3d.corridor_width_m), "m", 0.2, 5.0,
           "free corridor along each navigable edge"),
      real("sim.mp3d.layer_gap_m", AHEAD_FIELD(mp3d.layer_gap_m), "m", 0.1, 5.0,
           "floor-height jump that separates two floors"),
      real("sim.mp3d.ceiling_height_m", AHEAD_FIELD(mp3d.ceiling_height_m), "m", 1.8, 10.0,
           "ceiling height of the world"),
      real("sim.metrics.success_distance_m", AHEAD_FIELD(sim.metrics.success_distance_m), "m", 0.1, 20.0,
           "HA-VLN success: stopped within this of the goal"),
      real("sim.metrics.collision_window_s", AHEAD_FIELD(sim.metrics.collision_window_s), "s", 0.05, 5.0,
           "blocked motion within one window counts as one collision step"),
      real("sim.metrics.step_equivalent_s", AHEAD_FIELD(sim.metrics.step_equivalent_s), "s", 0.05, 5.0,
           "one HA-VLN action (0.25 m or 15 deg) per this much time"),
      real("sim.metrics.intimate_zone_m", AHEAD_FIELD(sim.metrics.intimate_zone_m), "m", 0.0, 5.0,
           "intimate zone radius"),
      real("sim.metrics.personal_zone_m", AHEAD_FIELD(sim.metrics.personal_zone_m), "m", 0.0, 10.0,
           "personal zone radius"),
      real("sim.metrics.wait_speed_mps", AHEAD_FIELD(sim.metrics.wait_speed_mps), "m/s", 0.0, 1.0,
           "slower than this (and not turning) counts as waiting"),
      real("sim.metrics.wait_yaw_rate_radps", AHEAD_FIELD(sim.metrics.wait_yaw_rate_radps), "rad/s", 0.0, 2.0,
           "turning slower than this counts as not turning"),

      // Perception.
      seconds("perception.stale_after_s", AHEAD_FIELD(perception.stale_after_ns), 0.0, 10.0,
              "a panorama older than this at the tick is stale"),
      real("perception.scan.obstacle_min_height_m", AHEAD_FIELD(perception.scan.obstacle_min_height_m), "m", 0.0, 1.0,
           "bottom of the obstacle band above the floor"),
      real("perception.scan.obstacle_max_height_m", AHEAD_FIELD(perception.scan.obstacle_max_height_m), "m", 0.2, 3.0,
           "top of the obstacle band"),
      real("perception.scan.structure_height_m", AHEAD_FIELD(perception.scan.structure_height_m), "m", 0.2, 3.0,
           "a vertical surface reaching above this is structure, not a person"),
      real("perception.scan.run_tolerance_m", AHEAD_FIELD(perception.scan.run_tolerance_m), "m", 0.0, 1.0,
           "range jump that ends a vertical surface ..."),
      real("perception.scan.run_tolerance_per_m", AHEAD_FIELD(perception.scan.run_tolerance_per_m), "", 0.0, 0.5,
           "... plus this per metre of range (depth noise)"),
      real("perception.scan.max_range_m", AHEAD_FIELD(perception.scan.max_range_m), "m", 1.0, 50.0,
           "horizontal range considered"),
      real("perception.scan.blind_floor_range_m", AHEAD_FIELD(perception.scan.blind_floor_range_m), "m", 0.1, 20.0,
           "rows that see the floor closer than this ..."),
      real("perception.scan.blind_fraction", AHEAD_FIELD(perception.scan.blind_fraction), "", 0.0, 1.0,
           "... and have this share without a return make the bearing blind"),
      integer("perception.scan.min_points_per_cell", AHEAD_FIELD(perception.scan.min_points_per_cell), "", 1, 1000,
              "fewer returns in a cell are noise"),
      count("perception.scan.max_map_points", AHEAD_FIELD(perception.scan.max_map_points), 1, kMaxMapPoints,
            "structure points per scan handed to the mapping thread"),
      real("perception.waypoints.clearance_m", AHEAD_FIELD(perception.waypoints.clearance_m), "m", 0.0, 2.0,
           "least clearance of the robot's way (radius + 6 cm)"),
      real("perception.waypoints.open_clearance_m", AHEAD_FIELD(perception.waypoints.open_clearance_m), "m", 0.0, 5.0,
           "clearance at which a place counts as fully open"),
      real("perception.waypoints.openness_range_m", AHEAD_FIELD(perception.waypoints.openness_range_m), "m", 0.1, 50.0,
           "free view along a bearing at which it counts as open"),
      real("perception.waypoints.detour_factor", AHEAD_FIELD(perception.waypoints.detour_factor), "", 1.0, 10.0,
           "a waypoint whose geodesic exceeds factor x straight + slack is not reachable"),
      real("perception.waypoints.detour_slack_m", AHEAD_FIELD(perception.waypoints.detour_slack_m), "m", 0.0, 10.0,
           "see detour_factor"),
      real("perception.waypoints.snap_radius_m", AHEAD_FIELD(perception.waypoints.snap_radius_m), "m", 0.0, 2.0,
           "a bin's point moves to the best reachable cell this close"),
      real("perception.waypoints.preferred_distance_m", AHEAD_FIELD(perception.waypoints.preferred_distance_m), "m",
           kHeatMinDistanceM, kHeatMaxDistanceM, "heat peaks at this distance"),
      real("perception.waypoints.min_distance_m", AHEAD_FIELD(perception.waypoints.min_distance_m), "m", 0.0,
           kHeatMaxDistanceM, "nearer bins get no heat"),
      real("perception.waypoints.distance_sigma_m", AHEAD_FIELD(perception.waypoints.distance_sigma_m), "m", 0.05, 10.0,
           "spread of the heat around the preferred distance"),
      real("perception.waypoints.nms_angle_deg", AHEAD_FIELD(perception.waypoints.nms_angle_deg), "deg", 0.0, 180.0,
           "non-maximum suppression half-window in angle"),
      real("perception.waypoints.nms_distance_m", AHEAD_FIELD(perception.waypoints.nms_distance_m), "m", 0.0, 5.0,
           "non-maximum suppression half-window in distance"),
      real("perception.waypoints.min_heat", AHEAD_FIELD(perception.waypoints.min_heat), "", 0.0, 1.0,
           "weaker peaks are not candidates"),
      real("perception.waypoints.forward_bias", AHEAD_FIELD(perception.waypoints.forward_bias), "", 0.0, 1.0,
           "heat loss for a waypoint straight behind"),
      real("perception.detector.surface_bias_m", AHEAD_FIELD(perception.detector.surface_bias_m), "m", 0.0, 1.0,
           "a person's axis lies this far behind the returns' centroid (pi/4 x radius)"),
      real("perception.detector.max_extent_m", AHEAD_FIELD(perception.detector.max_extent_m), "m", 0.2, 10.0,
           "larger components are not people"),
      integer("perception.detector.min_returns", AHEAD_FIELD(perception.detector.min_returns), "", 1, 10000,
              "smaller components are not people"),
      real("perception.detector.static_occupied", AHEAD_FIELD(perception.detector.static_occupied), "", 0.0, 1.0,
           "map cells at or above this occupancy explain the returns (not a person)"),
      real("perception.tracker.gate_m", AHEAD_FIELD(perception.tracker.gate_m), "m", 0.05, 10.0,
           "association distance"),
      real("perception.tracker.measurement_sigma_m", AHEAD_FIELD(perception.tracker.measurement_sigma_m), "m", 0.001,
           2.0, "detection position noise"),
      real("perception.tracker.acceleration_sigma_mps2", AHEAD_FIELD(perception.tracker.acceleration_sigma_mps2),
           "m/s^2", 0.001, 20.0, "process noise (white acceleration)"),
      real("perception.tracker.initial_velocity_sigma_mps", AHEAD_FIELD(perception.tracker.initial_velocity_sigma_mps),
           "m/s", 0.001, 10.0, "velocity uncertainty of a new track"),
      integer("perception.tracker.confirm_hits", AHEAD_FIELD(perception.tracker.confirm_hits), "", 1, 100,
              "detections before a track is confirmed"),
      real("perception.tracker.coast_timeout_s", AHEAD_FIELD(perception.tracker.coast_timeout_s), "s", 0.05, 60.0,
           "drop a track not seen for this long"),
      real("perception.tracker.moving_on_mps", AHEAD_FIELD(perception.tracker.moving_on_mps), "m/s", 0.0, 5.0,
           "a standing track starts moving above this speed"),
      real("perception.tracker.moving_off_mps", AHEAD_FIELD(perception.tracker.moving_off_mps), "m/s", 0.0, 5.0,
           "a moving track stands below this speed"),
      real("perception.sogm.manoeuvre_sigma_mps", AHEAD_FIELD(perception.forecast.manoeuvre_sigma_mps), "m/s", 0.0, 5.0,
           "unmodelled velocity change: the forecast spread grows with t"),
      real("perception.sogm.standing_drift_mps", AHEAD_FIELD(perception.forecast.standing_drift_mps), "m/s", 0.0, 2.0,
           "standing people may shift a little"),
      real("perception.sogm.cutoff_sigmas", AHEAD_FIELD(perception.forecast.cutoff_sigmas), "", 0.5, 10.0,
           "a person's blob window half-width in spreads"),
      real("perception.sogm.max_window_m", AHEAD_FIELD(perception.forecast.max_window_m), "m", 0.1, 10.0,
           "largest blob window half-width"),
      real("perception.sogm.structure_occupancy", AHEAD_FIELD(perception.forecast.structure_occupancy), "", 0.0, 1.0,
           "occupancy of current-frame structure cells until a map exists"),
      real("perception.mapping.resolution_m", AHEAD_FIELD(perception.mapping.resolution_m), "m", 0.02, 1.0,
           "OctoMap voxel size"),
      real("perception.mapping.band_min_m", AHEAD_FIELD(perception.mapping.band_min_m), "m", 0.0, 2.0,
           "bottom of the mapped obstacle band"),
      real("perception.mapping.band_max_m", AHEAD_FIELD(perception.mapping.band_max_m), "m", 0.2, 3.0,
           "top of the mapped obstacle band"),
      integer("perception.mapping.carve_every", AHEAD_FIELD(perception.mapping.carve_every), "", 1, 1024,
              "carve free space along one ray in this many"),
      real("perception.mapping.max_range_m", AHEAD_FIELD(perception.mapping.max_range_m), "m", 0.5, 50.0,
           "longest ray integrated"),
      seconds("perception.mapping.period_s", AHEAD_FIELD(perception.mapping.period_ns), 0.05, 60.0,
              "the mapping thread integrates a scan this often"),
      seconds("perception.mapping.modelled_latency_s", AHEAD_FIELD(perception.mapping.modelled_latency_ns), 0.0, 10.0,
              "lockstep: the map becomes visible this long after its scan"),

      // Path-risk association and the risk schema.
      choice("planning.pra.kind", AHEAD_FIELD(pra_selection.kind),
             std::vector<std::pair<std::string, planning::PraKind>>{{"analytic", planning::PraKind::kAnalytic},
                                                                    {"learned", planning::PraKind::kLearned}},
             "the PRA: analytic (the virtual-cylinder integral) or learned (the paper's network, "
             "planning/LEARNED_PRA.md)"),
      text("planning.pra.weights", AHEAD_FIELD(pra_selection.weights),
           "learned PRA: its weights file (empty: the weights built with the source, "
           "planning/weights/learned_pra.bin)"),
      choice("planning.pra.on_weights_error", AHEAD_FIELD(pra_selection.on_weights_error),
             std::vector<std::pair<std::string, planning::PraWeightsErrorPolicy>>{
                 {"refuse", planning::PraWeightsErrorPolicy::kRefuse},
                 {"analytic", planning::PraWeightsErrorPolicy::kAnalytic}},
             "learned PRA whose weights do not load: refuse to start (exit 2), or run the analytic PRA and "
             "report it"),
      real("planning.pra.margin_m", AHEAD_FIELD(pra.margin_m), "m", 0.0, 2.0,
           "virtual cylinder radius = robot + person radius + this"),
      real("planning.pra.static_radius_m", AHEAD_FIELD(pra.static_radius_m), "m", 0.0, 1.0,
           "a keypoint is in static structure when a structure cell lies this close"),
      real("planning.pra.arrival_sigma_s", AHEAD_FIELD(pra.arrival_sigma_s), "s", 0.0, 10.0,
           "timing uncertainty of the arrival at a keypoint ..."),
      real("planning.pra.arrival_sigma_per_s", AHEAD_FIELD(pra.arrival_sigma_per_s), "", 0.0, 2.0,
           "... growing by this per second of arrival time"),
      real("planning.pra.low_at", AHEAD_FIELD(pra.low_at), "", 0.0, 1.0, "peak aligned risk from which a path is LOW"),
      real("planning.pra.medium_at", AHEAD_FIELD(pra.medium_at), "", 0.0, 1.0, "... MEDIUM"),
      real("planning.pra.high_at", AHEAD_FIELD(pra.high_at), "", 0.0, 1.0, "... HIGH"),
      real("planning.pra.source_at", AHEAD_FIELD(pra.source_at), "", 0.0, 1.0,
           "an obstacle-source flag is set at this peak aligned occupancy"),
      real("planning.pra.learned.seed_at", AHEAD_FIELD(learned_risk_compiler.seed_at), "", 0.0, 1.0,
           "learned PRA: a risk event starts where its U reaches this ..."),
      real("planning.pra.learned.grow_at", AHEAD_FIELD(learned_risk_compiler.grow_at), "", 0.0, 1.0,
           "... and extends while it stays above this"),
      real("planning.pra.learned.relevant_at", AHEAD_FIELD(learned_risk_compiler.relevant_at), "", 0.0, 1.0,
           "learned PRA: an event counts where its arrival-aligned U reaches this"),
      real("planning.risk_compiler.seed_at", AHEAD_FIELD(risk_compiler.seed_at), "", 0.0, 1.0,
           "a risk event starts where per-keypoint risk reaches this ..."),
      real("planning.risk_compiler.grow_at", AHEAD_FIELD(risk_compiler.grow_at), "", 0.0, 1.0,
           "... and extends while it stays above this (hysteresis)"),
      real("planning.risk_compiler.relevant_at", AHEAD_FIELD(risk_compiler.relevant_at), "", 0.0, 1.0,
           "forecast steps at or above this bound an event's time window"),

      // The hierarchical controller (selector, fallback, executor, reflex, path follower).
      seconds("planning.controller.max_decision_age_s", AHEAD_FIELD(controller.max_decision_age_ns), 0.1, 600.0,
              "a new decision is due at least this often"),
      seconds("planning.controller.max_answer_age_s", AHEAD_FIELD(controller.max_answer_age_ns), 0.1, 600.0,
              "a Brain answer or script for a context older than this is never executed; a planner request in "
              "flight longer than this degrades the loop"),
      seconds("planning.controller.min_decision_interval_s", AHEAD_FIELD(controller.min_decision_interval_ns), 0.0,
              60.0, "least time between two published decision contexts"),
      real("planning.controller.subgoal_trigger_m", AHEAD_FIELD(controller.subgoal_trigger_m), "m", 0.0, 10.0,
           "a new decision is due this close to the plan's end"),
      seconds("planning.controller.max_plan_age_s", AHEAD_FIELD(controller.max_plan_age_ns), 0.5, 600.0,
              "a plan older than this (from its context's stamp) is no longer valid"),
      seconds("planning.controller.fallback_stop_after_s", AHEAD_FIELD(controller.fallback_stop_after_ns), 0.5, 600.0,
              "WAIT this long in fallback, then STOP"),
      seconds("planning.controller.hold_patience_s", AHEAD_FIELD(controller.hold_patience_ns), 0.5, 600.0,
              "a plan the safety reflex holds this long without a break is given up as blocked"),
      real("planning.controller.invalidate_radius_m", AHEAD_FIELD(controller.invalidate_radius_m), "m", 0.0, 5.0,
           "a new high-risk event drops the running script only where the rest of it comes this close to the "
           "event's keypoints in its window"),
      real("planning.controller.invalidate_margin_s", AHEAD_FIELD(controller.invalidate_margin_s), "s", 0.0, 10.0,
           "... its window widened by this on both sides"),
      real("planning.controller.switch_angle_rad", AHEAD_FIELD(controller.switch_angle_rad), "rad", 0.0, 3.15,
           "a new choice this different in direction counts as a Brain switch"),
      real("planning.executor.cruise_mps", AHEAD_FIELD(controller.executor.cruise_mps), "m/s", 0.05, 3.0,
           "forward speed of a script's FORWARD, capped by robot.max_speed_mps; the Cerebellum and the paths' "
           "arrival times plan with the same speed"),
      real("planning.executor.turn_radps", AHEAD_FIELD(controller.executor.turn_radps), "rad/s", 0.05, 6.0,
           "turn rate of a script's TURN, capped by robot.max_angular_radps; the Cerebellum and the paths plan "
           "with the same rate"),
      real("planning.executor.heading_gain", AHEAD_FIELD(controller.executor.heading_gain), "1/s", 0.0, 20.0,
           "yaw rate per rad of heading error while driving"),
      real("planning.executor.turn_tolerance_rad", AHEAD_FIELD(controller.executor.turn_tolerance_rad), "rad", 0.001,
           0.5, "a TURN ends this close to its heading"),
      real("planning.executor.timeout_factor", AHEAD_FIELD(controller.executor.timeout_factor), "", 1.0, 100.0,
           "a primitive may take this many times its nominal time"),
      real("planning.executor.min_timeout_s", AHEAD_FIELD(controller.executor.min_timeout_s), "s", 0.1, 60.0,
           "... and at least this long"),
      real("planning.reflex.horizon_s", AHEAD_FIELD(controller.reflex.horizon_s), "s", 0.05, 5.0,
           "the swept path checked ahead of the command"),
      integer("planning.reflex.samples", AHEAD_FIELD(controller.reflex.samples), "", 1, 64,
              "positions checked along the swept path"),
      real("planning.reflex.people_threshold", AHEAD_FIELD(controller.reflex.people_threshold), "", 0.0, 1.0,
           "expected share of a person inside the swept disc that holds the robot"),
      real("planning.reflex.track_margin_m", AHEAD_FIELD(controller.reflex.track_margin_m), "m", 0.0, 2.0,
           "kept between the robot and a tracked person"),
      real("planning.reflex.track_lag_s", AHEAD_FIELD(controller.reflex.track_lag_s), "s", 0.0, 2.0,
           "tracked positions are this old (a camera frame + filtering)"),
      real("planning.reflex.min_speed_mps", AHEAD_FIELD(controller.reflex.min_speed_mps), "m/s", 0.0, 1.0,
           "slower motion (turning in place) never sweeps into anyone"),
      real("planning.reflex.near_margin_m", AHEAD_FIELD(controller.reflex.near_margin_m), "m", 0.0, 1.0,
           "near-contact bumper: margin to the newest scan's returns"),
      real("planning.reflex.near_horizon_s", AHEAD_FIELD(controller.reflex.near_horizon_s), "s", 0.0, 2.0,
           "near-contact bumper: motion checked this far ahead"),
      real("planning.follower.cruise_mps", AHEAD_FIELD(controller.follower.cruise_mps), "m/s", 0.05, 3.0,
           "path follower (no Cerebellum): forward speed"),
      real("planning.follower.lookahead_m", AHEAD_FIELD(controller.follower.lookahead_m), "m", 0.05, 5.0,
           "path follower: carrot distance"),
      real("planning.follower.heading_gain", AHEAD_FIELD(controller.follower.heading_gain), "1/s", 0.0, 20.0,
           "path follower: yaw rate per rad of heading error"),
      real("planning.follower.turn_in_place_rad", AHEAD_FIELD(controller.follower.turn_in_place_rad), "rad", 0.0, 3.15,
           "path follower: rotate without translating above this error"),
      real("planning.follower.reached_m", AHEAD_FIELD(controller.follower.reached_m), "m", 0.01, 5.0,
           "path follower: the path's end counts as reached this close"),
      real("planning.follower.timeout_s", AHEAD_FIELD(controller.follower.timeout_s), "s", 0.5, 600.0,
           "path follower: give a path up after this long"),

      // The offline Brain and Cerebellum (deterministic default backend).
      real("planning.brain.risk_penalty_m.none", AHEAD_FIELD(brain.risk_penalty_m[0]), "m", 0.0, 100.0,
           "offline Brain: route-progress penalty of a NONE-risk path"),
      real("planning.brain.risk_penalty_m.low", AHEAD_FIELD(brain.risk_penalty_m[1]), "m", 0.0, 100.0,
           "... of a LOW-risk path"),
      real("planning.brain.risk_penalty_m.medium", AHEAD_FIELD(brain.risk_penalty_m[2]), "m", 0.0, 100.0,
           "... of a MEDIUM-risk path"),
      real("planning.brain.risk_penalty_m.high", AHEAD_FIELD(brain.risk_penalty_m[3]), "m", 0.0, 100.0,
           "... of a HIGH-risk path"),
      real("planning.brain.hysteresis_bonus_m", AHEAD_FIELD(brain.hysteresis_bonus_m), "m", 0.0, 100.0,
           "offline Brain: bonus for keeping the previous direction"),
      real("planning.brain.hysteresis_angle_rad", AHEAD_FIELD(brain.hysteresis_angle_rad), "rad", 0.0, 3.15,
           "offline Brain: 'the same direction' as the previous choice"),
      real("planning.brain.stop_distance_m", AHEAD_FIELD(brain.stop_distance_m), "m", 0.0, 10.0,
           "offline Brain: STOP this close to the goal (success: within 3 m)"),
      real("planning.brain.progress_step_m", AHEAD_FIELD(brain.progress_step_m), "m", 0.01, 10.0,
           "offline Brain: route progress of at least this ends a stall"),
      real("planning.brain.stall_grace_s", AHEAD_FIELD(brain.stall_grace_s), "s", 0.0, 600.0,
           "offline Brain: a stall shorter than this costs nothing"),
      real("planning.brain.stall_cost_mps", AHEAD_FIELD(brain.stall_cost_mps), "m/s", 0.0, 10.0,
           "offline Brain: then the stalled direction costs this per second of stall (and loses its hysteresis)"),
      real("planning.brain.stall_cost_max_m", AHEAD_FIELD(brain.stall_cost_max_m), "m", 0.0, 100.0,
           "offline Brain: ... up to this"),
      real("planning.brain.blocked_stop_distance_m", AHEAD_FIELD(brain.blocked_stop_distance_m), "m", 0.0, 10.0,
           "offline Brain: STOP this close to the goal once stalled planning.brain.blocked_stop_after_s"),
      real("planning.brain.blocked_stop_after_s", AHEAD_FIELD(brain.blocked_stop_after_s), "s", 0.0, 600.0,
           "offline Brain: ... this long"),
      real("planning.brain.subgoal_reached_m", AHEAD_FIELD(brain.subgoal_reached_m), "m", 0.05, 10.0,
           "Brain (offline and LLM): a route sub-goal counts as passed this close"),
      real("planning.cerebellum.event_margin_s", AHEAD_FIELD(cerebellum.event_margin_s), "s", 0.0, 10.0,
           "offline Cerebellum: enter an event's segment this long after it ends"),
      real("planning.cerebellum.zone_padding_m", AHEAD_FIELD(cerebellum.zone_padding_m), "m", 0.0, 5.0,
           "offline Cerebellum: an event's segment extends this far before and after"),
      real("planning.cerebellum.min_turn_deg", AHEAD_FIELD(cerebellum.min_turn_deg), "deg", 0.0, 90.0,
           "offline Cerebellum: smaller heading changes are not turned"),
      real("planning.cerebellum.leg_tolerance_m", AHEAD_FIELD(cerebellum.leg_tolerance_m), "m", 0.0, 1.0,
           "offline Cerebellum: keypoints this close to a straight leg are passed on it"),
      real("planning.cerebellum.detour_patience_s", AHEAD_FIELD(cerebellum.detour_patience_s), "s", 0.0, 600.0,
           "offline Cerebellum: a wait for an event longer than this is driven around instead (lasting events always)"),
      real("planning.cerebellum.detour_clearance_m", AHEAD_FIELD(cerebellum.detour_clearance_m), "m", 0.1, 5.0,
           "offline Cerebellum: a detour passes people's centres at least this far from the robot's"),
      real("planning.cerebellum.detour_reach_m", AHEAD_FIELD(cerebellum.detour_reach_m), "m", 0.1, 5.0,
           "offline Cerebellum: people this close to an event's keypoints are the ones a detour passes"),

      // Planner backends and their latency model.
      text("planning.backend", AHEAD_FIELD(backend), "planner backend: offline | openai | replay:FILE",
           validate_backend),
      seconds("planning.latency.brain_s", AHEAD_FIELD(planner_timing.brain_latency_ns), 0.0, 30.0,
              "lockstep: a Brain answer becomes visible this long after its request (the paper's gpt-4o)"),
      seconds("planning.latency.cerebellum_s", AHEAD_FIELD(planner_timing.cerebellum_latency_ns), 0.0, 30.0,
              "lockstep: a Cerebellum script becomes visible this long after its request (gpt-3.5-turbo)"),
      integer("planning.llm.brain_history_tokens", AHEAD_FIELD(llm_brain.history_budget_tokens), "tokens", 0, 100000,
              "LLM Brain: budget of the condensed history in the prompt"),
      flag("planning.llm.brain_images", AHEAD_FIELD(llm_brain.images),
           "LLM Brain: each option's view v_k goes with the prompt as an image (off for text-only models)"),
      integer("planning.llm.brain_image_px", AHEAD_FIELD(llm_brain.image_px), "px", 32, 1024,
              "LLM Brain: the views' width and height"),
      text("planning.llm.base_url", AHEAD_FIELD(openai.base_url),
           "openai: base URL of an OpenAI-compatible server (/chat/completions is appended)"),
      text("planning.llm.brain_model", AHEAD_FIELD(openai.brain_model), "openai: model of the Brain"),
      text("planning.llm.cerebellum_model", AHEAD_FIELD(openai.cerebellum_model), "openai: model of the Cerebellum"),
      text("planning.llm.api_key_env", AHEAD_FIELD(openai.api_key_env),
           "openai: environment variable holding the API key (may be unset for local servers)"),
      choice("planning.llm.schema_placement", AHEAD_FIELD(openai.schema_placement),
             std::vector<std::pair<std::string, SchemaPlacement>>{{"response_format", SchemaPlacement::kResponseFormat},
                                                                  {"top_level", SchemaPlacement::kTopLevel},
                                                                  {"guided_json", SchemaPlacement::kGuidedJson},
                                                                  {"json_object", SchemaPlacement::kJsonObject},
                                                                  {"none", SchemaPlacement::kNone}},
             "openai: where the answer's JSON schema goes: response_format (OpenAI), top_level (llama.cpp), "
             "guided_json (vLLM), json_object (Ollama), none"),
      integer("planning.llm.connect_timeout_ms", AHEAD_FIELD(openai.connect_timeout_ms), "ms", 1, 600000,
              "openai: connection timeout"),
      integer("planning.llm.total_timeout_ms", AHEAD_FIELD(openai.total_timeout_ms), "ms", 1, 600000,
              "openai: timeout of one attempt"),
      integer("planning.llm.request_deadline_ms", AHEAD_FIELD(openai.request_deadline_ms), "ms", 1, 600000,
              "openai: one request's deadline across all its attempts and backoff"),
      integer("planning.llm.max_retries", AHEAD_FIELD(openai.max_retries), "", 0, 20,
              "openai: extra attempts after the first (429, 5xx, timeouts, transport)"),
      integer("planning.llm.backoff_initial_ms", AHEAD_FIELD(openai.backoff_initial_ms), "ms", 0, 600000,
              "openai: first retry delay, doubled per retry (Retry-After wins)"),
      integer("planning.llm.backoff_max_ms", AHEAD_FIELD(openai.backoff_max_ms), "ms", 0, 600000,
              "openai: longest retry delay"),

      // The baselines: DWA-style velocity sampling along the route guidance, and the route follower.
      integer("baselines.sampling.linear_samples", AHEAD_FIELD(sampling.linear_samples), "", 2, 64,
              "forward speeds sampled, 0 .. max speed"),
      integer("baselines.sampling.angular_samples", AHEAD_FIELD(sampling.angular_samples), "", 2, 128,
              "yaw rates sampled, -max .. +max"),
      real("baselines.sampling.window_s", AHEAD_FIELD(sampling.window_s), "s", 0.05, 5.0,
           "velocities reachable within this at the accelerations"),
      real("baselines.sampling.horizon_s", AHEAD_FIELD(sampling.horizon_s), "s", 0.1, 10.0,
           "reactive: simulated ahead"),
      real("baselines.sampling.anticipatory_horizon_s", AHEAD_FIELD(sampling.anticipatory_horizon_s), "s", 0.1, 10.0,
           "anticipatory: simulated ahead"),
      real("baselines.sampling.step_s", AHEAD_FIELD(sampling.step_s), "s", 0.01, 1.0, "rollout step"),
      real("baselines.sampling.goal_weight", AHEAD_FIELD(sampling.goal_weight), "1/m", 0.0, kBig,
           "per metre of progress toward the guidance point"),
      real("baselines.sampling.clearance_weight", AHEAD_FIELD(sampling.clearance_weight), "1/m", 0.0, kBig,
           "per metre of clearance (capped at 0.5 m)"),
      real("baselines.sampling.speed_weight", AHEAD_FIELD(sampling.speed_weight), "s/m", 0.0, kBig, "per m/s"),
      real("baselines.sampling.people_weight", AHEAD_FIELD(sampling.people_weight), "", 0.0, kBig,
           "per person-share (anticipatory) or per unit of proximity (reactive)"),
      real("baselines.sampling.inflation_m", AHEAD_FIELD(sampling.inflation_m), "m", 0.0, 3.0,
           "reactive: keep this much more than contact from people"),
      real("baselines.sampling.min_clearance_m", AHEAD_FIELD(sampling.min_clearance_m), "m", 0.0, 1.0,
           "closer to structure is a collision"),
      real("baselines.sampling.forecast_collision_share", AHEAD_FIELD(sampling.forecast_collision_share), "", 0.0, 1.0,
           "anticipatory: a sample entering this expected share of a person ..."),
      real("baselines.sampling.forecast_collision_horizon_s", AHEAD_FIELD(sampling.forecast_collision_horizon_s), "s",
           0.0, 10.0, "... within this time is rejected like a collision"),
      real("baselines.guidance.stop_distance_m", AHEAD_FIELD(guidance.stop_distance_m), "m", 0.0, 10.0,
           "sampling baselines: STOP this close to the goal (as the Brain's STOP)"),
      real("baselines.guidance.lookahead_m", AHEAD_FIELD(guidance.lookahead_m), "m", 0.05, 5.0,
           "sampling baselines: steer to the first guidance keypoint at least this far"),
      real("baselines.route_follower.cruise_mps", AHEAD_FIELD(route_follower.cruise_mps), "m/s", 0.05, 3.0,
           "route follower: forward speed"),
      real("baselines.route_follower.heading_gain", AHEAD_FIELD(route_follower.heading_gain), "1/s", 0.0, 20.0,
           "route follower: yaw rate per rad of heading error"),
      real("baselines.route_follower.turn_in_place_rad", AHEAD_FIELD(route_follower.turn_in_place_rad), "rad", 0.0,
           3.15, "route follower: rotate without translating above this error"),
      real("baselines.route_follower.waypoint_reached_m", AHEAD_FIELD(route_follower.waypoint_reached_m), "m", 0.05,
           10.0, "route follower: advance to the next sub-goal within this"),
      real("baselines.route_follower.stop_distance_m", AHEAD_FIELD(route_follower.stop_distance_m), "m", 0.0, 10.0,
           "route follower: STOP this close to the last sub-goal"),
  };
}

#undef AHEAD_FIELD

}  // namespace

const std::vector<ParamSpec>& parameter_table() {
  static const std::vector<ParamSpec> table = make_table();
  return table;
}

const ParamSpec* find_parameter(const std::string& name) {
  for (const ParamSpec& s : parameter_table()) {
    if (s.name == name) return &s;
  }
  return nullptr;
}

}  // namespace ahead::firmware
