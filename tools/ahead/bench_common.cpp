#include "tools/ahead/bench_common.hpp"

#include <cmath>
#include <cstdio>

#include <spdlog/spdlog.h>

#include "rt/time.hpp"
#include "tools/ahead/output.hpp"

namespace ahead::cli {

void add_bench_episode_options(CLI::App* cmd, BenchEpisodeOptions& o, int default_sample) {
  o.sample = default_sample;
  cmd->add_option("--episodes", o.episodes,
                  "builtin | scenarios:DIR|FILE | ha-r2r-de:FILE | r2r:FILE, or a comma-separated list (default: "
                  "HA_val_seen.json if the data folder exists, else builtin)");
  cmd->add_option("--data", o.data_dir, "Data folder")->capture_default_str();
  cmd->add_option("--sample", o.sample, "Episodes drawn with the seed (0: all)")->capture_default_str();
  cmd->add_option("--seed", o.seed, "Seed")->capture_default_str();
  cmd->add_option("--json", o.json_path, "Also write the results as JSON");
  add_config_options(cmd, o.config);
}

bool load_bench_episodes(const BenchEpisodeOptions& o, const char* command, EpisodeSet& set,
                         firmware::Parameters& params) {
  std::string spec = o.episodes;
  if (spec.empty()) spec = data_available(o.data_dir) ? "ha-r2r-de:HA_val_seen.json" : "builtin";
  std::string error;
  if (!load_cli_parameters(o.config, {}, params, error)) {
    std::fprintf(stderr, "ahead bench %s: %s\n", command, error.c_str());
    return false;
  }
  // The benches drive with the route follower, which needs the route.
  if (const std::string why = zero_shot_error(params, {"route-follower"}); !why.empty()) {
    std::fprintf(stderr, "ahead bench %s: %s\n", command, why.c_str());
    return false;
  }
  if (!load_episode_set(spec, o.data_dir, -1, set, error, params.mp3d, scenario_check(params))) {
    std::fprintf(stderr, "ahead bench %s: %s\n", command, error.c_str());
    return false;
  }
  sample_episodes(set, o.sample, o.seed);
  if (set.episodes.empty()) {
    std::fprintf(stderr, "ahead bench %s: no episodes (%d excluded)\n", command, set.excluded);
    return false;
  }
  return true;
}

void report_progress(size_t done, size_t total) {
  if (total >= 10 && done % (total / 10) == 0) spdlog::info("{} / {} episodes", done, total);
}

nlohmann::json rt_step_json(const rt::RtSetupStep& step) {
  return {{"requested", step.requested}, {"took_effect", step.took_effect}, {"detail", step.detail.c_str()}};
}

void print_rt_step(const char* name, const rt::RtSetupStep& step) {
  const char* state = !step.requested ? "off" : step.took_effect ? "yes" : "NO";
  std::printf("  %-16s %-4s %s\n", name, state, step.detail.c_str());
}

nlohmann::json latency_json(const rt::LatencyHistogram& h) {
  return {{"p50", rt::ns_to_us(h.percentile_ns(0.50))},   {"p99", rt::ns_to_us(h.percentile_ns(0.99))},
          {"p999", rt::ns_to_us(h.percentile_ns(0.999))}, {"max", rt::ns_to_us(h.max_ns())},
          {"mean", h.mean_ns() / rt::kNsPerUs},           {"count", h.count()}};
}

void print_latency_row(const std::string& name, const rt::LatencyHistogram& h) {
  std::printf("  %-22s %9.1f %9.1f %9.1f %9.1f %9llu\n", name.c_str(), rt::ns_to_us(h.percentile_ns(0.5)),
              rt::ns_to_us(h.percentile_ns(0.99)), rt::ns_to_us(h.percentile_ns(0.999)), rt::ns_to_us(h.max_ns()),
              static_cast<unsigned long long>(h.count()));
}

int write_bench_json(const std::string& path, const char* command, const nlohmann::json& j) {
  if (path.empty()) return kExitOk;
  std::string error;
  if (!write_json_file(path, j, error)) {
    std::fprintf(stderr, "ahead bench %s: %s\n", command, error.c_str());
    return kExitFailure;
  }
  return kExitOk;
}

bool run_recording_truth(const sim::Episode& episode, uint64_t seed, const firmware::Parameters& params,
                         const std::function<void(size_t tick, const firmware::SimEpisode& run)>& sample,
                         PeopleTruth& truth) {
  firmware::SimEpisode run;
  firmware::EpisodeOptions options;
  options.seed = seed;
  options.perception = true;
  options.params = params;
  if (!run.setup(episode, options)) return false;
  truth.period_s = static_cast<double>(params.sim.period_ns) * 1e-9;
  truth.person_radius_m = params.person_radius_m;
  truth.positions.clear();
  if (!run.start()) return false;
  for (size_t tick = 0; run.step(); ++tick) {
    truth.positions.push_back(by_slot(run.world(), &sim::PersonState::position_m));
    sample(tick, run);
  }
  run.finish();
  return true;
}

std::vector<hal::Point2> by_slot(const sim::SimWorld& world, hal::Point2 sim::PersonState::*field) {
  std::vector<hal::Point2> out(world.crowd().capacity(), hal::Point2{std::nan(""), std::nan("")});
  for (const sim::PersonState& p : world.people()) out[p.id] = p.*field;
  return out;
}

std::vector<bool> people_in_sight(const sim::SimWorld& world, double max_range_m) {
  const hal::Pose2D robot = world.robot_pose();
  const hal::Point2 origin{robot.x_m, robot.y_m};
  std::vector<bool> in_sight(world.crowd().capacity(), false);
  for (const sim::PersonState& p : world.people()) {
    const hal::Point2 d = p.position_m - origin;
    const double distance = norm(d);
    in_sight[p.id] =
        distance < max_range_m && (distance < 1e-6 || !world.map().raycast(origin, normalized(d), distance).hit);
  }
  return in_sight;
}

}  // namespace ahead::cli
