// `ahead bench ...`: measurement tools. bench executive: cyclictest-style latency of the
// periodic executive on the real clock.
#include <algorithm>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include "firmware_like/executive_bench.hpp"
#include "planning/route_follower.hpp"
#include "rt/clock.hpp"
#include "rt/time.hpp"
#include "sim_hal/sim_world.hpp"
#include "tools/ahead/bench_common.hpp"
#include "tools/ahead/commands.hpp"
#include "tools/ahead/episode_source.hpp"
#include "tools/ahead/output.hpp"

namespace ahead::cli {
namespace {

void print_row(const char* name, const rt::LatencyHistogram& h) {
  std::printf("  %-16s %9.1f %9.1f %9.1f %9.1f %9.1f\n", name, rt::ns_to_us(h.min_ns()),
              rt::ns_to_us(h.percentile_ns(0.50)), rt::ns_to_us(h.percentile_ns(0.99)),
              rt::ns_to_us(h.percentile_ns(0.999)), rt::ns_to_us(h.max_ns()));
}

struct ExecutiveOptions {
  double period_ms = 1.0;
  uint64_t ticks = 2000;
  double load_us = 100.0;
  double budget_us = 0.0;
  int priority = 80;
  int cpu = -1;
  bool no_mlock = false;
  std::string json_path;
};

int run_bench_executive(const ExecutiveOptions& o) {
  if (o.period_ms <= 0.0 || o.ticks == 0 || o.load_us < 0.0) {
    std::fprintf(stderr, "ahead bench executive: --period-ms and --ticks must be positive, --load-us >= 0\n");
    return kExitBadInput;
  }
  firmware::ExecutiveBenchConfig config;
  config.period_ns = rt::ms_to_ns(o.period_ms);
  config.ticks = o.ticks;
  config.load_ns = rt::us_to_ns(o.load_us);
  config.budget_ns = rt::us_to_ns(o.budget_us);
  config.rt.fifo_priority = o.priority;
  config.rt.cpu = o.cpu;
  config.rt.lock_memory = !o.no_mlock;
  if (o.ticks > 10'000 && o.period_ms * static_cast<double>(o.ticks) > 10'000.0) {
    spdlog::info("running {} ticks of {:.3f} ms ({:.0f} s)...", o.ticks, o.period_ms,
                 o.period_ms * static_cast<double>(o.ticks) / 1000.0);
  }
  const firmware::ExecutiveBenchReport r = firmware::run_executive_bench(config);
  if (r.error) {
    std::fprintf(stderr, "ahead bench executive: %s\n", r.error);
    return kExitBadInput;  // the executive refused the period or the stage
  }

  std::printf("AHead executive bench: period %.3f ms, %llu ticks, synthetic load %.1f us, budget %.1f us\n",
              o.period_ms, static_cast<unsigned long long>(r.ticks), o.load_us, rt::ns_to_us(r.config.budget_ns));
  std::printf("kernel: %s %s -> %s\n", r.kernel.release.c_str(), r.kernel.version.c_str(),
              r.kernel.preempt_rt ? "PREEMPT_RT" : "not PREEMPT_RT");
  std::printf("rt setup:\n");
  print_rt_step("mlockall", r.rt_setup.memory_lock);
  print_rt_step("stack prefault", r.rt_setup.stack_prefault);
  print_rt_step("heap prefault", r.rt_setup.heap_prefault);
  print_rt_step("SCHED_FIFO", r.rt_setup.fifo_scheduling);
  print_rt_step("CPU affinity", r.rt_setup.cpu_affinity);
  std::printf("\n  %-16s %9s %9s %9s %9s %9s   (us)\n", "", "min", "p50", "p99", "p99.9", "max");
  print_row("wake-up latency", r.wakeup_latency);
  print_row("stage time", r.stage_time);
  std::printf("\n  stage misses: %llu of %llu runs; cycle slips: %llu; wall %.2f s\n",
              static_cast<unsigned long long>(r.misses), static_cast<unsigned long long>(r.ticks),
              static_cast<unsigned long long>(r.cycle_slips), r.wall_s);

  if (!o.json_path.empty()) {
    const nlohmann::json j = {
        {"period_ms", o.period_ms},
        {"load_us", o.load_us},
        {"budget_us", rt::ns_to_us(r.config.budget_ns)},
        {"ticks", r.ticks},
        {"misses", r.misses},
        {"cycle_slips", r.cycle_slips},
        {"wall_s", r.wall_s},
        {"wakeup_latency_us", latency_json(r.wakeup_latency)},
        {"stage_time_us", latency_json(r.stage_time)},
        {"rt_setup",
         {{"memory_lock", rt_step_json(r.rt_setup.memory_lock)},
          {"stack_prefault", rt_step_json(r.rt_setup.stack_prefault)},
          {"heap_prefault", rt_step_json(r.rt_setup.heap_prefault)},
          {"fifo_scheduling", rt_step_json(r.rt_setup.fifo_scheduling)},
          {"cpu_affinity", rt_step_json(r.rt_setup.cpu_affinity)},
          {"all_took_effect", r.rt_setup.all_requested_took_effect()}}},
        {"kernel",
         {{"release", r.kernel.release.c_str()},
          {"version", r.kernel.version.c_str()},
          {"preempt_rt", r.kernel.preempt_rt}}},
    };
    std::string error;
    if (!write_json_file(o.json_path, j, error)) {
      std::fprintf(stderr, "ahead bench executive: %s\n", error.c_str());
      return kExitFailure;
    }
  }
  return kExitOk;
}

struct SimBenchOptions {
  std::string episodes = "builtin";
  std::string data_dir = default_data_dir();
  int index = -1;
  int renders = 500;
  double sim_seconds = 60.0;
  std::string json_path;
  ConfigCliOptions config;
};

// The world or the simulated HAL refused a call: nothing to measure.
int fail_sim(const std::string& message) {
  std::fprintf(stderr, "ahead bench sim: %s\n", message.c_str());
  return kExitFailure;
}

// The world whose episode has the most people (the heaviest case), plus data statistics.
int run_bench_sim(const SimBenchOptions& o) {
  EpisodeSet set;
  std::string error;
  firmware::Parameters params;
  if (!load_cli_parameters(o.config, {}, params, error) ||
      !load_episode_set(o.episodes, o.data_dir, o.index, set, error, params.mp3d, scenario_check(params))) {
    std::fprintf(stderr, "ahead bench sim: %s\n", error.c_str());
    return kExitBadInput;
  }
  if (set.episodes.empty()) {
    std::fprintf(stderr, "ahead bench sim: no episode to run (%d excluded)\n", set.excluded);
    return kExitBadInput;
  }
  const sim::SimConfig& config = params.sim;
  // Statistics of the episode worlds: free area and people (annotated + background).
  std::vector<double> areas, people;
  size_t heaviest = 0;
  {
    sim::SimWorld probe;
    for (size_t i = 0; i < set.episodes.size(); ++i) {
      if (rt::Status s = probe.configure(config, set.episodes[i], 1); !s)
        return fail_sim(set.episodes[i].id + ": " + s.message());
      areas.push_back(set.episodes[i].map->free_area_m2());
      people.push_back(static_cast<double>(probe.people().size()));
      if (people.back() > people[heaviest]) heaviest = i;
    }
  }
  auto mean = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return v.empty() ? 0.0 : s / static_cast<double>(v.size());
  };
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0.0 : v[v.size() / 2];
  };
  const sim::Episode& episode = set.episodes[heaviest];

