// `ahead bench pra | pra-quality`: the PRA's cost per tick, and its events and levels
// against the simulator's true future.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <numbers>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "firmware_like/sim_episode.hpp"
#include "firmware_like/task_table.hpp"
#include "perception/local_path.hpp"
#include "perception/sogm.hpp"
#include "planning/pra.hpp"
#include "planning/risk_compiler.hpp"
#include "rt/clock.hpp"
#include "rt/latency_histogram.hpp"
#include "rt/random.hpp"
#include "rt/rt_setup.hpp"
#include "tools/ahead/bench_common.hpp"
#include "tools/ahead/commands.hpp"
#include "tools/ahead/output.hpp"

namespace ahead::cli {
namespace {

// --- bench pra: worst-case cost of PRA + compiler for K = 5 ---------------------------

struct PraBenchOptions {
  int iterations = 20000;
  uint64_t seed = 1;
  std::string json_path;
  ConfigCliOptions config;
};

int run_bench_pra(const PraBenchOptions& o) {
  firmware::Parameters params;
  if (std::string error; !load_cli_parameters(o.config, {}, params, error)) {
    std::fprintf(stderr, "ahead bench pra: %s\n", error.c_str());
    return kExitBadInput;
  }
  rt::Rng rng(o.seed);
  // K = 5 paths fanning out ahead, 2.5 m, from the origin.
  perception::LocalPlanner planner(params.perception.paths, params.sim.base);
  rt::FixedVector<perception::Waypoint, kMaxPaths> waypoints;
  for (int k = 0; k < static_cast<int>(kMaxPaths); ++k) {
    perception::Waypoint w;
    w.bearing_rad = (-60.0 + 30.0 * k) * std::numbers::pi / 180.0;
    w.distance_m = 2.5;
    waypoints.push_back(w);
  }
  perception::PathSet paths;
  perception::build_path_set(planner, {0, 0, 0}, 0.3, 0, 1, waypoints, paths);
  auto sogm = std::make_unique<perception::Sogm>();
  perception::SogmForecaster forecaster(params.perception.forecast);
  planning::AnalyticPra pra(params.pra);
  std::array<planning::PraHeads, kMaxPaths> scratch;
  auto risk = std::make_unique<planning::RiskSet>();
  rt::LatencyHistogram time;
  size_t events = 0;
  // Measured like the loop runs on the robot: SCHED_FIFO, locked memory, pinned.
  rt::RtSetupRequest request;
  request.cpu = static_cast<int>(std::thread::hardware_concurrency()) - 1;
  rt::RtSetupReport setup;
  std::thread measured([&] {
    setup = rt::apply_rt_setup(request);
    constexpr int kWarmupCalls = 200;  // first touches of code and data, not timed
    for (int i = 0; i < o.iterations + kWarmupCalls; ++i) {
      if (i % 100 == 0) {  // a new crowd: 32 moving people within 4 m (the capacity, the worst case)
        perception::TrackSet tracks;
        for (size_t t = 0; t < kMaxTracks; ++t) {
          perception::Track track;
          track.position = {rng.uniform(-1.0, 4.0), rng.uniform(-3.0, 3.0)};
          track.velocity_mps = {rng.uniform(-1.2, 1.2), rng.uniform(-1.2, 1.2)};
          track.position_var_m2 = 0.01;
          track.velocity_var_m2ps2 = 0.04;
          track.moving = true;
          track.confirmed = true;
          tracks.tracks.push_back(track);
        }
        forecaster.forecast(tracks, nullptr, nullptr, {0, 0, 0}, 0, *sogm);
      }
      const int64_t t0 = rt::monotonic_now_ns();
      planning::associate_and_compile(pra, *sogm, paths, pra.params(), params.risk_compiler, scratch, *risk);
      if (i >= kWarmupCalls) time.record(rt::monotonic_now_ns() - t0);
      for (const auto& p : risk->paths) events += p.events.size();
    }
    rt::release_rt_setup(setup);
  });
  measured.join();
  std::printf(
      "AHead PRA bench: analytic PRA + compiler, K = %zu paths x L = %zu keypoints x T = %zu steps, "
      "%zu moving people, %d calls, one core\n",
      kMaxPaths, kKeypoints, kSogmSteps, kMaxTracks, o.iterations);
  std::printf("  thread: SCHED_FIFO %s, mlockall %s, pinned to CPU %d %s\n",
              setup.fifo_scheduling.took_effect ? "yes" : "no", setup.memory_lock.took_effect ? "yes" : "no",
              request.cpu, setup.cpu_affinity.took_effect ? "yes" : "no");
  std::printf("\n  %-22s %9s %9s %9s %9s %9s   (us)\n", "", "p50", "p99", "p99.9", "max", "count");
  print_latency_row("pra + compile", time);
  std::printf("\n  budget <= 1000 us per tick: worst case %.0f us (%s); %.1f events per call\n",
              rt::ns_to_us(time.max_ns()), time.max_ns() <= 1'000'000 ? "within" : "OVER",
              static_cast<double>(events) / o.iterations);
  return write_bench_json(
      o.json_path, "pra",
      {{"calls", o.iterations}, {"paths", kMaxPaths}, {"people", kMaxTracks}, {"pra_us", latency_json(time)}});
}

// --- bench pra-quality -------------------------------------------------------------

struct QualityTotals {
  uint64_t paths = 0, level_correct = 0;
  std::array<std::array<uint64_t, planning::kRiskLevels>, planning::kRiskLevels> confusion{};  // [true][predicted]
  uint64_t events = 0, events_correct = 0;                // predicted people events
  uint64_t true_events = 0, true_events_found = 0;        // events of the oracle
  uint64_t visible_paths = 0, visible_level_correct = 0;  // oracle of the people in sight at sample time
  uint64_t visible_events = 0, visible_events_found = 0;
};

bool intervals_meet(int a0, int a1, int b0, int b1) { return a0 <= b1 && b0 <= a1; }

void evaluate_pra(const sim::Episode& episode, uint64_t seed, const firmware::Parameters& params,
                  QualityTotals& totals) {
  struct Sample {
    size_t tick;
    perception::PathSet paths;
    planning::RiskSet risk;
    perception::GridIndex origin;
    int64_t stamp_ns;
    std::vector<float> static_occupancy;
    std::vector<bool> visible;  // per person: line of sight within 8 m at the sample
  };
  std::vector<Sample> samples;
  auto sample = [&](size_t tick, const firmware::SimEpisode& run) {
    if (tick % 20 != firmware::kPerceptionPhase || tick <= 20 || run.risk()->paths.empty()) return;
    const perception::Sogm& sogm = run.perception()->sogm();
    samples.push_back({tick, run.perception()->paths(), *run.risk(), sogm.origin, sogm.stamp_ns,
                       std::vector<float>(sogm.static_occupancy.begin(), sogm.static_occupancy.end()),
                       people_in_sight(run.world())});
  };
  PeopleTruth recorded;
  if (!run_recording_truth(episode, seed, params, sample, recorded)) return;
  const auto& truth = recorded.positions;
  planning::AnalyticPra pra(params.pra);
  const double cylinder = pra.people_cylinder_m();
  std::array<planning::PraHeads, kMaxPaths> scratch;
  auto oracle_sogm = std::make_unique<perception::Sogm>();
  planning::RiskSet oracle, visible_oracle;
  auto people_events_found = [](const planning::PathRisk& predicted, const planning::PathRisk& truth_risk,
                                uint64_t& total, uint64_t& found) {
    for (const planning::RiskEvent& t : truth_risk.events) {
      if (t.source == planning::ObstacleSource::kStatic) continue;
      ++total;
      bool hit = false;
      for (const planning::RiskEvent& e : predicted.events) {
        hit |= e.source != planning::ObstacleSource::kStatic &&
               intervals_meet(e.s_start, e.s_end, t.s_start, t.s_end) &&
               intervals_meet(e.t_start, e.t_end, t.t_start, t.t_end);
      }
      found += hit;
    }
  };
  for (const Sample& s : samples) {
    const size_t last = recorded.tick_after(s.tick, perception::Sogm::step_time_s(kSogmSteps - 1));
    if (last >= truth.size()) continue;
    // The oracle forecast: the true future discs of the people (dynamic channel; all
    // of them, or only those in sight at the sample), the same static channel; the
    // same PRA and compiler on it.
    auto build_oracle = [&](bool visible_only, planning::RiskSet& out) {
      perception::Sogm& o = *oracle_sogm;
      o = perception::Sogm{};
      o.origin = s.origin;
      o.stamp_ns = s.stamp_ns;
      std::copy(s.static_occupancy.begin(), s.static_occupancy.end(), o.static_occupancy.begin());
      for (size_t k = 0; k < kSogmSteps; ++k) {
        const size_t future = recorded.tick_after(s.tick, perception::Sogm::step_time_s(k));
        for (size_t person = 0; person < truth[future].size(); ++person) {
          if (std::isnan(truth[future][person].x_m) || (visible_only && !s.visible[person])) continue;
          for_each_cell_in_disc<perception::Sogm::kN>(o.origin, truth[future][person], recorded.person_radius_m,
                                                      [&](size_t i) { o.dynamic[k][i] = 1.0f; });
        }
      }
      planning::associate_and_compile(pra, o, s.paths, pra.params(), params.risk_compiler, scratch, out);
    };
    build_oracle(false, oracle);
    build_oracle(true, visible_oracle);
    for (size_t k = 0; k < s.risk.paths.size() && k < oracle.paths.size(); ++k) {
      const planning::PathRisk& predicted = s.risk.paths[k];
      const planning::PathRisk& truth_risk = oracle.paths[k];
      ++totals.paths;
      totals.level_correct += predicted.summary.level == truth_risk.summary.level;
      ++totals.confusion[static_cast<size_t>(truth_risk.summary.level)][static_cast<size_t>(predicted.summary.level)];
      const perception::CandidatePath& path = s.paths.paths[k];
      for (const planning::RiskEvent& e : predicted.events) {
        if (e.source == planning::ObstacleSource::kStatic) continue;
        ++totals.events;
        bool correct = false;
        for (int l = e.s_start; l <= e.s_end && !correct; ++l) {
          for (int j = e.t_start; j <= e.t_end && !correct; ++j) {
            const size_t future = recorded.tick_after(s.tick, perception::Sogm::step_time_s(static_cast<size_t>(j)));
            const auto& kp = path.keypoints[static_cast<size_t>(l)].position;
            for (const hal::Point2& p : truth[future])
              correct |= std::hypot(p.x_m - kp.x_m, p.y_m - kp.y_m) <= cylinder;
          }
        }
        totals.events_correct += correct;
      }
      people_events_found(predicted, truth_risk, totals.true_events, totals.true_events_found);
      people_events_found(predicted, visible_oracle.paths[k], totals.visible_events, totals.visible_events_found);
      ++totals.visible_paths;
      totals.visible_level_correct += predicted.summary.level == visible_oracle.paths[k].summary.level;
    }
  }
}

int run_bench_pra_quality(const BenchEpisodeOptions& o) {
  EpisodeSet set;
  firmware::Parameters params;
  if (!load_bench_episodes(o, "pra-quality", set, params)) return kExitBadInput;
  QualityTotals totals;
  for (size_t e = 0; e < set.episodes.size(); ++e) {
    evaluate_pra(set.episodes[e], o.seed + e, params, totals);
    report_progress(e + 1, set.episodes.size());
  }
  auto ratio = [](uint64_t a, uint64_t b) { return b ? static_cast<double>(a) / static_cast<double>(b) : 0.0; };
  const double precision = ratio(totals.events_correct, totals.events);
  const double recall = ratio(totals.true_events_found, totals.true_events);
  const double accuracy = ratio(totals.level_correct, totals.paths);
  const double visible_recall = ratio(totals.visible_events_found, totals.visible_events);
  const double visible_accuracy = ratio(totals.visible_level_correct, totals.visible_paths);
  std::printf(
      "AHead PRA quality: %s, %zu episodes, %llu path samples (one per path, every 1 s of the route follower's run)\n",
      set.spec.c_str(), set.episodes.size(), static_cast<unsigned long long>(totals.paths));
  std::printf("  oracle: the same PRA and compiler on the true future occupancy of the people\n");
  std::printf(
      "  people events: precision %.3f (%llu events; correct = a true person in the cylinder within the window)\n",
      precision, static_cast<unsigned long long>(totals.events));
  std::printf(
      "                 recall %.3f (%llu oracle events; found = a predicted event meeting it in keypoints and "
      "steps)\n",
      recall, static_cast<unsigned long long>(totals.true_events));
  std::printf(
      "  against the people in sight at the sample (what perception could know): recall %.3f (%llu oracle events), "
      "level accuracy %.3f\n",
      visible_recall, static_cast<unsigned long long>(totals.visible_events), visible_accuracy);
  std::printf("  level accuracy %.3f; confusion (rows: oracle none/low/medium/high, columns: predicted)\n", accuracy);
  nlohmann::json confusion = nlohmann::json::array();
  for (size_t t = 0; t < planning::kRiskLevels; ++t) {
    std::printf("    %-7s", planning::risk_level_name(static_cast<planning::RiskLevel>(t)));
    nlohmann::json row = nlohmann::json::array();
    for (size_t p = 0; p < planning::kRiskLevels; ++p) {
      std::printf(" %7llu", static_cast<unsigned long long>(totals.confusion[t][p]));
      row.push_back(totals.confusion[t][p]);
    }
    confusion.push_back(row);
    std::printf("\n");
  }
  return write_bench_json(o.json_path, "pra-quality",
                          {{"episodes", set.episodes.size()},
                           {"path_samples", totals.paths},
                           {"event_precision", precision},
                           {"event_recall", recall},
                           {"level_accuracy", accuracy},
                           {"event_recall_in_sight", visible_recall},
                           {"level_accuracy_in_sight", visible_accuracy},
                           {"events", totals.events},
                           {"oracle_events", totals.true_events},
                           {"level_confusion", confusion}});
}

}  // namespace

void add_planning_bench_commands(CLI::App& bench, int& exit_code) {
  auto p = std::make_shared<PraBenchOptions>();
  CLI::App* pra =
      bench.add_subcommand("pra", "Worst-case cost of the analytic PRA + compiler for K = 5 (32 moving people)");
  pra->add_option("--iterations", p->iterations, "Calls to time")->capture_default_str()->check(CLI::PositiveNumber);
  pra->add_option("--seed", p->seed, "Seed")->capture_default_str();
  pra->add_option("--json", p->json_path, "Also write the results as JSON");
  add_config_options(pra, p->config);
  pra->callback([p, &exit_code] { exit_code = run_bench_pra(*p); });

  auto q = std::make_shared<BenchEpisodeOptions>();
  CLI::App* quality = bench.add_subcommand("pra-quality", "PRA events and levels against the simulator's true future");
  add_bench_episode_options(quality, *q, 40);
  quality->callback([q, &exit_code] { exit_code = run_bench_pra_quality(*q); });
}

}  // namespace ahead::cli
