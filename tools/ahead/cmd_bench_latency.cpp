// `ahead bench latency`: the whole controller in real time on the simulated HAL (the
// code path of `ahead robot`: paced SimEpisode, RT setup of the loop thread), episodes
// back to back for a duration. Per stage and for the whole tick: compute time, the
// release-to-command response, wake-up latency, deadline misses, cycle slips; heap
// operations and page faults of the loop thread after each episode's warm-up; optional
// background load threads. A table, --json with the same figures, --plot a PNG.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "firmware_like/sim_episode.hpp"
#include "rt/clock.hpp"
#include "rt/heap_ops.hpp"
#include "rt/latency_histogram.hpp"
#include "rt/rt_setup.hpp"
#include "tools/ahead/bench_common.hpp"
#include "tools/ahead/commands.hpp"
#include "tools/ahead/config_options.hpp"
#include "tools/ahead/episode_report.hpp"
#include "tools/ahead/episode_source.hpp"
#include "tools/ahead/output.hpp"

namespace ahead::cli {
namespace {

constexpr const char* kDefaultScenario = "corridor_oncoming";

struct LatencyBenchOptions {
  OneEpisodeOptions episode;
  double duration_s = 60.0;
  double warmup_s = 2.0;
  int load_threads = 0;
  int cpu = -2;  // -2: the last CPU; -1: no pinning
  int priority = 80;
  std::string json_path;
  std::string plot_path;
  ConfigCliOptions config;
};

// One stage's figures over the whole run (stages of the same name merged across episodes).
struct StageFigures {
  std::string name;
  rt::LatencyHistogram compute;
  uint64_t runs = 0, misses = 0, overruns = 0;
  int64_t budget_ns = 0;
};

struct LatencyFigures {
  std::vector<StageFigures> stages;
  rt::LatencyHistogram tick_compute, tick_response, wakeup;
  uint64_t ticks = 0, cycle_slips = 0, misses = 0, overruns = 0;
  rt::HeapOps heap;
  rt::PageFaults page_faults;
  double measured_s = 0.0;
  int episodes = 0;
  rt::RtSetupReport rt_setup;
};

// Background load: each thread streams over its own 16 MiB (caches, memory bus) and
// computes, never sleeping, SCHED_OTHER like any other process's work.
class LoadThreads {
 public:
  explicit LoadThreads(int count) {
    for (int i = 0; i < count; ++i) {
      threads_.emplace_back([this] {
        try {
          std::vector<uint64_t> buffer(2 << 20, 1);
          uint64_t sum = 0;
          while (!stop_.load(std::memory_order_relaxed)) {
            for (uint64_t& word : buffer) sum = word = sum * 6364136223846793005ULL + word;
          }
          sink_.fetch_add(sum, std::memory_order_relaxed);
        } catch (...) {  // no memory for the load: this thread loads nothing, the bench goes on
          spdlog::warn("a load thread could not allocate its buffer");
        }
      });
    }
  }
  ~LoadThreads() {
    stop_.store(true);
    for (std::thread& t : threads_) t.join();
  }