  // 1. Panorama renders while the world moves.
  sim::SimWorld world;
  if (rt::Status s = world.configure(config, episode, 1); !s) return fail_sim(s.message());
  hal::PanoramaFrame frame;
  frame.allocate(config.camera);
  rt::LatencyHistogram render_time, step_time;
  for (int i = 0; i < o.renders; ++i) {
    world.step();
    world.step();  // one camera period
    const int64_t t0 = rt::monotonic_now_ns();
    if (rt::Status s = world.read_panorama(frame); !s) return fail_sim(std::string("panorama: ") + s.message());
    render_time.record(rt::monotonic_now_ns() - t0);
  }

  // 2. Simulated seconds with the route follower driving: world steps + camera at its rate.
  if (rt::Status s = world.configure(config, episode, 2); !s) return fail_sim(s.message());
  planning::RouteFollower follower;
  follower.reset(world.mission());
  if (rt::Status s = world.enable(); !s) return fail_sim(s.message());
  const int64_t steps = static_cast<int64_t>(o.sim_seconds * 1e9 / static_cast<double>(config.period_ns));
  const int64_t wall0 = rt::monotonic_now_ns();
  double simulated_s = 0.0;
  for (int64_t i = 0; i < steps; ++i) {
    if (world.done()) {  // restart to keep the people count constant
      simulated_s += world.time_s();
      if (rt::Status s = world.configure(config, episode, 3 + static_cast<uint64_t>(i)); !s)
        return fail_sim(s.message());
      follower.reset(world.mission());
      if (rt::Status s = world.enable(); !s) return fail_sim(s.message());
    }
    const int64_t t0 = rt::monotonic_now_ns();
    world.step();
    step_time.record(rt::monotonic_now_ns() - t0);
    // The camera renders at its own rate: "no new panorama" on the steps in between.
    if (rt::Status s = world.read_panorama(frame); !s && s.code() != rt::StatusCode::kUnavailable) {
      return fail_sim(std::string("panorama: ") + s.message());
    }
    hal::OdometrySample odometry;
    rt::Status s = world.read_odometry(odometry);
    if (s) s = world.send_velocity(follower.step(odometry));
    if (!s) return fail_sim(std::string("base: ") + s.message());
  }
  simulated_s += world.time_s();
  const double wall_s = rt::ns_to_s(rt::monotonic_now_ns() - wall0);
  const double speed = simulated_s / wall_s;

