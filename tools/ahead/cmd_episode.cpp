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
#include "tools/ahead/episode_source.hpp"
#include "tools/ahead/output.hpp"
#include "tools/ahead/report.hpp"

namespace ahead::cli {
namespace {

struct EpisodeCliOptions {
  std::string scenario;
  std::string episodes;
  int index = -1;
  std::string data_dir = default_data_dir();
  std::string agent = "route-follower";
  uint64_t seed = 1;
  std::string render_png;
  std::string video_mp4;
  std::string json_path;
  bool list = false;
  bool no_route_hint = false;
  bool people_see_robot = false;
  bool perception = false;
  bool real_time = false;
  std::string save_map;
  std::vector<std::string> inject;
  ConfigCliOptions config;
};

// SIGINT / SIGTERM end the episode at the next tick: the loop sends zero, disables the
// base, stops the threads (aborting LLM requests in flight) and writes its outputs.
std::atomic<int> g_signal{0};
extern "C" void on_stop_signal(int signo) { g_signal.store(signo); }

void install_stop_signals() {
  struct sigaction action = {};
  action.sa_handler = on_stop_signal;
  action.sa_flags = SA_RESETHAND;  // a second signal ends the process at once
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

nlohmann::json failsafe_json(const firmware::EpisodeOutcome& outcome) {
  nlohmann::json list = nlohmann::json::array();
  const firmware::FailsafeStats& f = outcome.failsafe;
  for (size_t i = 0; i < f.logged(); ++i) {
    const firmware::FailsafeTransition& t = f.log[i];
    list.push_back({{"t_s", rt::ns_to_s(t.t_ns)},
                    {"from", firmware::failsafe_state_name(t.from)},
                    {"to", firmware::failsafe_state_name(t.to)},
                    {"reason", firmware::failsafe_reason_name(t.reason)}});
  }
  return list;
}

nlohmann::json faults_json(const firmware::EpisodeOutcome& outcome) {
  nlohmann::json list = nlohmann::json::array();
  auto since = [](int64_t t_ns, int64_t at_ns) -> nlohmann::json {
    return t_ns < 0 ? nlohmann::json(nullptr) : nlohmann::json(rt::ns_to_s(t_ns - at_ns));
  };
  for (const firmware::FaultRecord& r : outcome.faults) {
    list.push_back({{"kind", sim::fault_kind_name(r.kind)},
                    {"at_s", rt::ns_to_s(r.at_ns)},
                    {"detected_after_s", since(r.detected_ns, r.at_ns)},
                    {"time_to_zero_s", since(r.zero_ns, r.at_ns)}});
  }
  return list;
}

int fail_input(const std::string& message) {
  std::fprintf(stderr, "ahead episode: %s\n", message.c_str());
  return kExitBadInput;
}

int run_episode_command(const EpisodeCliOptions& o) {
  if (o.list) {
    for (const auto& s : sim::builtin_scenarios()) std::printf("%-18s %s\n", s.name.c_str(), s.summary.c_str());
    return kExitOk;
  }
  if (o.scenario.empty() == o.episodes.empty())
    return fail_input("give exactly one of --scenario NAME or --episodes SPEC");
  if (!o.episodes.empty() && o.index < 0) return fail_input("--episodes needs --index I (the record in the file)");
  for (const std::string& path : {o.render_png, o.video_mp4, o.json_path, o.save_map}) {
    if (path.empty()) continue;
    const auto parent = std::filesystem::absolute(path).parent_path();
    if (!std::filesystem::is_directory(parent))
      return fail_input("output folder " + parent.string() + " does not exist");
  }

  std::string error;
  firmware::EpisodeOptions options;
  std::vector<firmware::ParamOverride> flags;
  if (o.no_route_hint) flags.push_back({"--no-route-hint", "sim.route_hint", "false"});
  if (o.people_see_robot) flags.push_back({"--people-see-robot", "sim.crowd.see_robot", "true"});
  if (!load_cli_parameters(o.config, std::move(flags), options.params, error)) return fail_input(error);
  sim::Episode episode;
  if (!o.scenario.empty()) {
    if (!sim::make_builtin_scenario(o.scenario, episode, error)) return fail_input(error);
  } else {
    EpisodeSet set;
    if (!load_episode_set(o.episodes, o.data_dir, o.index, set, error, options.params.mp3d)) return fail_input(error);
    if (set.episodes.empty()) {
      return fail_input(set.file + ": " +
                        (set.exclusion_reasons.empty() ? "no such episode" : set.exclusion_reasons[0]) + " (excluded)");
    }
    episode = std::move(set.episodes.front());
  }

  options.record_path = o.config.record_path;
  options.agent = o.agent;
  options.seed = o.seed;
  options.perception = o.perception || !o.save_map.empty();
  options.save_map_path = o.save_map;
  options.paced_real_time = o.real_time;
  for (const std::string& text : o.inject) {
    sim::FaultInjection fault;
    if (!sim::parse_fault_injection(text, fault, error)) return fail_input("--inject: " + error);
    options.faults.push_back(fault);
  }
  options.interrupt = &g_signal;
  install_stop_signals();
  firmware::SimEpisode run;
  std::string why;
  if (rt::Status s = run.setup(episode, options, &why); !s)
    return fail_input("set-up failed: " + (why.empty() ? s.message() : why));
  const firmware::EpisodeOutcome outcome = run.run();
  const sim::EpisodeMetrics& m = outcome.metrics;

  std::printf("episode %s (%s), agent %s, seed %llu, %zu people\n", episode.id.c_str(), episode.scan.c_str(),
              o.agent.c_str(), static_cast<unsigned long long>(o.seed), run.world().people().size());
  std::printf(
      "  %s after %.1f s (%.0f steps): NE %.2f m, collisions %d (human %d, wall %d), success %s (human-only %s)\n",
      m.stopped ? "STOP" : "time limit", m.time_s, m.steps, m.NE_m, m.collisions, m.collisions_human, m.collisions_wall,
      m.success ? "yes" : "no", m.success_h ? "yes" : "no");
  std::printf(
      "  path %.1f m (shortest %.1f m), SPL %.2f, min distance to a person %.2f m, intimate %.1f %%, "
      "personal %.1f %%, waiting %.1f s\n",
      m.path_length_m, m.shortest_path_m, m.SPL, std::isfinite(m.min_human_dist_m) ? m.min_human_dist_m : -1.0,
      100 * m.intimate_frac, 100 * m.personal_frac, m.wait_time_s);
  std::printf("  %llu ticks in %.3f s wall (%.0fx real time)\n", static_cast<unsigned long long>(outcome.ticks),
              outcome.wall_s, outcome.wall_s > 0 ? m.time_s / outcome.wall_s : 0.0);
  if (outcome.interrupted) {
    std::printf("  interrupted by %s: zero sent, base %s\n", g_signal.load() == SIGINT ? "SIGINT" : "SIGTERM",
                outcome.base_disabled ? "disabled" : "NOT disabled");
  }
  {
    const firmware::FailsafeStats& f = outcome.failsafe;
    std::printf(
        "  failsafe: %llu transitions, %llu late / %llu held / %llu invalid / %llu clamped commands, "
        "%llu degraded / %llu safe-stop ticks\n",
        static_cast<unsigned long long>(f.transitions), static_cast<unsigned long long>(f.late_commands),
        static_cast<unsigned long long>(f.held_commands), static_cast<unsigned long long>(f.invalid_commands),
        static_cast<unsigned long long>(f.clamped_commands), static_cast<unsigned long long>(f.degraded_ticks),
        static_cast<unsigned long long>(f.safe_stop_ticks));
    for (size_t i = 0; i < f.logged(); ++i) {
      const firmware::FailsafeTransition& t = f.log[i];
      std::printf("    %7.2f s  %s -> %s (%s)\n", rt::ns_to_s(t.t_ns), firmware::failsafe_state_name(t.from),
                  firmware::failsafe_state_name(t.to), firmware::failsafe_reason_name(t.reason));
    }
    for (const firmware::FaultRecord& r : outcome.faults) {
      std::printf("  fault %s at %.2f s: ", sim::fault_kind_name(r.kind), rt::ns_to_s(r.at_ns));
      if (r.zero_ns < 0) {
        std::printf("%s\n", r.detected_ns < 0 ? "not detected" : "detected, zero never commanded");
      } else {
        std::printf("detected after %.2f s, zero commanded after %.2f s\n", rt::ns_to_s(r.detected_ns - r.at_ns),
                    rt::ns_to_s(r.zero_ns - r.at_ns));
      }
    }
  }
  if (o.real_time) {
    std::printf("  paced in real time: %llu cycle slips, %llu stage deadline misses\n",
                static_cast<unsigned long long>(outcome.cycle_slips),
                static_cast<unsigned long long>(outcome.deadline_misses));
  }
  if (const perception::Perception* p = run.perception()) {
    const perception::PerceptionCounters& c = outcome.perception;
    std::printf(
        "  perception: %llu frames (%llu missing, %llu stale, %llu empty), %llu map updates, %zu tracks at the end\n",
        static_cast<unsigned long long>(c.frames), static_cast<unsigned long long>(c.missing_frames),
        static_cast<unsigned long long>(c.stale_frames), static_cast<unsigned long long>(c.empty_frames),
        static_cast<unsigned long long>(c.map_updates), p->tracks().tracks.size());
  }
  if (!run.world().episode().id.empty() && outcome.planner.contexts > 0) {
    const planning::ControllerStats& p = outcome.planner;
    std::printf(
        "  planner: %llu contexts, %llu plans (%llu revised, %llu blocked, %llu invalidated), %llu fallbacks, "
        "%llu reflex stops, %llu Brain switches, %llu Brain / %llu Cerebellum errors, decision latency p50 %.2f s max "
        "%.2f s\n",
        static_cast<unsigned long long>(p.contexts), static_cast<unsigned long long>(p.plans_selected),
        static_cast<unsigned long long>(p.plan_revisions), static_cast<unsigned long long>(p.plans_blocked),
        static_cast<unsigned long long>(p.plans_invalidated), static_cast<unsigned long long>(p.fallbacks),
        static_cast<unsigned long long>(p.reflex_stops), static_cast<unsigned long long>(p.brain_switches),
        static_cast<unsigned long long>(p.brain_errors), static_cast<unsigned long long>(p.cerebellum_errors),
        p.decision_latency.percentile_ns(0.5) * 1e-9, p.decision_latency.max_ns() * 1e-9);
  }
  if (!outcome.map_saved) {
    std::fprintf(stderr, "ahead episode: cannot write the map to %s\n", o.save_map.c_str());
    return kExitFailure;
  }

  if (!o.render_png.empty()) {
    const std::string tmp = o.render_png + ".tmp.png";
    if (!sim::write_episode_png(tmp, run.world(), episode.id + "  agent " + o.agent, error)) {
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
    nlohmann::json j = metrics_json(m);
    j["episode"] = episode.id;
    j["scan"] = episode.scan;
    j["agent"] = o.agent;
    j["seed"] = o.seed;
    j["people"] = run.world().people().size();
    j["ticks"] = outcome.ticks;
    j["deadline_misses"] = outcome.deadline_misses;
    if (o.real_time) {
      j["real_time"] = true;
      j["cycle_slips"] = outcome.cycle_slips;
    }
    j["failsafe"] = failsafe_json(outcome);
    j["faults"] = faults_json(outcome);
    j["final_command"] = {{"linear_mps", outcome.final_command.linear_mps},
                          {"angular_radps", outcome.final_command.angular_radps}};
    j["base_disabled"] = outcome.base_disabled;
    j["stale_answers"] = outcome.planner.stale_answers;
    if (outcome.interrupted) j["interrupted"] = g_signal.load() == SIGINT ? "SIGINT" : "SIGTERM";
    if (!write_json_file(o.json_path, j, error)) {
      std::fprintf(stderr, "ahead episode: %s\n", error.c_str());
      return kExitFailure;
    }
  }
  if (outcome.interrupted) return 128 + g_signal.load();  // the shell's convention for a signal
  return kExitOk;
}

}  // namespace

void add_episode_command(CLI::App& app, int& exit_code) {
  auto o = std::make_shared<EpisodeCliOptions>();
  CLI::App* cmd = app.add_subcommand("episode", "Run one episode on the simulator and report its HA-VLN metrics");
  cmd->add_option("--scenario", o->scenario, "Built-in scenario (see --list-scenarios)");
  cmd->add_option("--episodes", o->episodes, "Episode file: ha-r2r-de:FILE or r2r:FILE (with --index)");
  cmd->add_option("--index", o->index, "Record index in the episode file");
  cmd->add_option("--data", o->data_dir, "Data folder (Matterport3DSimulator/, HA-VLN/)")->capture_default_str();
  cmd->add_option("--agent", o->agent, "Agent")
      ->capture_default_str()
      ->check(CLI::IsMember(firmware::episode_agent_names()));
  cmd->add_option("--seed", o->seed, "Seed (people, noise)")->capture_default_str();
  cmd->add_option("--render", o->render_png, "Write a top-down picture (PNG)");
  cmd->add_option("--video", o->video_mp4, "Write a top-down replay (MP4)");
  cmd->add_option("--json", o->json_path, "Write the metrics as JSON");
  cmd->add_flag("--list-scenarios", o->list, "List the built-in scenarios and exit");
  cmd->add_flag("--no-route-hint", o->no_route_hint, "Do not give agents the route (sim.route_hint=false)");
  cmd->add_flag("--people-see-robot", o->people_see_robot, "People avoid the robot (sim.crowd.see_robot=true)");
  cmd->add_flag("--perception", o->perception, "Run perception even if the agent does not need it");
  cmd->add_flag("--real-time", o->real_time,
                "Pace the loop in real time (monotonic clock, absolute deadlines; planners at their real latencies, "
                "the modelled ones unused): simulated time == wall time, not deterministic");
  cmd->add_option("--save-map", o->save_map,
                  "Write the static map (OctoMap binary .bt) at the end; implies --perception");
  cmd->add_option("--inject", o->inject,
                  "Inject a fault at a time on the episode clock, KIND@SECONDS (repeatable); kinds: odometry-freeze, "
                  "camera-freeze, camera-nan, worker-throw, llm-hang, stage-overrun, base-estop")
      ->take_all();
  add_config_options(cmd, o->config);
  add_planner_options(cmd, o->config);
  cmd->callback([o, &exit_code] { exit_code = run_episode_command(*o); });
}

}  // namespace ahead::cli