 private:
  std::vector<std::thread> threads_;
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> sink_{0};
};

void merge_stages(const rt::Executive& exec, LatencyFigures& f) {
  for (size_t i = 0; i < exec.stage_count(); ++i) {
    const rt::StageSpec& spec = exec.stage_spec(i);
    const rt::StageStats& stats = exec.stage_stats(i);
    auto it =
        std::find_if(f.stages.begin(), f.stages.end(), [&](const StageFigures& s) { return s.name == spec.name; });
    if (it == f.stages.end()) {
      f.stages.push_back({spec.name, {}, 0, 0, 0, spec.budget_ns});
      it = f.stages.end() - 1;
    }
    it->compute.merge(stats.time_hist);
    it->runs += stats.runs;
    it->misses += stats.misses;
    it->overruns += stats.overruns;
  }
  f.tick_compute.merge(exec.tick_compute());
  f.tick_response.merge(exec.tick_response());
  f.wakeup.merge(exec.wakeup_latency());
  f.ticks += exec.ticks_run();
  f.cycle_slips += exec.cycle_slips();
  f.misses += exec.total_misses();
  f.overruns += exec.total_overruns();
}

// One episode, paced: warm-up ticks, then the measured ones with the loop thread's heap
// operations and page faults counted. false when it could not be set up.
bool run_one(const sim::Episode& episode, const firmware::EpisodeOptions& options, double warmup_s, double limit_s,
             LatencyFigures& f, std::string& error) {
  firmware::SimEpisode run;
  firmware::EpisodeOptions o = options;
  o.params.sim.episode_limit_s = limit_s + warmup_s;
  if (rt::Status s = run.setup(episode, o, &error); !s) {
    if (error.empty()) error = s.message();
    return false;
  }
  if (rt::Status s = run.start(); !s) {
    error = std::string("the loop did not start: ") + s.message();
    run.finish();
    return false;
  }
  const auto warmup_ticks = static_cast<uint64_t>(std::llround(warmup_s / rt::ns_to_s(o.params.sim.period_ns)));
  bool going = true;
  for (uint64_t t = 0; t < warmup_ticks && going; ++t) going = run.step();
  run.reset_loop_stats();
  const rt::PageFaults faults_before = rt::thread_page_faults();
  const int64_t start_ns = rt::monotonic_now_ns();
  rt::start_counting_heap_ops();
  while (going && run.step()) {
  }
  const rt::HeapOps heap = rt::stop_counting_heap_ops();
  const rt::PageFaults faults_after = rt::thread_page_faults();
  const double measured_s = rt::ns_to_s(rt::monotonic_now_ns() - start_ns);
  f.measured_s += measured_s;
  const firmware::EpisodeOutcome outcome = run.finish();
  f.rt_setup = outcome.rt_setup;
  f.heap.allocations += heap.allocations;
  f.heap.frees += heap.frees;
  f.page_faults.minor += faults_after.minor - faults_before.minor;
  f.page_faults.major += faults_after.major - faults_before.major;
  merge_stages(run.executive(), f);
  ++f.episodes;
  spdlog::info("episode {}: {:.1f} s measured{}", f.episodes, measured_s,
               outcome.metrics.success ? ", reached the goal" : "");
  return true;
}

// misses < 0: not a stage (no budget of its own): "-".
void print_row(const std::string& name, const rt::LatencyHistogram& h, int64_t misses, int64_t budget_ns) {
  const auto us = [](int64_t ns) { return rt::ns_to_us(ns); };
  std::printf("  %-20s %9.0f %9.0f %9.0f %9.0f %9llu %7s %9s\n", name.c_str(), us(h.percentile_ns(0.5)),
              us(h.percentile_ns(0.99)), us(h.percentile_ns(0.999)), us(h.max_ns()),
              static_cast<unsigned long long>(h.count()), misses < 0 ? "-" : std::to_string(misses).c_str(),
              budget_ns > 0 ? std::to_string(budget_ns / 1000).c_str() : "-");
}

// Log-log histograms: x the duration (1 us .. 1 s), y the share of runs per bucket.
bool write_plot(const std::string& path, const LatencyFigures& f, std::string& error) {
  struct Series {
    std::string name;
    const rt::LatencyHistogram* h;
  };
  std::vector<Series> series = {
      {"tick compute", &f.tick_compute}, {"tick response", &f.tick_response}, {"wake-up", &f.wakeup}};
  for (const StageFigures& s : f.stages) series.push_back({s.name, &s.compute});
  const int width = 1000, height = 600, left = 70, right = 200, top = 40, bottom = 50;
  cv::Mat image(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  const double x_min = 0.0, x_max = 6.0, y_min = -6.0, y_max = 0.0;  // log10(us), log10(share)
  const auto px = [&](double lx) {
    return left + static_cast<int>((lx - x_min) / (x_max - x_min) * (width - left - right));
  };
  const auto py = [&](double ly) {
    return top + static_cast<int>((y_max - ly) / (y_max - y_min) * (height - top - bottom));
  };
  cv::rectangle(image, {px(x_min), py(y_max)}, {px(x_max), py(y_min)}, {0, 0, 0}, 1);
  for (int d = 0; d <= 6; ++d) {
    static const char* labels[] = {"1us", "10us", "100us", "1ms", "10ms", "100ms", "1s"};
    cv::line(image, {px(d), py(y_min)}, {px(d), py(y_max)}, {220, 220, 220}, 1);
    cv::putText(image, labels[d], {px(d) - 15, py(y_min) + 20}, cv::FONT_HERSHEY_SIMPLEX, 0.45, {0, 0, 0}, 1,
                cv::LINE_AA);
  }
  for (int d = -6; d <= 0; ++d) {
    cv::line(image, {px(x_min), py(d)}, {px(x_max), py(d)}, {220, 220, 220}, 1);
    cv::putText(image, "1e" + std::to_string(d), {8, py(d) + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.45, {0, 0, 0}, 1,
                cv::LINE_AA);
  }
  cv::putText(image, "ahead bench latency: compute, response and wake-up times (log-log)", {left, 25},
              cv::FONT_HERSHEY_SIMPLEX, 0.6, {0, 0, 0}, 1, cv::LINE_AA);
  const cv::Scalar colors[] = {{0, 0, 0},      {40, 40, 200},  {200, 120, 40}, {60, 160, 60}, {180, 60, 180},
                               {40, 160, 220}, {120, 120, 0},  {0, 120, 240},  {140, 80, 40}, {90, 90, 90},
                               {200, 40, 120}, {40, 200, 200}, {120, 40, 200}, {0, 200, 100}, {160, 160, 160}};
  for (size_t i = 0; i < series.size(); ++i) {
    const rt::LatencyHistogram& h = *series[i].h;
    const cv::Scalar color = colors[i % std::size(colors)];
    if (h.count() == 0) continue;
    // The histogram's buckets are not exposed one by one: walk the quantiles instead and
    // plot the share of runs between neighbouring quantile values as a step curve.
    std::vector<cv::Point> points;
    constexpr int kSteps = 400;
    for (int k = 0; k <= kSteps; ++k) {
      const double q = static_cast<double>(k) / kSteps;
      const int64_t v = std::max<int64_t>(h.percentile_ns(q), 1000);
      // Below one run in count the share is not resolved: the curve ends there, at the max.
      const double share = std::max(1.0 - q, 1.0 / static_cast<double>(h.count()));
      points.emplace_back(px(std::log10(static_cast<double>(v) / 1000.0)), py(std::log10(std::max(share, 1e-6))));
    }
    cv::polylines(image, points, false, color, i < 3 ? 2 : 1, cv::LINE_AA);
    cv::putText(image, series[i].name, {width - right + 10, top + 18 * static_cast<int>(i)}, cv::FONT_HERSHEY_SIMPLEX,
                0.45, color, 1, cv::LINE_AA);
  }
  cv::putText(image, "y: share of runs longer than x (complementary CDF)", {left, height - 10},
              cv::FONT_HERSHEY_SIMPLEX, 0.45, {0, 0, 0}, 1, cv::LINE_AA);
  if (!cv::imwrite(path, image)) {
    error = "cannot write " + path;
    return false;
  }
  return true;
}

nlohmann::json figures_json(const LatencyFigures& f, const LatencyBenchOptions& o, const rt::KernelInfo& kernel,
                            const std::string& episode_id, const firmware::Parameters& params) {
  nlohmann::json stages = nlohmann::json::object();
  for (const StageFigures& s : f.stages) {
    nlohmann::json j = latency_json(s.compute);
    j["runs"] = s.runs;
    j["misses"] = s.misses;
    j["overruns"] = s.overruns;
    j["budget_us"] = rt::ns_to_us(s.budget_ns);
    stages[s.name] = j;
  }
  return {{"episode", episode_id},
          {"agent", o.episode.agent},
          {"pra", params.pra_selection.kind == planning::PraKind::kLearned ? "learned" : "analytic"},
          {"seed", o.episode.seed},
          {"duration_s", f.measured_s},
          {"episodes", f.episodes},
          {"warmup_s", o.warmup_s},
          {"load_threads", o.load_threads},
          {"ticks", f.ticks},
          {"cycle_slips", f.cycle_slips},
          {"deadline_misses", f.misses},
          {"stage_overruns", f.overruns},
          {"tick_compute_us", latency_json(f.tick_compute)},
          {"tick_response_us", latency_json(f.tick_response)},
          {"wakeup_latency_us", latency_json(f.wakeup)},
          {"stages_us", stages},
          {"loop_thread",
           {{"allocations", f.heap.allocations},
            {"frees", f.heap.frees},
            {"allocation_counting", rt::allocation_counting_supported()},
            {"minor_page_faults", f.page_faults.minor},
            {"major_page_faults", f.page_faults.major}}},
          {"rt_setup",
           {{"memory_lock", rt_step_json(f.rt_setup.memory_lock)},
            {"stack_prefault", rt_step_json(f.rt_setup.stack_prefault)},
            {"heap_prefault", rt_step_json(f.rt_setup.heap_prefault)},
            {"fifo_scheduling", rt_step_json(f.rt_setup.fifo_scheduling)},
            {"cpu_affinity", rt_step_json(f.rt_setup.cpu_affinity)}}},
          {"kernel", {{"release", kernel.release.c_str()}, {"preempt_rt", kernel.preempt_rt}}},
          {"cpus", std::thread::hardware_concurrency()}};
}

int run_bench_latency(LatencyBenchOptions o) {
  const auto fail = [](const std::string& message) {
    std::fprintf(stderr, "ahead bench latency: %s\n", message.c_str());
    return kExitBadInput;
  };
  if (o.duration_s <= 0 || o.warmup_s < 0) return fail("--duration-s must be positive and --warmup-s not negative");
  if (o.episode.scenario.empty() && o.episode.episodes.empty()) o.episode.scenario = kDefaultScenario;
  std::string error;
  firmware::EpisodeOptions options;
  if (!load_cli_parameters(o.config, {}, options.params, error)) return fail(error);
  if (const std::string why = zero_shot_error(options.params, {o.episode.agent}); !why.empty()) return fail(why);
  sim::Episode episode;
  if (!load_one_episode(o.episode, options.params, episode, error)) return fail(error);
  episode.time_limit_s = 0.0;  // the bench sets each episode's length (--duration-s), not the file
  if (!o.plot_path.empty() && !std::filesystem::is_directory(std::filesystem::absolute(o.plot_path).parent_path()))
    return fail("the folder of --plot " + o.plot_path + " does not exist");

  rt::RtSetupRequest rt_request;
  rt_request.fifo_priority = o.priority;
  const int cpus = static_cast<int>(std::thread::hardware_concurrency());
  rt_request.cpu = o.cpu == -2 ? cpus - 1 : o.cpu;
  if (rt_request.cpu >= cpus)
    return fail("--cpu " + std::to_string(rt_request.cpu) + ": this machine has " + std::to_string(cpus) + " CPUs");
  options.agent = o.episode.agent;
  options.seed = o.episode.seed;
  options.paced_real_time = true;
  options.rt_setup = &rt_request;
  options.interrupt = &g_signal;
  install_stop_signals();

  const rt::KernelInfo kernel = rt::read_kernel_info();
  std::printf("AHead latency bench: %s, agent %s, %.0f s in real time (%.1f s warm-up per episode), %d load threads\n",
              episode.id.c_str(), o.episode.agent.c_str(), o.duration_s, o.warmup_s, o.load_threads);
  LatencyFigures f;
  {
    const LoadThreads load(o.load_threads);
    double left_s = o.duration_s;
    const double period_s = rt::ns_to_s(options.params.sim.period_ns);
    while (left_s >= period_s && g_signal.load() == 0) {
      const double before_s = f.measured_s;
      if (!run_one(episode, options, o.warmup_s, left_s, f, error)) {
        std::fprintf(stderr, "ahead bench latency: %s\n", error.c_str());
        return kExitFailure;
      }
      if (f.measured_s - before_s < period_s) break;  // the episode ends within its warm-up: nothing to measure
      left_s = o.duration_s - f.measured_s;
    }
  }
  if (f.ticks == 0) return fail("nothing measured: the episode ends within the warm-up (--warmup-s)");

  std::printf("  kernel %s (%s), %d CPUs; loop thread:\n", kernel.release.c_str(),
              kernel.preempt_rt ? "PREEMPT_RT" : "not PREEMPT_RT", cpus);
  print_rt_step("mlockall", f.rt_setup.memory_lock);
  print_rt_step("heap prefault", f.rt_setup.heap_prefault);
  print_rt_step("SCHED_FIFO", f.rt_setup.fifo_scheduling);
  print_rt_step("CPU affinity", f.rt_setup.cpu_affinity);
  std::printf(
      "  %d episodes, %.1f s measured, %llu ticks, %llu cycle slips, %llu deadline misses, %llu results "
      "dropped or reused\n",
      f.episodes, f.measured_s, static_cast<unsigned long long>(f.ticks),
      static_cast<unsigned long long>(f.cycle_slips), static_cast<unsigned long long>(f.misses),
      static_cast<unsigned long long>(f.overruns));
  std::printf("\n  %-20s %9s %9s %9s %9s %9s %7s %9s   (us)\n", "", "p50", "p99", "p99.9", "max", "runs", "misses",
              "budget");
  print_row("tick compute", f.tick_compute, -1, 0);
  print_row("tick response", f.tick_response, -1, 0);
  print_row("wake-up latency", f.wakeup, -1, 0);
  for (const StageFigures& s : f.stages) {
    print_row("  " + s.name, s.compute, static_cast<int64_t>(s.misses), s.budget_ns);
  }
  std::printf(
      "\n  tick compute: the controller's stages (not the simulator's sim, sim_camera); tick response:\n"
      "  release to the base command (wake-up + every stage); misses: over budget on CLOCK_MONOTONIC\n");
  if (rt::allocation_counting_supported()) {
    std::printf("  loop thread after warm-up: %llu heap allocations, %llu frees, %ld minor / %ld major page faults\n",
                static_cast<unsigned long long>(f.heap.allocations), static_cast<unsigned long long>(f.heap.frees),
                f.page_faults.minor, f.page_faults.major);
  } else {
    std::printf(
        "  loop thread after warm-up: heap operations not counted (sanitizer build), %ld minor / %ld major "
        "page faults\n",
        f.page_faults.minor, f.page_faults.major);
  }
  if (!o.plot_path.empty()) {
    if (!write_plot(o.plot_path, f, error)) {
      std::fprintf(stderr, "ahead bench latency: %s\n", error.c_str());
      return kExitFailure;
    }
    std::printf("  plot: %s\n", o.plot_path.c_str());
  }
  const int code = write_bench_json(o.json_path, "latency", figures_json(f, o, kernel, episode.id, options.params));
  if (code != kExitOk) return code;
  return g_signal.load() != 0 ? 128 + g_signal.load() : kExitOk;
}

}  // namespace

void add_latency_bench_command(CLI::App& bench, int& exit_code) {
  auto o = std::make_shared<LatencyBenchOptions>();
  CLI::App* cmd = bench.add_subcommand(
      "latency",
      "The whole controller in real time on the simulated HAL (as `ahead robot` runs it): per-stage and whole-tick "
      "compute time, response, wake-up latency, misses, slips, the loop thread's allocations and page faults");
  add_one_episode_options(cmd, o->episode, "ahead");
  cmd->add_option("--duration-s", o->duration_s, "Seconds measured (episodes back to back)")->capture_default_str();
  cmd->add_option("--warmup-s", o->warmup_s, "Seconds at the start of each episode left out")->capture_default_str();
  cmd->add_option("--load-threads", o->load_threads, "Background threads that load the CPUs and memory meanwhile")
      ->capture_default_str()
      ->check(CLI::Range(0, 64));
  cmd->add_option("--cpu", o->cpu, "Pin the loop thread to this CPU (-1: no pinning; default: the last CPU)")
      ->check(CLI::Range(-1, 1023));
  cmd->add_option("--priority", o->priority, "SCHED_FIFO priority of the loop thread (0: none)")
      ->capture_default_str()
      ->check(CLI::Range(0, 99));
  cmd->add_option("--json", o->json_path, "Also write the figures as JSON");
  cmd->add_option("--plot", o->plot_path, "Write the distributions as a PNG (log scales)");
  add_config_options(cmd, o->config);
  add_planner_options(cmd, o->config);
  cmd->callback([o, &exit_code] { exit_code = run_bench_latency(*o); });
}

}  // namespace ahead::cli