  std::printf("AHead simulator bench: %s, episode %s (%zu people, %.0f m^2 free), camera %d x %dx%d at %.0f Hz\n",
              o.episodes.c_str(), episode.id.c_str(), world.people().size(), episode.map->free_area_m2(),
              config.camera.views, config.camera.width_px, config.camera.height_px,
              1e9 / static_cast<double>(config.camera_period_ns));
  std::printf(
      "  episodes: %d records, %zu loaded, %d excluded; free area mean %.0f m^2 (median %.0f); "
      "people per episode mean %.1f (median %.0f)\n",
      set.records, set.episodes.size(), set.excluded, mean(areas), median(areas), mean(people), median(people));
  std::printf("\n  %-22s %9s %9s %9s %9s %9s   (us)\n", "", "p50", "p99", "p99.9", "max", "count");
  print_latency_row("panorama render", render_time);
  print_latency_row("world step (no render)", step_time);
  std::printf("\n  %.1f simulated s in %.3f s wall: %.0fx real time on one core\n", simulated_s, wall_s, speed);

  if (!o.json_path.empty()) {
    const nlohmann::json j = {
        {"episodes", o.episodes},
        {"episode", episode.id},
        {"people", world.people().size()},
        {"records", set.records},
        {"loaded", set.episodes.size()},
        {"excluded", set.excluded},
        {"free_area_m2_mean", mean(areas)},
        {"people_per_episode_mean", mean(people)},
        {"panorama_render_us", latency_json(render_time)},
        {"world_step_us", latency_json(step_time)},
        {"sim_s_per_wall_s", speed},
    };
    if (!write_json_file(o.json_path, j, error)) {
      std::fprintf(stderr, "ahead bench sim: %s\n", error.c_str());
      return kExitFailure;
    }
  }
  return kExitOk;
}

}  // namespace

void add_bench_commands(CLI::App& app, int& exit_code) {
  CLI::App* bench = app.add_subcommand("bench", "Measurement tools (latency, throughput, quality)");
  bench->require_subcommand(1);

  auto options = std::make_shared<ExecutiveOptions>();
  CLI::App* exec = bench->add_subcommand(
      "executive", "Wake-up latency and stage time of the periodic executive on the real clock (cyclictest-style)");
  exec->add_option("--period-ms", options->period_ms, "Tick period in ms")->capture_default_str();
  exec->add_option("--ticks", options->ticks, "Number of ticks")->capture_default_str();
  exec->add_option("--load-us", options->load_us, "Synthetic work per tick in us")->capture_default_str();
  exec->add_option("--budget-us", options->budget_us, "Stage budget in us (0: half the period)")->capture_default_str();
  exec->add_option("--priority", options->priority, "SCHED_FIFO priority (0: do not change)")
      ->capture_default_str()
      ->check(CLI::Range(0, 99));
  exec->add_option("--cpu", options->cpu, "Pin the loop to this CPU (-1: no pinning)")->capture_default_str();
  exec->add_flag("--no-mlock", options->no_mlock, "Do not lock memory");
  exec->add_option("--json", options->json_path, "Also write the results as JSON to this file");
  exec->callback([options, &exit_code] { exit_code = run_bench_executive(*options); });

  auto sim_options = std::make_shared<SimBenchOptions>();
  CLI::App* simb =
      bench->add_subcommand("sim", "Panorama render time, world step time and simulated seconds per wall second");
  simb->add_option("--episodes", sim_options->episodes, "builtin | scenarios:DIR|FILE | ha-r2r-de:FILE | r2r:FILE")
      ->capture_default_str();
  simb->add_option("--data", sim_options->data_dir, "Data folder")->capture_default_str();
  simb->add_option("--index", sim_options->index, "Only this record (default: all; the most populated is benched)");
  simb->add_option("--renders", sim_options->renders, "Panoramas to time")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  simb->add_option("--sim-seconds", sim_options->sim_seconds, "Simulated seconds to time")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  simb->add_option("--json", sim_options->json_path, "Also write the results as JSON");
  add_config_options(simb, sim_options->config);
  simb->callback([sim_options, &exit_code] { exit_code = run_bench_sim(*sim_options); });

  add_perception_bench_commands(*bench, exit_code);
  add_latency_bench_command(*bench, exit_code);
  add_planning_bench_commands(*bench, exit_code);
}

}  // namespace ahead::cli
