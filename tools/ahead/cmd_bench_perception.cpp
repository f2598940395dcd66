// `ahead bench perception | forecast | waypoints`: the perception stages' latency, the
// forecast against the simulator's true future, and the waypoint predictor's candidate
// recall along the HA-R2R-DE routes.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "firmware_like/sim_episode.hpp"
#include "firmware_like/task_table.hpp"
#include "perception/depth_scan.hpp"
#include "perception/waypoint_predictor.hpp"
#include "rt/clock.hpp"
#include "rt/latency_histogram.hpp"
#include "sim_hal/sim_world.hpp"
#include "tools/ahead/bench_common.hpp"
#include "tools/ahead/commands.hpp"
#include "tools/ahead/output.hpp"

namespace ahead::cli {
namespace {

// --- bench perception -------------------------------------------------------------

int run_bench_perception(const BenchEpisodeOptions& o) {
  EpisodeSet set;
  firmware::Parameters params;
  if (!load_bench_episodes(o, "perception", set, params)) return kExitBadInput;
  const std::vector<std::string> stages = {"sense", "scan", "waypoints", "tracking", "forecast", "mapping"};
  std::vector<rt::LatencyHistogram> hist(stages.size());
  rt::LatencyHistogram group;
  uint64_t invalid = 0, frames = 0, misses = 0;
  double sim_s = 0, wall_s = 0;
  // Measure like the robot runs: SCHED_FIFO, locked memory, the loop pinned to the last
  // CPU; the mapping thread runs beside it and never makes the loop wait.
  rt::RtSetupRequest rt_request;
  rt_request.cpu = static_cast<int>(std::thread::hardware_concurrency()) - 1;
  rt::RtSetupReport rt_report;
  for (size_t e = 0; e < set.episodes.size(); ++e) {
    firmware::SimEpisode episode;
    firmware::EpisodeOptions options;
    options.seed = o.seed + e;
    options.params = params;
    options.perception = true;
    options.worker_timing = rt::TimingMode::kRealTime;
    options.rt_setup = &rt_request;
    if (!episode.setup(set.episodes[e], options)) continue;
    const firmware::EpisodeOutcome out = episode.run();
    rt_report = out.rt_setup;
    const rt::Executive& exec = episode.executive();
    for (size_t i = 0; i < exec.stage_count(); ++i) {
      const auto it = std::find(stages.begin(), stages.end(), exec.stage_spec(i).name);
      if (it != stages.end()) hist[static_cast<size_t>(it - stages.begin())].merge(exec.stage_stats(i).time_hist);
    }
    group.merge(exec.group_compute());
    invalid += out.perception.invalid_pixels;
    frames += out.perception.frames;
    misses += out.deadline_misses;
    sim_s += out.metrics.time_s;
    wall_s += out.wall_s;
    report_progress(e + 1, set.episodes.size());
  }
  std::printf(
      "AHead perception bench: %s, %zu episodes, %llu frames, one core (simulated clock, monotonic stage timer)\n",
      set.spec.c_str(), set.episodes.size(), static_cast<unsigned long long>(frames));
  std::printf("  loop thread: SCHED_FIFO %s, mlockall %s, pinned to CPU %d %s\n",
              rt_report.fifo_scheduling.took_effect ? "yes" : "no", rt_report.memory_lock.took_effect ? "yes" : "no",
              rt_request.cpu, rt_report.cpu_affinity.took_effect ? "yes" : "no");
  std::printf("\n  %-22s %9s %9s %9s %9s %9s   (us)\n", "stage", "p50", "p99", "p99.9", "max", "runs");
  for (size_t i = 0; i < stages.size(); ++i) print_latency_row(stages[i], hist[i]);
  print_latency_row("perception per tick", group);
  std::printf("\n  budget: perception + forecast <= 6000 us per tick; worst case measured %.0f us (%s)\n",
              rt::ns_to_us(group.max_ns()), group.max_ns() <= 6'000'000 ? "within" : "OVER");
  std::printf("  %.0f simulated s in %.1f s wall (%.0fx real time, sim + perception + route follower)\n", sim_s, wall_s,
              wall_s > 0 ? sim_s / wall_s : 0.0);
  nlohmann::json j = {{"episodes", set.episodes.size()},
                      {"frames", frames},
                      {"invalid_pixels", invalid},
                      {"deadline_misses", misses},
                      {"sim_s_per_wall_s", wall_s > 0 ? sim_s / wall_s : 0.0},
                      {"perception_per_tick_us", latency_json(group)}};
  for (size_t i = 0; i < stages.size(); ++i) j["stages_us"][stages[i]] = latency_json(hist[i]);
  return write_bench_json(o.json_path, "perception", j);
}

// --- bench forecast ------------------------------------------------------------------

// Scores of cells against the truth, in 100 bins, for precision-recall curves.
struct ScoreHistogram {
  std::array<uint64_t, 101> positive{}, negative{};
  void add(float score, bool truth) {
    const size_t bin = static_cast<size_t>(std::clamp(score, 0.0f, 1.0f) * 100.0f);
    (truth ? positive : negative)[bin]++;
  }
  // Average precision: precision at each recall step, thresholds from high to low.
  double average_precision() const {
    uint64_t total_pos = 0;
    for (uint64_t p : positive) total_pos += p;
    if (total_pos == 0) return 0.0;
    double ap = 0.0, tp = 0, fp = 0, last_recall = 0.0;
    for (int b = 100; b >= 1; --b) {  // bin 0 (score < 0.01) is "not predicted"
      tp += static_cast<double>(positive[static_cast<size_t>(b)]);
      fp += static_cast<double>(negative[static_cast<size_t>(b)]);
      if (tp + fp == 0) continue;
      const double recall = tp / static_cast<double>(total_pos), precision = tp / (tp + fp);
      ap += (recall - last_recall) * precision;
      last_recall = recall;
    }
    return ap;
  }
};

struct ForecastTotals {
  std::array<double, kSogmSteps> iou_sum{};
  std::array<uint64_t, kSogmSteps> iou_count{};
  ScoreHistogram at_1s, at_2s;
  ScoreHistogram visible_1s, visible_2s;  // truth: only people in line of sight at forecast time
  double ade_sum = 0, fde_sum = 0, fde48_sum = 0;
  double oracle_ade_sum = 0, oracle_fde_sum = 0;  // CV from the true position and velocity
  uint64_t trajectories = 0, trajectories48 = 0;
};

void evaluate_episode(const sim::Episode& episode, uint64_t seed, const firmware::Parameters& params,
                      ForecastTotals& totals) {
  struct Snapshot {
    size_t tick;
    std::unique_ptr<perception::Sogm> sogm;
    perception::TrackSet tracks;
    std::vector<bool> visible;          // per person, line of sight within 8 m at the snapshot
    std::vector<hal::Point2> velocity;  // per person, true velocity at the snapshot
  };
  std::vector<Snapshot> snapshots;
  PeopleTruth recorded;
  auto sample = [&](size_t tick, const firmware::SimEpisode& run) {
    // Right after a perception update (the perception phase), every 0.5 s.
    const size_t snapshot_every = recorded.tick_after(0, 0.5);
    if (tick % snapshot_every != firmware::kPerceptionPhase || tick <= 20) return;
    Snapshot s{tick, std::make_unique<perception::Sogm>(run.perception()->sogm()), run.perception()->tracks(),
               people_in_sight(run.world()), by_slot(run.world(), &sim::PersonState::velocity_mps)};
    snapshots.push_back(std::move(s));
  };
  if (!run_recording_truth(episode, seed, params, sample, recorded)) return;
  const auto& truth = recorded.positions;
  const std::vector<double> horizons = {0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.8};
  for (const Snapshot& s : snapshots) {
    const perception::Sogm& sogm = *s.sogm;
    // Occupancy against the true future.
    for (size_t k = 0; k < kSogmSteps; ++k) {
      const size_t future = recorded.tick_after(s.tick, perception::Sogm::step_time_s(k));
      if (future >= truth.size()) continue;
      // The true occupancy: cells whose centre lies inside a person's disc.
      std::array<uint8_t, perception::Sogm::kCellCount> true_cells{};  // 1: a person, 2: a visible one
      for (size_t person = 0; person < truth[future].size(); ++person) {
        if (std::isnan(truth[future][person].x_m)) continue;  // a flow's empty slot
        const uint8_t value = s.visible[person] ? 2 : 1;
        for_each_cell_in_disc<perception::Sogm::kN>(sogm.origin, truth[future][person], recorded.person_radius_m,
                                                    [&](size_t i) { true_cells[i] = std::max(true_cells[i], value); });
      }
      uint64_t inter = 0, uni = 0;
      for (size_t row = 0; row < perception::Sogm::kN; ++row) {
        for (size_t col = 0; col < perception::Sogm::kN; ++col) {
          const bool occupied = true_cells[row * perception::Sogm::kN + col] != 0;
          const float score = sogm.people_at_lattice(k, sogm.origin.ix + static_cast<int32_t>(col),
                                                     sogm.origin.iy + static_cast<int32_t>(row));
          const bool predicted = score >= 0.5f;
          inter += predicted && occupied;
          uni += predicted || occupied;
          const bool occupied_visible = true_cells[row * perception::Sogm::kN + col] == 2;
          if (k == 1) totals.at_1s.add(score, occupied);
          if (k == 3) totals.at_2s.add(score, occupied);
          if (k == 1 && (occupied_visible || !occupied)) totals.visible_1s.add(score, occupied_visible);
          if (k == 3 && (occupied_visible || !occupied)) totals.visible_2s.add(score, occupied_visible);
        }
      }
      if (uni > 0) {
        totals.iou_sum[k] += static_cast<double>(inter) / static_cast<double>(uni);
        ++totals.iou_count[k];
      }
    }
    // Track trajectories (constant velocity) against the associated person's truth.
    for (const perception::Track& t : s.tracks.tracks) {
      const auto& now = truth[s.tick];
      size_t best = now.size();
      double best_d = 0.5;
      for (size_t i = 0; i < now.size(); ++i) {
        const double d = std::hypot(now[i].x_m - t.position.x_m, now[i].y_m - t.position.y_m);
        if (d < best_d) {
          best_d = d;
          best = i;
        }
      }
      if (best == now.size()) continue;
      double sum = 0, oracle_sum = 0;
      size_t n = 0;
      for (size_t h = 0; h + 1 < horizons.size(); ++h) {
        const size_t future = recorded.tick_after(s.tick, horizons[h]);
        if (future >= truth.size()) break;
        const hal::Point2& p = truth[future][best];
        if (std::isnan(p.x_m)) break;  // the person has left (a flow's exit)
        const double err = std::hypot(t.position.x_m + t.velocity_mps.x_m * horizons[h] - p.x_m,
                                      t.position.y_m + t.velocity_mps.y_m * horizons[h] - p.y_m);
        const double oracle = norm(now[best] + s.velocity[best] * horizons[h] - p);
        sum += err;
        oracle_sum += oracle;
        ++n;
        if (h + 2 == horizons.size()) {
          totals.ade_sum += sum / static_cast<double>(n);
          totals.fde_sum += err;
          totals.oracle_ade_sum += oracle_sum / static_cast<double>(n);
          totals.oracle_fde_sum += oracle;
          ++totals.trajectories;
        }
      }
      const size_t far = recorded.tick_after(s.tick, horizons.back());
      if (n + 1 == horizons.size() && far < truth.size() && !std::isnan(truth[far][best].x_m)) {
        const hal::Point2& p = truth[far][best];
        totals.fde48_sum += std::hypot(t.position.x_m + t.velocity_mps.x_m * horizons.back() - p.x_m,
                                       t.position.y_m + t.velocity_mps.y_m * horizons.back() - p.y_m);
        ++totals.trajectories48;
      }
    }
  }
}

int run_bench_forecast(const BenchEpisodeOptions& o) {
  EpisodeSet set;
  firmware::Parameters params;
  if (!load_bench_episodes(o, "forecast", set, params)) return kExitBadInput;
  ForecastTotals totals;
  for (size_t e = 0; e < set.episodes.size(); ++e) {
    evaluate_episode(set.episodes[e], o.seed + e, params, totals);
    report_progress(e + 1, set.episodes.size());
  }
  std::printf("AHead forecast bench: %s, %zu episodes; SOGM people channels vs the simulator's true future\n",
              set.spec.c_str(), set.episodes.size());
  std::printf("  IoU (threshold 0.5) per step:");
  nlohmann::json iou = nlohmann::json::array();
  for (size_t k = 0; k < kSogmSteps; ++k) {
    const double v = totals.iou_count[k] ? totals.iou_sum[k] / static_cast<double>(totals.iou_count[k]) : 0.0;
    iou.push_back(v);
    std::printf(" %.1fs %.3f", perception::Sogm::step_time_s(k), v);
  }
  const double ap1 = totals.at_1s.average_precision(), ap2 = totals.at_2s.average_precision();
  const double ade = totals.trajectories ? totals.ade_sum / static_cast<double>(totals.trajectories) : 0.0;
  const double fde = totals.trajectories ? totals.fde_sum / static_cast<double>(totals.trajectories) : 0.0;
  const double fde48 = totals.trajectories48 ? totals.fde48_sum / static_cast<double>(totals.trajectories48) : 0.0;
  const double vap1 = totals.visible_1s.average_precision(), vap2 = totals.visible_2s.average_precision();
  std::printf("\n  AP at 1 s %.3f, at 2 s %.3f (all people in the window)\n", ap1, ap2);
  std::printf("  AP at 1 s %.3f, at 2 s %.3f (people in line of sight at forecast time)\n", vap1, vap2);
  std::printf(
      "  tracks (constant velocity): ADE %.2f m, FDE %.2f m at 4.0 s, FDE %.2f m at 4.8 s over %llu trajectories\n",
      ade, fde, fde48, static_cast<unsigned long long>(totals.trajectories));
  const double oracle_ade =
      totals.trajectories ? totals.oracle_ade_sum / static_cast<double>(totals.trajectories) : 0.0;
  const double oracle_fde =
      totals.trajectories ? totals.oracle_fde_sum / static_cast<double>(totals.trajectories) : 0.0;
  std::printf("  same people, constant velocity from the true position and velocity: ADE %.2f m, FDE %.2f m at 4.0 s\n",
              oracle_ade, oracle_fde);
  std::printf("  (reference, constant velocity on ETH/UCY: ADE 0.39 m, FDE 0.83 m at 4.8 s)\n");
  return write_bench_json(o.json_path, "forecast",
                          {{"episodes", set.episodes.size()},
                           {"iou_per_step", iou},
                           {"ap_1s", ap1},
                           {"ap_2s", ap2},
                           {"ap_visible_1s", vap1},
                           {"ap_visible_2s", vap2},
                           {"ade_m", ade},
                           {"fde_4s_m", fde},
                           {"fde_4_8s_m", fde48},
                           {"trajectories", totals.trajectories},
                           {"oracle_cv_ade_m", oracle_ade},
                           {"oracle_cv_fde_4s_m", oracle_fde}});
}

// --- bench waypoints -----------------------------------------------------------------

int run_bench_waypoints(const BenchEpisodeOptions& o) {
  EpisodeSet set;
  firmware::Parameters params;
  if (!load_bench_episodes(o, "waypoints", set, params)) return kExitBadInput;
  const sim::SimConfig& config = params.sim;
  perception::DepthScan scan;
  scan.configure(config.camera, params.perception.scan);
  perception::WaypointPredictor predictor(params.perception.waypoints);
  hal::PanoramaFrame frame;
  frame.allocate(config.camera);
  uint64_t decisions = 0, covered = 0, covered_point = 0, candidates = 0;
  for (size_t e = 0; e < set.episodes.size(); ++e) {
    const sim::Episode& episode = set.episodes[e];
    sim::SimWorld world;
    if (!world.configure(config, episode, o.seed + e)) continue;
    for (int i = 0; i < 40; ++i) world.step();  // let the people spread out (2 s)
    hal::Point2 position{episode.start.x_m, episode.start.y_m};
    double heading = episode.start.yaw_rad;
    for (size_t r = 0; r < episode.route.size(); ++r) {
      const hal::Point2& next = episode.route[r];
      world.teleport_robot({position.x_m, position.y_m, heading});
      world.step();
      world.step();  // a new panorama is due every other step
      if (rt::Status s = world.read_panorama(frame); !s) {
        std::fprintf(stderr, "ahead bench waypoints: panorama: %s\n", s.message());
        return kExitFailure;
      }
      scan.process(frame);
      rt::FixedVector<perception::Waypoint, kMaxPaths> waypoints;
      predictor.predict(scan, waypoints);
      const hal::Point2 to_next = next - position;
      const double range = std::min(norm(to_next), kHeatMaxDistanceM);
      const hal::Point2 target = position + range * normalized(to_next);
      // Direction recall: a candidate ahead along the direction of the next viewpoint,
      // at most 1 m to its side. Point recall (stricter): a candidate within 1 m of the
      // point min(d, 3 m) along that direction.
      const hal::Point2 u = normalized(to_next);
      bool along_direction = false, near_point = false;
      for (const perception::Waypoint& w : waypoints) {
        const double a = heading + w.bearing_rad;
        const hal::Point2 c = w.distance_m * hal::Point2{std::cos(a), std::sin(a)};
        along_direction |= dot(c, u) > 0.0 && std::abs(c.x_m * u.y_m - c.y_m * u.x_m) <= 1.0;
        near_point |= norm(position + c - target) <= 1.0;
      }
      ++decisions;
      covered += along_direction;
      covered_point += near_point;
      candidates += waypoints.size();
      heading = std::atan2(to_next.y_m, to_next.x_m);
      position = next;
    }
  }
  const double recall = decisions ? static_cast<double>(covered) / static_cast<double>(decisions) : 0.0;
  const double point_recall = decisions ? static_cast<double>(covered_point) / static_cast<double>(decisions) : 0.0;
  std::printf("AHead waypoint bench: %s, %zu episodes, %llu decision points (each route viewpoint toward the next)\n",
              set.spec.c_str(), set.episodes.size(), static_cast<unsigned long long>(decisions));
  std::printf(
      "  candidate recall, direction (a candidate ahead within 1 m of the ray toward the next viewpoint): %.3f\n",
      recall);
  std::printf("  candidate recall, point (a candidate within 1 m of the point min(d, 3 m) toward it): %.3f\n",
              point_recall);
  std::printf("  candidates per decision: %.2f (K <= %zu)\n",
              decisions ? static_cast<double>(candidates) / static_cast<double>(decisions) : 0.0, kMaxPaths);
  return write_bench_json(o.json_path, "waypoints",
                          {{"episodes", set.episodes.size()},
                           {"decisions", decisions},
                           {"candidate_recall", recall},
                           {"candidate_recall_point", point_recall},
                           {"candidates_per_decision",
                            decisions ? static_cast<double>(candidates) / static_cast<double>(decisions) : 0.0}});
}

}  // namespace

void add_perception_bench_commands(CLI::App& bench, int& exit_code) {
  auto p = std::make_shared<BenchEpisodeOptions>();
  CLI::App* perception =
      bench.add_subcommand("perception", "Per-stage latency of perception in the loop (p50/p99/p99.9/max)");
  add_bench_episode_options(perception, *p, 20);
  perception->callback([p, &exit_code] { exit_code = run_bench_perception(*p); });

  auto f = std::make_shared<BenchEpisodeOptions>();
  CLI::App* forecast =
      bench.add_subcommand("forecast", "SOGM IoU/AP and track ADE/FDE against the simulator's true future");
  add_bench_episode_options(forecast, *f, 40);
  forecast->callback([f, &exit_code] { exit_code = run_bench_forecast(*f); });

  auto w = std::make_shared<BenchEpisodeOptions>();
  CLI::App* waypoints =
      bench.add_subcommand("waypoints", "Candidate recall of the waypoint predictor along the routes");
  add_bench_episode_options(waypoints, *w, 0);
  waypoints->callback([w, &exit_code] { exit_code = run_bench_waypoints(*w); });
}

}  // namespace ahead::cli
