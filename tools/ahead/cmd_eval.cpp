// `ahead eval`: AHead against the reactive and anticipatory baselines and the paper's
// ablations, on the built-in scenarios or HA-R2R-DE / R2R episodes, in lockstep
// simulation (deterministic: the same seed gives the same results for any --jobs).
// `ahead eval-merge`: joins the results of shards into one report.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include <spdlog/spdlog.h>

#include "firmware_like/config.hpp"
#include "firmware_like/sim_episode.hpp"
#include "rt/clock.hpp"
#include "rt/random.hpp"
#include "sim_hal/topdown.hpp"
#include "tools/ahead/commands.hpp"
#include "tools/ahead/config_options.hpp"
#include "tools/ahead/episode_report.hpp"
#include "tools/ahead/episode_source.hpp"
#include "tools/ahead/eval_report.hpp"
#include "tools/ahead/output.hpp"
#include "tools/ahead/report.hpp"

namespace ahead::cli {
namespace {

struct EvalOptions {
  std::string episodes = "builtin";
  std::string data_dir = default_data_dir();
  int sample = 0;
  uint64_t seed = 1;
  std::string agents = "all";
  int jobs = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::string shard;  // "I/N"
  bool resume = false;
  std::string out_dir = "eval-out";
  bool no_pictures = false;
  int repeat = 1;                     // each episode with this many crowd seeds
  std::vector<double> crowd_density;  // a sweep: the same episodes at each density (people/m^2)
  bool people_see_robot = false;
  bool no_route_hint = false;  // the paper's zero-shot setting (an LLM backend)
  std::optional<std::string> depth_noise, depth_dropout, odometry_drift;  // sensor noise (parameter shorthands)
  ConfigCliOptions config;
};

int fail(const std::string& message) {
  std::fprintf(stderr, "ahead eval: %s\n", message.c_str());
  return kExitBadInput;
}

int fail_merge(const std::string& message) {
  std::fprintf(stderr, "ahead eval-merge: %s\n", message.c_str());
  return kExitBadInput;
}

bool parse_agents(const std::string& list, std::vector<std::string>& out, std::string& error) {
  out.clear();
  if (list == "all") {
    out = eval_agents();
    return true;
  }
  std::stringstream ss(list);
  std::string name;
  while (std::getline(ss, name, ',')) {
    firmware::AgentSpec spec;
    if (!firmware::agent_spec(name, spec)) {
      error = "unknown agent '" + name + "' (known: all";
      for (const std::string& a : firmware::episode_agent_names()) error += ", " + a;
      error += ")";
      return false;
    }
    if (std::find(out.begin(), out.end(), name) == out.end()) out.push_back(name);
  }
  if (out.empty()) {
    error = "--agents is empty";
    return false;
  }
  return true;
}

bool parse_shard(const std::string& text, int& index, int& count) {
  index = 0;
  count = 1;
  if (text.empty()) return true;
  const size_t slash = text.find('/');
  if (slash == std::string::npos) return false;
  try {
    index = std::stoi(text.substr(0, slash));
    count = std::stoi(text.substr(slash + 1));
  } catch (const std::exception&) {
    return false;
  }
  return count >= 1 && index >= 0 && index < count;
}

// Progress on stderr: a bar when it is a terminal, a line per 10 % otherwise.
class Progress {
 public:
  explicit Progress(size_t total) : total_(total), tty_(isatty(STDERR_FILENO)) {}
  void done_one() {
    const size_t done = ++done_;
    std::lock_guard<std::mutex> lock(mutex_);
    if (tty_) {
      const int width = 40, filled = static_cast<int>(width * done / std::max<size_t>(total_, 1));
      std::fprintf(stderr, "\r  [%s%s] %zu/%zu", std::string(static_cast<size_t>(filled), '#').c_str(),
                   std::string(static_cast<size_t>(width - filled), '.').c_str(), done, total_);
      if (done == total_) std::fprintf(stderr, "\n");
    } else if (total_ > 0 && (done * 10 / total_ != (done - 1) * 10 / total_ || done == total_)) {
      std::fprintf(stderr, "  %zu/%zu episodes (%zu %%)\n", done, total_, done * 100 / total_);
    }
  }

