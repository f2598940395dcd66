// `ahead episode`: run one episode on the simulator and report its HA-VLN metrics.
#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "firmware_like/sim_episode.hpp"
#include "rt/time.hpp"
#include "sim_hal/faults.hpp"
#include "sim_hal/scenarios.hpp"
#include "sim_hal/topdown.hpp"
#include "tools/ahead/commands.hpp"
#include "tools/ahead/config_options.hpp"
#include "tools/ahead/dds_options.hpp"
#include "tools/ahead/episode_report.hpp"
#include "tools/ahead/episode_source.hpp"
#include "tools/ahead/output.hpp"
#include "tools/ahead/report.hpp"

namespace ahead::cli {
namespace {

struct EpisodeCliOptions {
  OneEpisodeOptions episode;
  std::string render_png;
  std::string video_mp4;
  std::string json_path;
  bool list = false;
  bool no_route_hint = false;
  bool people_see_robot = false;
  bool perception = false;
  bool real_time = false;
  int priority = 80;
  std::string save_map;
  std::string record_run;
  std::vector<std::string> inject;
  ConfigCliOptions config;
  DdsCliOptions dds;
};

int fail_input(const std::string& message) {
  std::fprintf(stderr, "ahead episode: %s\n", message.c_str());
  return kExitBadInput;
}

int run_episode_command(const EpisodeCliOptions& o) {
  if (o.list) {
    for (const auto& s : sim::builtin_scenarios()) std::printf("%-18s %s\n", s.name.c_str(), s.summary.c_str());
    return kExitOk;
  }
  for (const std::string& path : {o.render_png, o.video_mp4, o.json_path, o.save_map, o.record_run}) {
    if (const std::string why = output_folder_error(path); !why.empty()) return fail_input(why);
  }

  std::string error;
  firmware::EpisodeOptions options;
  std::vector<firmware::ParamOverride> flags;
  if (o.no_route_hint) flags.push_back({"--no-route-hint", "sim.route_hint", "false"});
  if (o.people_see_robot) flags.push_back({"--people-see-robot", "sim.crowd.see_robot", "true"});
  if (!load_cli_parameters(o.config, std::move(flags), options.params, error)) return fail_input(error);
  if (const std::string why = zero_shot_error(options.params, {o.episode.agent}); !why.empty()) return fail_input(why);
  sim::Episode episode;
  if (!load_one_episode(o.episode, options.params, episode, error)) return fail_input(error);

  options.record_path = o.config.record_path;
  options.record_run_path = o.record_run;
  options.agent = o.episode.agent;
  options.seed = o.episode.seed;
  options.perception = o.perception || !o.save_map.empty();
  options.save_map_path = o.save_map;
  options.paced_real_time = o.real_time;
  rt::RtSetupRequest rt_request;  // real time as on the robot: mlockall, SCHED_FIFO where allowed
  rt_request.fifo_priority = o.priority;
  if (o.real_time) options.rt_setup = &rt_request;
  for (const std::string& text : o.inject) {
    sim::FaultInjection fault;
    if (!sim::parse_fault_injection(text, fault, error)) return fail_input("--inject: " + error);
    options.faults.push_back(fault);
  }
  options.interrupt = &g_signal;
  if (const std::string why = dds_options_error(o.dds); !why.empty()) return fail_input(why);
  apply_dds_options(o.dds, options.params);
  ControllerDds dds;
  if (o.dds.enabled) {
    if (!o.real_time) return fail_input("--dds needs --real-time (a lockstep run does not wait for anyone)");
    if (!dds.start(options.params, o.dds, error)) return fail_input(error);
    options.operator_link = dds.link();
  }
  install_stop_signals();
  firmware::SimEpisode run;
  std::string why;
  if (rt::Status s = run.setup(episode, options, &why); !s)
    return fail_input("set-up failed: " + (why.empty() ? s.message() : why));
  const firmware::EpisodeOutcome outcome = run.run();

  print_episode_outcome(run, outcome, o.episode.agent, o.episode.seed, g_signal.load());
  if (o.dds.enabled) dds.finish();
  if (!o.record_run.empty() && !report_run_recording(o.record_run, outcome)) return kExitFailure;
  if (!outcome.map_saved) {
    std::fprintf(stderr, "ahead episode: cannot write the map to %s\n", o.save_map.c_str());
    return kExitFailure;
  }

  if (!o.render_png.empty()) {
    const std::string tmp = o.render_png + ".tmp.png";
    if (!sim::write_episode_png(tmp, run.world(), episode.id + "  agent " + o.episode.agent, error)) {
      std::fprintf(stderr, "ahead episode: %s\n", error.c_str());
      return kExitFailure;
    }
    std::filesystem::rename(tmp, o.render_png);
  }
  if (!o.video_mp4.empty() && !sim::write_episode_mp4(o.video_mp4, run.world(), 10.0, error)) {
    std::fprintf(stderr, "ahead episode: %s\n", error.c_str());
    return kExitFailure;
  }
  if (!o.json_path.empty()) {
    const nlohmann::json j = episode_json(run, outcome, o.episode.agent, o.episode.seed, g_signal.load());
    if (!write_json_file(o.json_path, j, error)) {
      std::fprintf(stderr, "ahead episode: %s\n", error.c_str());
      return kExitFailure;
    }
  }
  if (outcome.interrupted) return 128 + g_signal.load();  // the shell's convention for a signal
  if (!outcome.planner_divergence.empty()) {
    std::fprintf(stderr, "ahead episode: the run does not match the recording: %s\n",
                 outcome.planner_divergence.c_str());
    return kExitFailure;
  }
  return kExitOk;
}

}  // namespace

void add_episode_command(CLI::App& app, int& exit_code) {
  auto o = std::make_shared<EpisodeCliOptions>();
  CLI::App* cmd = app.add_subcommand("episode", "Run one episode on the simulator and report its HA-VLN metrics");
  add_one_episode_options(cmd, o->episode, "route-follower");
  cmd->add_option("--render", o->render_png, "Write a top-down picture (PNG)");
  cmd->add_option("--video", o->video_mp4, "Write a top-down replay (MP4)");
  cmd->add_option("--json", o->json_path, "Write the metrics as JSON");
  cmd->add_option(
      "--record-run", o->record_run,
      "Record every HAL call, LLM exchange and tick output to FILE (ahead replay FILE re-runs it bit for bit); "
      "FILE.mcap: an MCAP file that Foxglove also opens (camera, people, paths, SOGM, risk, decisions, stage times: "
      "docs/visualize.md)");
  cmd->add_flag("--list-scenarios", o->list, "List the built-in scenarios and exit");
  cmd->add_flag("--no-route-hint", o->no_route_hint, "Do not give agents the route (sim.route_hint=false)");
  cmd->add_flag("--people-see-robot", o->people_see_robot, "People avoid the robot (sim.crowd.see_robot=true)");
  cmd->add_flag("--perception", o->perception, "Run perception even if the agent does not need it");
  cmd->add_flag("--real-time", o->real_time,
                "Pace the loop in real time (monotonic clock, absolute deadlines; planners at their real latencies, "
                "the modelled ones unused; mlockall and SCHED_FIFO on the loop thread where allowed): simulated time "
                "== wall time, not deterministic");
  cmd->add_option("--priority", o->priority, "--real-time: SCHED_FIFO priority of the loop thread (0: none)")
      ->check(CLI::Range(0, 99));
  cmd->add_option("--save-map", o->save_map,
                  "Write the static map (OctoMap binary .bt) at the end; implies --perception");
  cmd->add_option("--inject", o->inject,
                  "Inject a fault at a time on the episode clock, KIND@SECONDS (repeatable); kinds: odometry-freeze, "
                  "camera-freeze, camera-nan, worker-throw, llm-hang, stage-overrun, base-estop")
      ->take_all();
  add_config_options(cmd, o->config);
  add_dds_options(cmd, o->dds, true, "controller");
  add_planner_options(cmd, o->config);
  cmd->callback([o, &exit_code] { exit_code = run_episode_command(*o); });
}

}  // namespace ahead::cli
