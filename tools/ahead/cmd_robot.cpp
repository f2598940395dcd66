// `ahead robot`: the whole controller in real time against a robot base over CAN (real,
// or `ahead base-emulator`). Until a real camera backend exists the simulated world
// provides the panorama and the people, and its robot follows the base's odometry
// (hardware in the loop). `ahead base-emulator`: the emulated base firmware's process.
#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include <spdlog/spdlog.h>

#include "firmware_like/sim_episode.hpp"
#include "hal/agilex_protocol.hpp"
#include "hal/can_base.hpp"
#include "hal/can_open.hpp"
#include "hal/candump_log.hpp"
#include "rt/time.hpp"
#include "sim_hal/base_emulator.hpp"
#include "sim_hal/lossy_can_bus.hpp"
#include "tools/ahead/bench_common.hpp"
#include "tools/ahead/commands.hpp"
#include "tools/ahead/config_options.hpp"
#include "tools/ahead/dds_options.hpp"
#include "tools/ahead/episode_report.hpp"
#include "tools/ahead/episode_source.hpp"
#include "tools/ahead/output.hpp"

namespace ahead::cli {
namespace {

namespace agilex = hal::agilex;

constexpr const char* kCanForms = "socketcan:IFNAME or udp:LOCAL_PORT:HOST:PORT";

// Only standard data frames with the ids this side reads (SocketCAN's CAN_RAW_FILTER form).
constexpr uint32_t kStandardDataMask =
    hal::CanFrame::kStandardMask | hal::CanFrame::kExtendedFlag | hal::CanFrame::kRemoteFlag;
constexpr hal::CanFilter kHostFilters[] = {{agilex::kSystemStateId, kStandardDataMask},
                                           {agilex::kMotionStateId, kStandardDataMask},
                                           {agilex::kOdometryId, kStandardDataMask}};
constexpr hal::CanFilter kBaseFilters[] = {{agilex::kControlModeId, kStandardDataMask},
                                           {agilex::kMotionCommandId, kStandardDataMask},
                                           {agilex::kClearFaultsId, kStandardDataMask}};

nlohmann::json bus_json(const hal::CanBus& bus) {
  const hal::CanBusStats& s = bus.stats();
  return {{"name", bus.name()},
          {"tx_frames", s.tx_frames},
          {"rx_frames", s.rx_frames},
          {"tx_dropped", s.tx_dropped},
          {"tx_enobufs", s.tx_enobufs},
          {"tx_errors", s.tx_errors},
          {"rx_errors", s.rx_errors},
          {"rx_filtered", s.rx_filtered},
          {"rx_overflows", s.rx_overflows},
          {"error_frames", s.error_frames},
          {"bus_off_events", s.bus_off_events},
          {"bus_off", bus.bus_off()}};
}

nlohmann::json seconds_or_null(int64_t t_ns) {
  return t_ns < 0 ? nlohmann::json(nullptr) : nlohmann::json(rt::ns_to_s(t_ns));
}

std::string hex16(uint16_t value) {
  char text[8];
  std::snprintf(text, sizeof text, "%04x", static_cast<unsigned>(value));
  return text;
}

// --clear-faults: the clear frame, then the base's next state frames must say normal.
bool clear_base_faults(hal::CanBase& base, std::string& error) {
  if (rt::Status s = base.clear_faults(); !s) {
    error = std::string("cannot send the clear frame: ") + s.message();
    return false;
  }
  rt::MonotonicClock clock;
  const int64_t until = rt::monotonic_now_ns() + 500'000'000;  // five state frames
  hal::BaseStatus status;
  while (rt::monotonic_now_ns() < until) {
    clock.sleep_until_ns(rt::monotonic_now_ns() + 10'000'000);
    (void)base.read_status(status);  // cannot fail
    if (base.last_state().fault_bits == 0 && base.last_state().state == agilex::VehicleState::kNormal) return true;
  }
  error = "the base still reports faults 0x" + hex16(base.last_state().fault_bits) + " after the clear frame (e-stop?)";
  return false;
}

// ---- ahead robot ----

struct RobotCliOptions {
  std::string can;
  OneEpisodeOptions episode;
  std::string can_log;
  std::string json_path;
  std::string record_run;
  double safe_stop_exit_s = 1.0;
  bool clear_faults = false;
  int priority = 80;
  ConfigCliOptions config;
  DdsCliOptions dds;
};

int robot_fail(const std::string& message) {
  std::fprintf(stderr, "ahead robot: %s\n", message.c_str());
  return kExitBadInput;
}

int run_robot_command(const RobotCliOptions& o) {
  std::string error;
  firmware::EpisodeOptions options;
  if (!load_cli_parameters(o.config, {}, options.params, error)) return robot_fail(error);
  firmware::resolve_shared(options.params);
  if (const std::string why = dds_options_error(o.dds); !why.empty()) return robot_fail(why);
  apply_dds_options(o.dds, options.params);
  const firmware::Parameters& params = options.params;
  for (const std::string& path : {o.can_log, o.json_path, o.record_run}) {
    if (const std::string why = output_folder_error(path); !why.empty()) return robot_fail(why);
  }
  if (const std::string why = zero_shot_error(params, {o.episode.agent}); !why.empty()) return robot_fail(why);
  sim::Episode episode;
  if (!load_one_episode(o.episode, params, episode, error)) return robot_fail(error);

  std::unique_ptr<hal::CanBus> bus = hal::open_can_bus(o.can, kHostFilters, error);
  if (!bus) return robot_fail("--can " + o.can + ": " + error);
  std::unique_ptr<hal::CanLogRecorder> recorder;
  hal::CanBus* loop_bus = bus.get();
  if (!o.can_log.empty()) {
    recorder = std::make_unique<hal::CanLogRecorder>(*bus);
    std::string why;
    const std::string ifname = o.can.rfind("socketcan:", 0) == 0 ? o.can.substr(10) : "can0";
    if (rt::Status s = recorder->start(o.can_log, ifname.c_str(), &why); !s) return robot_fail("--can-log: " + why);
    loop_bus = recorder.get();
  }
  hal::CanBase base(*loop_bus, params.can_base);
  // A base that never answers: a clear error within the connect timeout, and the bus
  // is told standby and zero on the way out (the driver never enabled it).
  if (!base.wait_for_base(params.can_connect_timeout_ns, error)) {
    (void)base.disable();
    return robot_fail(error);
  }
  const agilex::SystemStateFrame& state = base.last_state();
  std::printf("base on %s: state %u, mode %u, battery %.1f V, faults 0x%04x\n", loop_bus->name(),
              static_cast<unsigned>(state.state), static_cast<unsigned>(state.mode), state.battery_dv * 0.1,
              static_cast<unsigned>(state.fault_bits));
  if (state.fault_bits != 0 || state.state != agilex::VehicleState::kNormal) {
    if (!o.clear_faults) {
      (void)base.disable();
      return robot_fail("the base reports a fault or e-stop (faults 0x" + hex16(state.fault_bits) +
                        "): release its e-stop, then --clear-faults");
    }
    if (!clear_base_faults(base, error)) {
      (void)base.disable();
      return robot_fail(error);
    }
    std::printf("faults cleared\n");
  }

  rt::RtSetupRequest rt_request;
  rt_request.fifo_priority = o.priority;
  options.agent = o.episode.agent;
  options.seed = o.episode.seed;
  options.record_path = o.config.record_path;
  options.record_run_path = o.record_run;
  options.paced_real_time = true;
  options.base = &base;
  options.rt_setup = &rt_request;
  options.end_after_safe_stop_ns = o.safe_stop_exit_s < 0 ? -1 : rt::s_to_ns(o.safe_stop_exit_s);
  options.interrupt = &g_signal;
  ControllerDds dds;
  if (o.dds.enabled) {
    if (!dds.start(params, o.dds, error)) {
      (void)base.disable();
      return robot_fail(error);
    }
    options.operator_link = dds.link();
  }
  install_stop_signals();
  firmware::SimEpisode run;
  std::string why;
  if (rt::Status s = run.setup(episode, options, &why); !s) {
    (void)base.disable();
    return robot_fail("set-up failed: " + (why.empty() ? s.message() : why));
  }
  base.set_clock(&run.clock());
  base.set_odometry_origin(run.world().robot_pose());
  if (g_signal.load() != 0) {  // asked to stop during the set-up: never enable the base
    (void)base.disable();
    return 128 + g_signal.load();
  }
  const firmware::EpisodeOutcome outcome = run.run();
  if (recorder) recorder->stop();

  print_episode_outcome(run, outcome, o.episode.agent, o.episode.seed, g_signal.load());
  if (o.dds.enabled) dds.finish();
  const bool recorded = o.record_run.empty() || report_run_recording(o.record_run, outcome);
  const hal::CanBaseStats& c = base.stats();
  const hal::CanBusStats& b = loop_bus->stats();
  std::printf(
      "  CAN %s: %llu frames sent, %llu received, %llu dropped, %llu errors; base: %llu state / %llu motion / %llu "
      "odometry frames, %llu bad, %llu commands sent, %llu dropped\n",
      loop_bus->name(), static_cast<unsigned long long>(b.tx_frames), static_cast<unsigned long long>(b.rx_frames),
      static_cast<unsigned long long>(b.tx_dropped), static_cast<unsigned long long>(b.tx_errors + b.rx_errors),
      static_cast<unsigned long long>(c.state_frames), static_cast<unsigned long long>(c.motion_frames),
      static_cast<unsigned long long>(c.odometry_frames), static_cast<unsigned long long>(c.bad_frames),
      static_cast<unsigned long long>(c.commands_sent), static_cast<unsigned long long>(c.commands_dropped));
  if (recorder) {
    std::printf("  --can-log %s: %llu lines, %llu frames not logged (ring full), %llu write errors\n",
                o.can_log.c_str(), static_cast<unsigned long long>(recorder->lines_written()),
                static_cast<unsigned long long>(recorder->log_drops()),
                static_cast<unsigned long long>(recorder->write_errors()));
  }
  if (c.lost_detected_ns >= 0) {
    std::printf("  base lost: no state frame since %.3f s, detected at %.3f s (%.0f ms later)\n",
                rt::ns_to_s(c.lost_last_state_ns), rt::ns_to_s(c.lost_detected_ns),
                rt::ns_to_ms(c.lost_detected_ns - c.lost_last_state_ns));
  }
  if (!o.json_path.empty()) {
    nlohmann::json j = episode_json(run, outcome, o.episode.agent, o.episode.seed, g_signal.load());
    j["can"] = bus_json(*loop_bus);
    j["base"] = {{"state_frames", c.state_frames},
                 {"motion_frames", c.motion_frames},
                 {"odometry_frames", c.odometry_frames},
                 {"bad_frames", c.bad_frames},
                 {"other_frames", c.other_frames},
                 {"commands_sent", c.commands_sent},
                 {"commands_dropped", c.commands_dropped},
                 {"mode_requests", c.mode_requests},
                 {"lost_events", c.lost_events},
                 {"last_state_s", seconds_or_null(c.last_state_ns)},
                 {"lost_detected_s", seconds_or_null(c.lost_detected_ns)},
                 {"lost_last_state_s", seconds_or_null(c.lost_last_state_ns)}};
    j["ended_by_safe_stop"] = outcome.ended_by_safe_stop;
    if (!write_json_file(o.json_path, j, error)) {
      std::fprintf(stderr, "ahead robot: %s\n", error.c_str());
      return kExitFailure;
    }
  }
  if (outcome.interrupted) return 128 + g_signal.load();
  if (!outcome.planner_divergence.empty()) {
    std::fprintf(stderr, "ahead robot: the run does not match the recording: %s\n", outcome.planner_divergence.c_str());
    return kExitFailure;
  }
  if (outcome.ended_by_safe_stop) {
    std::fprintf(stderr, "ahead robot: ended in SAFE_STOP (%s)\n",
                 outcome.failsafe.logged() > 0
                     ? firmware::failsafe_reason_name(outcome.failsafe.log[outcome.failsafe.logged() - 1].reason)
                     : "?");
    return kExitFailure;
  }
  return recorded ? kExitOk : kExitFailure;
}

// ---- ahead base-emulator ----

struct EmulatorCliOptions {
  std::string can;
  std::string log_path;
  double duration_s = -1.0;
  double loss = 0.0;
  uint64_t seed = 1;
  ConfigCliOptions config;
};

int emulator_fail(const std::string& message) {
  std::fprintf(stderr, "ahead base-emulator: %s\n", message.c_str());
  return kExitBadInput;
}

int run_emulator_command(const EmulatorCliOptions& o) {
  std::string error;
  firmware::Parameters params;
  if (!load_cli_parameters(o.config, {}, params, error)) return emulator_fail(error);
  firmware::resolve_shared(params);
  if (const std::string why = output_folder_error(o.log_path); !why.empty()) return emulator_fail(why);
  std::unique_ptr<hal::CanBus> bus = hal::open_can_bus(o.can, kBaseFilters, error);
  if (!bus) return emulator_fail("--can " + o.can + ": " + error);
  std::unique_ptr<sim::LossyCanBus> lossy;  // --loss: a bad link, for tests
  hal::CanBus* loop_bus = bus.get();
  if (o.loss > 0.0) {
    lossy = std::make_unique<sim::LossyCanBus>(*bus, o.loss, o.seed);
    loop_bus = lossy.get();
  }
  sim::BaseEmulatorOptions options;
  options.firmware = params.base_firmware;
  options.log_path = o.log_path;
  options.duration_ns = o.duration_s < 0 ? -1 : rt::s_to_ns(o.duration_s);
  options.stop = &g_signal;
  install_stop_signals();
  spdlog::info("base emulator on {}: {} us loop, command timeout {} ms, limits {} mm/s, {} mrad/s", loop_bus->name(),
               options.firmware.loop_period_us, options.firmware.command_timeout_ms, options.firmware.max_linear_mmps,
               options.firmware.max_angular_mradps);
  sim::BaseEmulatorResult result;
  if (!sim::run_base_emulator(*loop_bus, options, result, error)) return emulator_fail(error);
  const sim::BaseFirmwareCounters& c = result.counters;
  std::printf(
      "base emulator: %.1f s, %llu ticks (%llu slipped), %llu frames sent; received %llu: %llu valid commands, "
      "%llu bad checksum, %llu bad length, %llu repeated counter, %llu in standby, %llu in fault, %llu other ids; "
      "lost contact %llu times; fastest %d mm/s, %d mrad/s\n",
      result.run_s, static_cast<unsigned long long>(result.ticks), static_cast<unsigned long long>(result.cycle_slips),
      static_cast<unsigned long long>(result.frames_sent), static_cast<unsigned long long>(c.frames),
      static_cast<unsigned long long>(c.valid_commands), static_cast<unsigned long long>(c.bad_checksum),
      static_cast<unsigned long long>(c.bad_length), static_cast<unsigned long long>(c.repeated_counter),
      static_cast<unsigned long long>(c.ignored_in_standby), static_cast<unsigned long long>(c.ignored_in_fault),
      static_cast<unsigned long long>(c.other_ids), static_cast<unsigned long long>(c.lost_contact),
      c.max_abs_linear_mmps, c.max_abs_angular_mradps);
  return kExitOk;
}

}  // namespace

void add_robot_commands(CLI::App& app, int& exit_code) {
  auto o = std::make_shared<RobotCliOptions>();
  CLI::App* cmd = app.add_subcommand(
      "robot",
      "Run the controller in real time against a robot base over CAN (SCHED_FIFO and mlockall where allowed); the "
      "simulated world provides the camera and the people, its robot follows the base's odometry");
  cmd->add_option("--can", o->can, std::string("The base's bus: ") + kCanForms)->required();
  add_one_episode_options(cmd, o->episode, "ahead");
  cmd->add_option("--can-log", o->can_log, "Write every frame sent and received in candump's -L log format");
  cmd->add_option("--json", o->json_path, "Write the metrics, the safety layer's and the bus's counts as JSON");
  cmd->add_option(
      "--record-run", o->record_run,
      "Record every HAL call, LLM exchange and tick output to FILE (ahead replay FILE re-runs it bit for bit); "
      "FILE.mcap: an MCAP file that Foxglove also opens (camera, people, paths, SOGM, risk, decisions, stage times: "
      "docs/visualize.md)");
  cmd->add_option("--exit-after-safe-stop", o->safe_stop_exit_s,
                  "End the run once SAFE_STOP has held this long, seconds (-1: run to the episode's end)")
      ->capture_default_str();
  cmd->add_flag("--clear-faults", o->clear_faults,
                "Clear the base's latched faults (e.g. lost contact after a killed controller) before starting");
  cmd->add_option("--priority", o->priority, "SCHED_FIFO priority of the loop thread (0: leave the policy)")
      ->capture_default_str()
      ->check(CLI::Range(0, 99));
  add_config_options(cmd, o->config);
  add_planner_options(cmd, o->config);
  add_dds_options(cmd, o->dds, true, "controller");
  cmd->callback([o, &exit_code] { exit_code = run_robot_command(*o); });

  auto e = std::make_shared<EmulatorCliOptions>();
  CLI::App* emu = app.add_subcommand(
      "base-emulator",
      "Run the emulated robot base firmware (CAN protocol, 500 ms lost-contact latch, differential-drive plant) "
      "until SIGINT/SIGTERM");
  emu->add_option("--can", e->can, std::string("The bus: ") + kCanForms)->required();
  emu->add_option("--log", e->log_path, "Write events (mode, lost contact, stops, counters) as JSON lines");
  emu->add_option("--duration", e->duration_s, "Stop after this many seconds (default: until a signal)");
  emu->add_option("--loss", e->loss, "Drop this fraction of the frames sent and received (a bad link, for tests)")
      ->check(CLI::Range(0.0, 1.0));
  emu->add_option("--seed", e->seed, "Seed of the frame loss")->capture_default_str();
  add_config_options(emu, e->config);
  emu->callback([e, &exit_code] { exit_code = run_emulator_command(*e); });
}

}  // namespace ahead::cli