 private:
  size_t total_;
  bool tty_;
  std::atomic<size_t> done_{0};
  std::mutex mutex_;
};

struct Task {
  size_t episode;  // index in the sampled list
  std::string agent;
};

nlohmann::json run_task(const sim::Episode& episode, size_t episode_index, const std::string& agent,
                        const firmware::EpisodeOptions& base, double& sim_s, double& wall_s) {
  firmware::EpisodeOptions options = base;
  options.agent = agent;
  options.seed = rt::derive_seed(base.seed, episode_index);  // the same crowd for every agent
  firmware::SimEpisode run;
  std::string error;
  nlohmann::json j;
  if (!run.setup(episode, options, &error)) {
    j = {{"agent", agent}, {"episode", episode.id}, {"episode_index", episode_index}, {"error", error}};
    return j;
  }
  const firmware::EpisodeOutcome out = run.run();
  sim_s = out.metrics.time_s;
  wall_s = out.wall_s;
  j = metrics_json(out.metrics);
  j["agent"] = agent;
  j["episode"] = episode.id;
  j["episode_index"] = episode_index;
  j["scan"] = episode.scan;
  j["seed"] = options.seed;
  j["people"] = run.world().people().size();
  j["ticks"] = out.ticks;
  j["deadline_misses"] = out.deadline_misses;
  j["stage_overruns"] = out.stage_overruns;
  j["stage_worst_us"] = stage_worst_us_json(out);
  const planning::ControllerStats& p = out.planner;
  const double minutes = out.metrics.time_s / 60.0;
  j["fallbacks"] = p.fallbacks;
  nlohmann::json reasons = nlohmann::json::object();
  for (size_t r = 0; r < planning::kFallbackReasons; ++r)
    reasons[planning::fallback_reason_name(static_cast<planning::FallbackReason>(r))] = p.fallbacks_by_reason[r];
  j["fallback_reasons"] = std::move(reasons);
  j["fallback_time_s"] =
      static_cast<double>(p.fallback_ticks) * static_cast<double>(options.params.sim.period_ns) * 1e-9;
  j["reflex_stops"] = p.reflex_stops;
  j["brain_switches"] = p.brain_switches;
  j["switches_per_min"] = minutes > 0 ? static_cast<double>(p.brain_switches) / minutes : 0.0;
  j["contexts"] = p.contexts;
  j["plans"] = p.plans_selected;
  j["plan_revisions"] = p.plan_revisions;
  j["plans_blocked"] = p.plans_blocked;
  j["plans_invalidated"] = p.plans_invalidated;
  j["plans_kept"] = p.plans_kept;
  j["plans_held"] = p.plans_held;
  j["handovers"] = p.handovers;
  j["planner_errors"] = p.brain_errors + p.cerebellum_errors;
  j["decision_latency_p50_s"] = p.decision_latency.count() ? p.decision_latency.percentile_ns(0.5) * 1e-9 : 0.0;
  j["decision_latency_max_s"] = p.decision_latency.count() ? p.decision_latency.max_ns() * 1e-9 : 0.0;
  j["stale_answers"] = p.stale_answers;
  if (out.brain_prompts.requests > 0) j["brain_prompt"] = brain_prompt_json(out.brain_prompts);
  // The safety layer: with no fault every count is 0 (summary.json sums them per agent).
  j["failsafe_transitions"] = out.failsafe.transitions;
  j["late_commands"] = out.failsafe.late_commands;
  j["invalid_commands"] = out.failsafe.invalid_commands;
  j["hal_errors"] = out.hal_errors;
  if (out.pra == "learned") j["pra_non_finite_outputs"] = out.pra_non_finite_outputs;
  return j;
}

// The worst episode of an agent: most collisions, then the largest NE.
const nlohmann::json* worst_of(const std::vector<nlohmann::json>& records, const std::string& agent) {
  const nlohmann::json* worst = nullptr;
  for (const nlohmann::json& r : records) {
    if (r.at("agent") != agent || r.contains("error")) continue;
    if (!worst || r["collisions"].get<int>() > (*worst)["collisions"].get<int>() ||
        (r["collisions"] == (*worst)["collisions"] && r["NE"].get<double>() > (*worst)["NE"].get<double>())) {
      worst = &r;
    }
  }
  return worst;
}

// --resume: the folder holds this run's results already (its summary, written after the
// results, with the same configuration and shard, and one results line per run).
bool holds_complete_run(const std::string& dir, const nlohmann::json& config, size_t runs) {
  try {
    std::ifstream summary(dir + "/summary.json");
    if (!summary || nlohmann::json::parse(summary).at("config") != config) return false;
  } catch (const std::exception&) {
    return false;
  }
  std::ifstream results(dir + "/results.jsonl");
  size_t lines = 0;
  for (std::string line; std::getline(results, line);) lines += line.empty() ? 0 : 1;
  return results.eof() && lines == runs;
}

// --repeat: each episode N times in a row (ids #1..#N). Each copy has its own index, so
// its own crowd seed (walkers, standing sway, sensor noise); copies 2..N also move the
// scripted people's timing, which no seed reaches: each starts up to 1.5 s later and
// walks up to 15 % faster or slower (drawn from --seed and the copy; a walking group's
// members share their draw), so that the
// built-in scenarios' copies are different situations, not duplicates. Copy 1 keeps the
// people as they are (its crowd seed is its own index's, not a plain run's).
std::vector<sim::Episode> repeat_episodes(const std::vector<sim::Episode>& episodes, int repeat, uint64_t seed) {
  std::vector<sim::Episode> repeated;
  repeated.reserve(episodes.size() * static_cast<size_t>(repeat));
  for (size_t e = 0; e < episodes.size(); ++e) {
    for (int r = 1; r <= repeat; ++r) {
      sim::Episode copy = episodes[e];
      copy.id += "#" + std::to_string(r);
      rt::Rng rng(rt::derive_seed(rt::derive_seed(seed, e), static_cast<uint64_t>(r)));
      std::map<int, std::pair<double, double>> group_draw;  // a walking group moves as one
      for (sim::PersonSpec& person : copy.people) {
        double delay_s = rng.uniform(0.0, 1.5), speed = rng.uniform(0.85, 1.15);
        if (r == 1 || person.behavior == sim::PersonBehavior::kStanding) continue;
        if (person.group >= 0)
          std::tie(delay_s, speed) = group_draw.try_emplace(person.group, delay_s, speed).first->second;
        person.start_time_s += delay_s;
        person.speed_factor *= speed;
      }
      repeated.push_back(std::move(copy));
    }
  }
  return repeated;
}

// The eval options that are parameters: --people-see-robot and the sensor noise.
std::vector<firmware::ParamOverride> eval_parameter_flags(const EvalOptions& o) {
  std::vector<firmware::ParamOverride> flags;
  if (o.people_see_robot) flags.push_back({"--people-see-robot", "sim.crowd.see_robot", "true"});
  if (o.no_route_hint) flags.push_back({"--no-route-hint", "sim.route_hint", "false"});
  if (o.depth_noise) flags.push_back({"--depth-noise", "sim.depth_noise.stddev_per_m", *o.depth_noise});
  if (o.depth_dropout) flags.push_back({"--depth-dropout", "sim.depth_noise.dropout_prob", *o.depth_dropout});
  if (o.odometry_drift) {  // YAW_RADPS[,SCALE]; errors name the whole value
    const size_t comma = o.odometry_drift->find(',');
    const std::string flag = "--odometry-drift " + *o.odometry_drift;
    flags.push_back({flag, "sim.odometry_drift.yaw_bias_radps", o.odometry_drift->substr(0, comma)});
    if (comma != std::string::npos)
      flags.push_back({flag, "sim.odometry_drift.scale_error", o.odometry_drift->substr(comma + 1)});
  }
  return flags;
}

int run_eval(const EvalOptions& o) {
  // Everything that can be wrong is checked before any work starts.
  std::vector<std::string> agents;
  std::string error;
  if (!parse_agents(o.agents, agents, error)) return fail(error);
  if (o.repeat < 1) return fail("--repeat must be at least 1");
  int shard_index = 0, shard_count = 1;
  if (!parse_shard(o.shard, shard_index, shard_count))
    return fail("--shard '" + o.shard + "': expected I/N with 0 <= I < N");
  if (o.jobs < 1) return fail("--jobs must be at least 1");
  if (o.sample < 0) return fail("--sample must be >= 0");
  firmware::EpisodeOptions base;
  if (!load_cli_parameters(o.config, eval_parameter_flags(o), base.params, error)) return fail(error);
  if (const std::string why = zero_shot_error(base.params, agents); !why.empty()) return fail(why);
  base.record_path = o.config.record_path;
  base.seed = o.seed;
  EpisodeSet set;
  if (!load_episode_set(o.episodes, o.data_dir, -1, set, error, base.params.mp3d, scenario_check(base.params)))
    return fail(error);
  const size_t loaded = set.episodes.size();
  sample_episodes(set, o.sample, o.seed);
  if (set.episodes.empty()) return fail("no episodes to run (" + std::to_string(set.excluded) + " excluded)");
  if (o.repeat > 1) set.episodes = repeat_episodes(set.episodes, o.repeat, o.seed);
  std::error_code ec;
  std::filesystem::create_directories(o.out_dir, ec);
  if (ec || !std::filesystem::is_directory(o.out_dir)) return fail("cannot create output folder " + o.out_dir);

  std::vector<Task> tasks;
  for (size_t e = 0; e < set.episodes.size(); ++e) {
    if (static_cast<int>(e % static_cast<size_t>(shard_count)) != shard_index) continue;
    for (const std::string& a : agents) tasks.push_back({e, a});
  }
  nlohmann::json config = {
      {"episodes", o.episodes},
      {"file", set.file},
      {"sample", o.sample},
      {"seed", o.seed},
      {"agents", agents},
      {"backend", base.params.backend},
      {"shard", o.shard},
      {"loaded", set.episodes.size()},
      {"excluded", set.excluded},
      {"records", set.records},
      {"brain_latency_s", static_cast<double>(base.params.planner_timing.brain_latency_ns) / 1e9},
      {"cerebellum_latency_s", static_cast<double>(base.params.planner_timing.cerebellum_latency_ns) / 1e9},
      {"config_digest", firmware::config_digest(base.params)},
      {"repeat", o.repeat},
      {"people_see_robot", base.params.sim.crowd.see_robot},
      {"route_hint", base.params.sim.route_hint},
      {"pra", base.params.pra_selection.kind == planning::PraKind::kLearned ? "learned" : "analytic"},
      {"brain_images", base.params.llm_brain.images},
      {"brain_image_px", base.params.llm_brain.image_px},
      {"depth_noise_per_m", base.params.sim.depth_noise.stddev_per_m},
      {"depth_dropout", base.params.sim.depth_noise.dropout_prob},
      {"odometry_yaw_bias_radps", base.params.sim.odometry_drift.yaw_bias_radps},
      {"odometry_scale_error", base.params.sim.odometry_drift.scale_error}};
  if (!o.crowd_density.empty()) config["crowd_density_per_m2"] = base.params.mp3d.crowd_density_per_m2;
  if (!base.params.pra_selection.fallback_reason.empty())
    config["pra_fallback"] = base.params.pra_selection.fallback_reason;
  if (o.resume && holds_complete_run(o.out_dir, config, tasks.size())) {
    std::printf("ahead eval: %s already holds this run's %zu results%s: skipped (--resume)\n", o.out_dir.c_str(),
                tasks.size(), o.shard.empty() ? "" : (" (shard " + o.shard + ")").c_str());
    return kExitOk;
  }
  // The summary is written after the results: without it the folder is incomplete (a
  // run killed between the two writes never leaves new results beside an old summary).
  std::filesystem::remove(o.out_dir + "/summary.json", ec);
  spdlog::info("ahead eval: {} episodes (of {} loaded; {} records, {} excluded) x {} agents = {} runs, {} jobs{}",
               tasks.size() / agents.size(), loaded, set.records, set.excluded, agents.size(), tasks.size(), o.jobs,
               o.shard.empty() ? "" : ", shard " + o.shard);

  std::vector<nlohmann::json> records(tasks.size());
  std::vector<double> sim_s(tasks.size(), 0.0), wall_s(tasks.size(), 0.0);
  std::atomic<size_t> next{0};
  Progress progress(tasks.size());
  const int64_t wall0 = rt::monotonic_now_ns();
  std::vector<std::thread> pool;
  for (int j = 0; j < std::min<int>(o.jobs, static_cast<int>(tasks.size())); ++j) {
    pool.emplace_back([&] {
      for (size_t i = next++; i < tasks.size(); i = next++) {
        records[i] =
            run_task(set.episodes[tasks[i].episode], tasks[i].episode, tasks[i].agent, base, sim_s[i], wall_s[i]);
        progress.done_one();
      }
    });
  }
  for (auto& t : pool) t.join();
  const double elapsed_s = rt::ns_to_s(rt::monotonic_now_ns() - wall0);
  for (const nlohmann::json& r : records) {
    if (r.contains("error"))
      return fail(r["agent"].get<std::string>() + " on " + r["episode"].get<std::string>() + ": " +
                  r["error"].get<std::string>());
  }

  std::string lines;
  for (const nlohmann::json& r : records) lines += r.dump() + "\n";
  if (!write_file_atomically(o.out_dir + "/results.jsonl", lines, error)) return fail(error);
  // The effective configuration beside the results; its digest identifies it in the summary.
  if (!write_file_atomically(o.out_dir + "/config.yaml", firmware::dump_config(base.params), error)) return fail(error);
  if (!write_eval_reports(o.out_dir, records, agents, config, error)) return fail(error);
  // Throughput depends on the host: its own file, so summary.json stays byte-identical.
  double total_sim = 0, total_wall = 0;
  for (size_t i = 0; i < tasks.size(); ++i) {
    total_sim += sim_s[i];
    total_wall += wall_s[i];
  }
  const nlohmann::json throughput = {
      {"sim_s_per_wall_s", elapsed_s > 0 ? total_sim / elapsed_s : 0.0},
      {"sim_s_per_core_s", total_wall > 0 ? total_sim / total_wall : 0.0},
      {"episodes_per_min", elapsed_s > 0 ? 60.0 * static_cast<double>(tasks.size()) / elapsed_s : 0.0},
      {"wall_s", elapsed_s},
      {"jobs", o.jobs}};
  if (!write_json_file(o.out_dir + "/throughput.json", throughput, error)) return fail(error);

  // Pictures of each agent's worst episode (re-run: the runs are deterministic).
  if (!o.no_pictures) {
    for (const std::string& agent : agents) {
      const nlohmann::json* w = worst_of(records, agent);
      if (!w) continue;
      const size_t e = (*w)["episode_index"].get<size_t>();
      firmware::EpisodeOptions options = base;
      options.agent = agent;
      options.seed = rt::derive_seed(base.seed, e);
      firmware::SimEpisode run;
      std::string why;
      if (rt::Status s = run.setup(set.episodes[e], options, &why); !s) {  // it ran before: not expected
        spdlog::warn("ahead eval: no picture of {}'s worst episode: {}", agent, why.empty() ? s.message() : why);
        continue;
      }
      run.run();
      char title[160];
      std::snprintf(title, sizeof title, "%s  %s  collisions %d  NE %.1f m", agent.c_str(), set.episodes[e].id.c_str(),
                    (*w)["collisions"].get<int>(), (*w)["NE"].get<double>());
      if (!sim::write_episode_png(o.out_dir + "/worst_" + agent + ".png", run.world(), title, error)) {
        spdlog::warn("ahead eval: {}", error);  // the results are written; a missing picture is not fatal
      }
    }
  }
  std::ifstream table(o.out_dir + "/table.md");
  std::printf("%s\n", std::string(std::istreambuf_iterator<char>(table), {}).c_str());
  std::printf("throughput: %.0f simulated s per wall s (%.0fx real time per core), %.1f episodes/min, %.1f s wall\n",
              throughput["sim_s_per_wall_s"].get<double>(), throughput["sim_s_per_core_s"].get<double>(),
              throughput["episodes_per_min"].get<double>(), elapsed_s);
  std::printf(
      "written: %s/{results.jsonl, summary.json, config.yaml, table.md, metrics.png, throughput.json, worst_*.png}\n",
      o.out_dir.c_str());
  return kExitOk;
}

// --crowd-density D1,D2,...: the same episodes at each density, each in its own folder
// (OUT/density-D), then SR and CR_h of every agent against the density (OUT/density.png,
// density.json, density.md).
int run_density_sweep(const EvalOptions& o) {
  if (!only_matterport_sources(o.episodes))
    return fail(
        "--crowd-density sets the background crowd of Matterport worlds (ha-r2r-de:, r2r:); built-in scenarios and "
        "scenario files have their own people");
  if (!o.shard.empty())
    return fail(
        "--crowd-density runs every density in its own folder; shard each density's run instead (--set "
        "sim.crowd.background_density_ppm2=D --shard I/N)");
  for (double d : o.crowd_density) {
    if (!(d >= 0.0 && d <= 1.0)) return fail("--crowd-density: " + format_number(d) + " is outside [0, 1] people/m^2");
  }
  std::vector<std::string> agents;
  std::string error;
  if (!parse_agents(o.agents, agents, error)) return fail(error);
  std::vector<nlohmann::json> summaries;
  nlohmann::json sweep = nlohmann::json::array();
  std::string table = "### Crowd density sweep: " + o.episodes +
                      "\n\n| people/m^2 | Agent | SR [95 % CI] | CR_h [95 % CI] | "
                      "wait (s) | fallbacks | episodes |\n|---|---|---|---|---|---|---|\n";
  for (double d : o.crowd_density) {
    EvalOptions one = o;
    one.crowd_density = {d};
    one.out_dir = o.out_dir + "/density-" + format_number(d);
    one.config.settings.push_back("sim.crowd.background_density_ppm2=" + format_number(d));
    spdlog::info("ahead eval: crowd density {} people/m^2 -> {}", format_number(d), one.out_dir);
    if (const int rc = run_eval(one); rc != kExitOk) return rc;
    nlohmann::json summary;
    try {
      std::ifstream in(one.out_dir + "/summary.json");
      summary = nlohmann::json::parse(in).at("agents");
    } catch (const std::exception& e) {
      return fail(one.out_dir + "/summary.json: " + e.what());
    }
    for (const std::string& a : agents) {
      if (!summary.contains(a)) continue;
      const nlohmann::json& s = summary[a];
      char row[256];
      std::snprintf(row, sizeof row, "| %s | %s | %.2f [%.2f, %.2f] | %.2f [%.2f, %.2f] | %.1f | %.2f | %d |\n",
                    format_number(d).c_str(), a.c_str(), s["SR"].get<double>(), s["ci95"]["SR"][0].get<double>(),
                    s["ci95"]["SR"][1].get<double>(), s["CR_h"].get<double>(), s["ci95"]["CR_h"][0].get<double>(),
                    s["ci95"]["CR_h"][1].get<double>(), s["wait_time_s"].get<double>(), s["fallbacks"].get<double>(),
                    s["episodes"].get<int>());
      table += row;
    }
    sweep.push_back({{"crowd_density_per_m2", d}, {"agents", summary}});
    summaries.push_back(std::move(summary));
  }
  if (!write_json_file(o.out_dir + "/density.json", sweep, error) ||
      !write_file_atomically(o.out_dir + "/density.md", table, error) ||
      !write_density_plot(o.out_dir + "/density.png", o.crowd_density, summaries, agents, error)) {
    return fail(error);
  }
  std::printf("%s\nwritten: %s/{density.json, density.md, density.png, density-*/}\n", table.c_str(),
              o.out_dir.c_str());
  return kExitOk;
}

struct MergeOptions {
  std::vector<std::string> dirs;
  std::string out_dir;
};

int run_merge(const MergeOptions& o) {
  std::vector<nlohmann::json> records;
  std::set<std::pair<std::string, std::string>> seen;
  nlohmann::json config;
  std::string config_yaml_dir;  // the first shard: its config.yaml goes to the merged folder
  std::vector<std::string> agents;
  // Shards without results are collected and named together (a cluster run that lost tasks).
  std::vector<std::string> missing;
  std::set<int> shards_seen;
  int shard_count = 0;  // N of the shards' I/N (0: none sharded)
  for (const std::string& dir : o.dirs) {
    const std::string path = dir + "/results.jsonl";
    std::ifstream in(path);
    if (!in || !std::filesystem::exists(dir + "/summary.json")) {
      missing.push_back(dir + (in ? ": no summary.json (the shard did not finish)" : ": no results.jsonl"));
      continue;
    }
    std::string line;
    int n = 0;
    while (std::getline(in, line)) {
      ++n;
      if (line.empty()) continue;
      nlohmann::json r;
      try {
        r = nlohmann::json::parse(line);
      } catch (const nlohmann::json::exception&) {  // parse errors and numbers out of range
        return fail_merge("" + path + ":" + std::to_string(n) + ": malformed JSON");
      }
      if (!r.contains("agent") || !r.contains("episode") || !r.contains("episode_index")) {
        return fail_merge("" + path + ":" + std::to_string(n) + ": not an eval record");
      }
      if (!seen.insert(
                   std::pair<std::string, std::string>(r["agent"].get<std::string>(), r["episode"].get<std::string>()))
               .second)
        continue;  // shards overlap: keep one
      records.push_back(std::move(r));
    }
    // Shards of one run share everything but the shard.
    nlohmann::json shard_config;
    try {
      std::ifstream summary(dir + "/summary.json");
      shard_config = nlohmann::json::parse(summary).at("config");
    } catch (const std::exception&) {
      return fail_merge("" + dir + "/summary.json: missing or malformed");
    }
    const std::string shard = shard_config.value("shard", "");
    int shard_index = 0, count = 1;
    if (!shard.empty() && parse_shard(shard, shard_index, count)) {
      if (shard_count != 0 && count != shard_count) {
        return fail_merge(dir + " is shard " + shard + ", the others are of " + std::to_string(shard_count) +
                          " shards");
      }
      shard_count = count;
      shards_seen.insert(shard_index);
    }
    shard_config.erase("shard");
    if (config.is_null()) {
      config = shard_config;
      config_yaml_dir = dir;
    } else if (shard_config.value("config_digest", "") != config.value("config_digest", "")) {
      return fail_merge(dir + " ran with another configuration (digest " + shard_config.value("config_digest", "none") +
                        " vs " + config.value("config_digest", "none") + " in " + config_yaml_dir +
                        "; compare their config.yaml)");
    } else if (shard_config != config) {
      return fail_merge("" + dir + " is from a different run (config differs: " + shard_config.dump() + " vs " +
                        config.dump() + ")");
    }
  }
  // Every shard I/N of the run not among those merged, by number (when no folder was
  // missing: those are named already).
  for (int i = 0; i < shard_count && missing.empty(); ++i) {
    if (shards_seen.count(i) == 0)
      missing.push_back("shard " + std::to_string(i) + "/" + std::to_string(shard_count) + " is missing");
  }
  if (!missing.empty()) {
    std::string list;
    for (const std::string& m : missing) list += (list.empty() ? "" : "; ") + m;
    return fail_merge(list + " (rerun them: tools/cluster/eval.sbatch and eval-parallel skip the complete shards)");
  }
  // The order one unsharded run writes: by episode, then agents in the order they ran.
  agents = config.value("agents", agents);
  const size_t expected = config.value("loaded", size_t{0}) * agents.size();
  if (records.size() != expected) {
    return fail_merge("" + std::to_string(records.size()) + " runs, the run has " + std::to_string(expected) +
                      " (a shard missing?)");
  }
  std::sort(records.begin(), records.end(), [&](const nlohmann::json& a, const nlohmann::json& b) {
    const auto ia = a["episode_index"].get<size_t>(), ib = b["episode_index"].get<size_t>();
    if (ia != ib) return ia < ib;
    return std::find(agents.begin(), agents.end(), a["agent"]) < std::find(agents.begin(), agents.end(), b["agent"]);
  });
  std::error_code ec;
  std::filesystem::create_directories(o.out_dir, ec);
  std::string lines, error;
  for (const nlohmann::json& r : records) lines += r.dump() + "\n";
  if (!write_file_atomically(o.out_dir + "/results.jsonl", lines, error)) return fail_merge(error);
  config["shard"] = "";
  std::ifstream config_yaml(config_yaml_dir + "/config.yaml");
  if (!config_yaml) return fail_merge("cannot read " + config_yaml_dir + "/config.yaml");
  if (!write_file_atomically(o.out_dir + "/config.yaml", std::string(std::istreambuf_iterator<char>(config_yaml), {}),
                             error)) {
    return fail_merge(error);
  }
  if (!write_eval_reports(o.out_dir, records, agents, config, error)) return fail_merge(error);
  std::ifstream table(o.out_dir + "/table.md");
  std::printf("%s\n", std::string(std::istreambuf_iterator<char>(table), {}).c_str());
  std::printf("merged %zu records from %zu folders into %s\n", records.size(), o.dirs.size(), o.out_dir.c_str());
  return kExitOk;
}

}  // namespace

void add_eval_commands(CLI::App& app, int& exit_code) {
  auto o = std::make_shared<EvalOptions>();
  CLI::App* eval =
      app.add_subcommand("eval", "AHead vs the reactive and anticipatory baselines and the paper's ablations");
  eval->add_option("--episodes", o->episodes,
                   "builtin | scenarios:DIR|FILE | ha-r2r-de:FILE | r2r:FILE, or a comma-separated list of them")
      ->capture_default_str();
  eval->add_option("--data", o->data_dir, "Data folder")->capture_default_str();
  eval->add_option("--sample", o->sample, "Draw N episodes with the seed (0: all; the paper uses 216)")
      ->capture_default_str();
  eval->add_option("--seed", o->seed, "Seed (sampling, people, noise)")->capture_default_str();
  eval->add_option("--agents", o->agents, "Comma-separated agents, or all")->capture_default_str();
  eval->add_option("--jobs", o->jobs, "Episodes run in parallel")->capture_default_str();
  eval->add_option("--shard", o->shard, "Run only shard I of N (episode index mod N == I), e.g. 0/4");
  eval->add_option("--out", o->out_dir, "Output folder")->capture_default_str();
  eval->add_flag("--no-pictures", o->no_pictures, "Skip the worst-episode pictures");
  eval->add_option("--repeat", o->repeat,
                   "Run each episode N times with different crowd seeds (ids get #1..#N): 8 built-in scenarios "
                   "cannot separate 0.75 from 0.88")
      ->capture_default_str();
  eval->add_option("--crowd-density", o->crowd_density,
                   "A sweep: the same episodes at each background crowd density (people per m^2 of free space; "
                   "Matterport episodes), e.g. 0.02,0.05,0.1: OUT/density-D/ each, OUT/density.{png,json,md}")
      ->delimiter(',');
  eval->add_flag("--people-see-robot", o->people_see_robot, "People avoid the robot (sim.crowd.see_robot=true)");
  eval->add_flag("--no-route-hint", o->no_route_hint,
                 "The paper's zero-shot setting: agents get the instruction, not the route (sim.route_hint=false; "
                 "needs --backend openai or replay:FILE and AHead agents)");
  eval->add_option("--depth-noise", o->depth_noise,
                   "Gaussian depth noise, sigma per metre of depth (sim.depth_noise.stddev_per_m)");
  eval->add_option("--depth-dropout", o->depth_dropout,
                   "Probability that a depth pixel reads no return (sim.depth_noise.dropout_prob)");
  eval->add_option("--odometry-drift", o->odometry_drift,
                   "Odometry drift YAW_RADPS[,SCALE]: heading error per second and distance scale error "
                   "(sim.odometry_drift.*)");
  eval->add_flag("--resume", o->resume,
                 "Skip the run when --out already holds its complete results (the same configuration, shard and "
                 "number of runs): a cluster run that lost tasks is finished by rerunning it");
  add_config_options(eval, o->config);
  add_planner_options(eval, o->config);
  eval->callback([o, &exit_code] { exit_code = o->crowd_density.empty() ? run_eval(*o) : run_density_sweep(*o); });

  auto m = std::make_shared<MergeOptions>();
  CLI::App* merge = app.add_subcommand("eval-merge", "Merge the results of eval shards into one report");
  merge->add_option("dirs", m->dirs, "Shard output folders")->required()->expected(1, -1);
  merge->add_option("--out", m->out_dir, "Output folder")->required();
  merge->callback([m, &exit_code] { exit_code = run_merge(*m); });
}

}  // namespace ahead::cli
