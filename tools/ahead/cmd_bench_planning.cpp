// `ahead bench pra | pra-quality`: the PRA's cost per tick, and its events and levels
// against the simulator's true future.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <numbers>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include "firmware_like/sim_episode.hpp"
#include "firmware_like/task_table.hpp"
#include "perception/local_path.hpp"
#include "perception/sogm.hpp"
#include "planning/learned_pra.hpp"
#include "planning/pra.hpp"
#include "planning/pra_dataset.hpp"
#include "planning/risk_compiler.hpp"
#include "rt/clock.hpp"
#include "rt/latency_histogram.hpp"
#include "rt/random.hpp"
#include "rt/rt_setup.hpp"
#include "tools/ahead/bench_common.hpp"
#include "tools/ahead/commands.hpp"
#include "tools/ahead/output.hpp"
#ifdef AHEAD_WITH_TORCH
#include "tools/pra_train/torch_pra_net.hpp"
#endif

namespace ahead::cli {
namespace {

// --- bench pra: worst-case cost of PRA + compiler for K = 5 ---------------------------

struct PraBenchOptions {
  int iterations = 20000;
  uint64_t seed = 1;
  bool vs_libtorch = false;
  std::string json_path;
  ConfigCliOptions config;
};

// A new crowd: 32 moving people within 4 m (the capacity, the worst case).
void random_crowd(rt::Rng& rng, perception::SogmForecaster& forecaster, perception::Sogm& sogm) {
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
  forecaster.forecast(tracks, nullptr, nullptr, {0, 0, 0}, 0, sogm);
}

#ifdef AHEAD_WITH_TORCH
// The same weights in LibTorch on one thread, on the same inputs as the Eigen network:
// time per call and the largest difference of their outputs.
struct TorchComparison {
  rt::LatencyHistogram time;
  double max_difference = 0.0;
};
bool compare_with_libtorch(const PraBenchOptions& o, const firmware::Parameters& params,
                           const perception::PathSet& paths, TorchComparison& result, std::string& error) {
  planning::PraWeightsFile weights;
  const std::string path =
      params.pra_selection.weights.empty() ? planning::default_pra_weights_path() : params.pra_selection.weights;
  if (!planning::read_pra_weights(path, weights, error)) return false;
  auto eigen = planning::LearnedPra::from_weights(weights, path, params.pra, error);
  if (!eigen) return false;
  std::unique_ptr<pra_train::TorchPra> torch_pra;
  try {
    torch_pra = std::make_unique<pra_train::TorchPra>(weights);
  } catch (const std::exception& e) {
    error = path + ": LibTorch: " + e.what();
    return false;
  }
  planning::AnalyticPra analytic(params.pra);
  auto sogm = std::make_unique<perception::Sogm>();
  perception::SogmForecaster forecaster(params.perception.forecast);
  rt::Rng rng(o.seed);
  std::array<planning::PraHeads, kMaxPaths> analytic_heads;
  std::array<planning::PraPathInput, kMaxPaths> inputs;
  std::array<planning::PraNetOutput, kMaxPaths> from_torch, from_eigen;
  const int calls = std::max(1, o.iterations / 10);  // LibTorch is the slow side
  for (int i = 0; i < calls + 20; ++i) {
    if (i % 100 == 0) random_crowd(rng, forecaster, *sogm);
    const size_t k = analytic.associate(*sogm, paths, analytic_heads);
    for (size_t p = 0; p < k; ++p) planning::prepare_pra_path_input(*sogm, paths, p, analytic_heads[p], inputs[p]);
    const int64_t t0 = rt::monotonic_now_ns();
    torch_pra->run(*sogm, inputs.data(), k, from_torch.data());
    if (i >= 20) result.time.record(rt::monotonic_now_ns() - t0);
    eigen->forward(*sogm, inputs.data(), k, from_eigen.data());
    for (size_t p = 0; p < k; ++p) {
      auto diff = [&](float a, float b) {
        result.max_difference = std::max<double>(result.max_difference, std::fabs(a - b));
      };
      for (size_t c = 0; c < planning::kRiskLevels; ++c) diff(from_torch[p].z_lvl[c], from_eigen[p].z_lvl[c]);
      for (size_t c = 0; c < planning::kObstacleSources; ++c) diff(from_torch[p].z_obs[c], from_eigen[p].z_obs[c]);
      for (size_t l = 0; l < kKeypoints; ++l) {
        diff(from_torch[p].u[l], from_eigen[p].u[l]);
        for (size_t j = 0; j < kSogmSteps; ++j) diff(from_torch[p].U[l][j], from_eigen[p].U[l][j]);
      }
    }
  }
  return true;
}
#endif

int run_bench_pra(const PraBenchOptions& o) {
  firmware::Parameters params;
  if (std::string error; !load_cli_parameters(o.config, {}, params, error)) {
    std::fprintf(stderr, "ahead bench pra: %s\n", error.c_str());
    return kExitBadInput;
  }
  const bool learned = params.pra_selection.kind == planning::PraKind::kLearned;
  if (o.vs_libtorch && !learned) {
    std::fprintf(stderr, "ahead bench pra: --vs-libtorch compares the learned PRA: %s\n",
                 params.pra_selection.fallback_reason.empty() ? "add --pra learned"
                                                              : params.pra_selection.fallback_reason.c_str());
    return kExitBadInput;
  }
#ifndef AHEAD_WITH_TORCH
  if (o.vs_libtorch) {
    std::fprintf(stderr,
                 "ahead bench pra: --vs-libtorch needs a build with LibTorch (cmake -DAHEAD_WITH_TORCH=ON; "
                 "tools/pra_train/README.md)\n");
    return kExitBadInput;
  }
#endif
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
  std::string error, fallback;
  std::unique_ptr<planning::PathRiskAssociator> pra =
      planning::make_path_risk_associator(params.pra_selection, params.pra, error, fallback);
  if (!pra) {  // the file changed since the parameters were checked
    std::fprintf(stderr, "ahead bench pra: %s\n", error.c_str());
    return kExitBadInput;
  }
  const auto* learned_pra = dynamic_cast<const planning::LearnedPra*>(pra.get());
  // The thresholds of the PRA that runs (as the episode's wiring chooses them).
  const planning::CompilerParams& compiler = learned_pra ? params.learned_risk_compiler : params.risk_compiler;
  std::array<planning::PraHeads, kMaxPaths> scratch;
  auto risk = std::make_unique<planning::RiskSet>();
  rt::LatencyHistogram time;
  size_t events = 0, encoded_cells = 0;
  // Measured like the loop runs on the robot: SCHED_FIFO, locked memory, pinned.
  rt::RtSetupRequest request;
  request.cpu = static_cast<int>(std::thread::hardware_concurrency()) - 1;
  rt::RtSetupReport setup;
  constexpr int kWarmupCalls = 200;  // first touches of code and data, not timed
  std::thread measured([&] {
    setup = rt::apply_rt_setup(request);
    for (int i = 0; i < o.iterations + kWarmupCalls; ++i) {
      if (i % 100 == 0) random_crowd(rng, forecaster, *sogm);
      const int64_t t0 = rt::monotonic_now_ns();
      planning::associate_and_compile(*pra, *sogm, paths, params.pra, compiler, scratch, *risk);
      const int64_t took_ns = rt::monotonic_now_ns() - t0;
      if (i >= kWarmupCalls) time.record(took_ns);
      // Idle as long as the call took: a SCHED_FIFO thread that never sleeps is throttled
      // by the kernel (sched_rt_runtime_us), which would show up as a 50 ms "call".
      std::this_thread::sleep_for(std::chrono::nanoseconds(took_ns));
      for (const auto& p : risk->paths) events += p.events.size();
      if (learned_pra) encoded_cells += learned_pra->last_encoded_cells();
    }
    rt::release_rt_setup(setup);
  });
  measured.join();
  const int calls = o.iterations + kWarmupCalls;
  std::printf(
      "AHead PRA bench: %s PRA + compiler, K = %zu paths x L = %zu keypoints x T = %zu steps, "
      "%zu moving people, %d calls, one core\n",
      learned ? "learned" : "analytic", kMaxPaths, kKeypoints, kSogmSteps, kMaxTracks, o.iterations);
  std::printf("  thread: SCHED_FIFO %s, mlockall %s, pinned to CPU %d %s\n",
              setup.fifo_scheduling.took_effect ? "yes" : "no", setup.memory_lock.took_effect ? "yes" : "no",
              request.cpu, setup.cpu_affinity.took_effect ? "yes" : "no");
  std::printf("\n  %-22s %9s %9s %9s %9s %9s   (us)\n", "", "p50", "p99", "p99.9", "max", "count");
  print_latency_row(learned ? "learned pra + compile" : "pra + compile", time);
  nlohmann::json j = {{"pra", learned ? "learned" : "analytic"},
                      {"calls", o.iterations},
                      {"paths", kMaxPaths},
                      {"people", kMaxTracks},
                      {"pra_us", latency_json(time)}};
  // The loop's budget for the stage (a late result is dropped), and the learned PRA's
  // own target of 3 ms per call (issue 17).
  const double budget_us = rt::ns_to_us(params.stage_budget_ns[static_cast<size_t>(firmware::Task::kPra)]);
  const double worst_us = rt::ns_to_us(time.max_ns());
  std::printf("\n  stage budget %.0f us (loop.budget_ms.pra): worst case %.0f us (%s)%s; %.1f events per call\n",
              budget_us, worst_us, worst_us <= budget_us ? "within" : "OVER",
              !learned ? "" : (worst_us <= 3000.0 ? ", within the 3 ms target" : ", OVER the 3 ms target"),
              static_cast<double>(events) / calls);
  j["stage_budget_us"] = budget_us;
  if (learned_pra) {
    const double mean_cells = static_cast<double>(encoded_cells) / calls;
    const double gflop = 2.0 * planning::learned_pra_macs(kMaxPaths, static_cast<size_t>(mean_cells)) * 1e-9;
    const double p50_s = rt::ns_to_us(time.percentile_ns(0.5)) * 1e-6;
    std::printf(
        "  network: %zu parameters; %.0f of %zu feature cells encoded per call (the rest all-zero "
        "patches); %.2f MFLOP per call, %.2f GFLOP/s at p50 (Eigen, with the analytic features and the "
        "compiler in the time)\n",
        planning::learned_pra_parameter_count(), mean_cells, planning::kPraFeatureCells, gflop * 1e3, gflop / p50_s);
    j["parameters"] = planning::learned_pra_parameter_count();
    j["encoded_cells_mean"] = mean_cells;
    j["mflop_per_call"] = gflop * 1e3;
    j["gflops_p50"] = gflop / p50_s;
  }
#ifdef AHEAD_WITH_TORCH
  if (o.vs_libtorch) {
    TorchComparison torch;
    if (!compare_with_libtorch(o, params, paths, torch, error)) {
      std::fprintf(stderr, "ahead bench pra: %s\n", error.c_str());
      return kExitBadInput;
    }
    // LibTorch's network on the dense grid: the whole encoder (2304 cells) and the decoder.
    const double torch_gflop = 2.0 * planning::learned_pra_macs(kMaxPaths, planning::kPraFeatureCells) * 1e-9;
    print_latency_row("libtorch network", torch.time);
    const double ratio = static_cast<double>(torch.time.percentile_ns(0.99)) /
                         static_cast<double>(std::max<int64_t>(1, time.percentile_ns(0.99)));
    std::printf(
        "  LibTorch (one thread, network only, dense encoder): %.2f GFLOP/s at p50; Eigen PRA + compile is "
        "%.1fx faster at p99; largest output difference %.2g\n",
        torch_gflop / (rt::ns_to_us(torch.time.percentile_ns(0.5)) * 1e-6), ratio, torch.max_difference);
    j["libtorch_us"] = latency_json(torch.time);
    j["libtorch_over_eigen_p99"] = ratio;
    j["max_output_difference"] = torch.max_difference;
  }
#endif
  return write_bench_json(o.json_path, "pra", j);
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

// What a quality bench keeps of the run at a sample (every 1 s of perception).
struct CapturedSample {
  size_t tick = 0;
  perception::PathSet paths;
  planning::RiskSet risk;
  perception::GridIndex origin;
  int64_t stamp_ns = 0;
  std::vector<float> static_occupancy;
  std::vector<bool> visible;                     // per person: line of sight within 8 m at the sample
  std::vector<std::pair<uint32_t, float>> sogm;  // the whole forecast, sparse (only when asked for)
};

// Runs the episode with the route follower driving and samples it; samples whose
// horizon runs past the episode's end are dropped. false when the run could not be set up.
bool capture_samples(const sim::Episode& episode, uint64_t seed, const firmware::Parameters& params, bool keep_sogm,
                     std::vector<CapturedSample>& samples, PeopleTruth& truth) {
  auto sample = [&](size_t tick, const firmware::SimEpisode& run) {
    if (tick % 20 != firmware::kPerceptionPhase || tick <= 20 || run.risk()->paths.empty()) return;
    const perception::Sogm& sogm = run.perception()->sogm();
    CapturedSample c{tick,
                     run.perception()->paths(),
                     *run.risk(),
                     sogm.origin,
                     sogm.stamp_ns,
                     std::vector<float>(sogm.static_occupancy.begin(), sogm.static_occupancy.end()),
                     people_in_sight(run.world()),
                     {}};
    if (keep_sogm) planning::sparse_sogm(sogm, c.sogm);
    samples.push_back(std::move(c));
  };
  if (!run_recording_truth(episode, seed, params, sample, truth)) return false;
  const size_t horizon_ticks = truth.tick_after(0, perception::Sogm::step_time_s(kSogmSteps - 1));
  std::erase_if(samples, [&](const CapturedSample& c) { return c.tick + horizon_ticks >= truth.positions.size(); });
  return true;
}

// The oracle forecast of a sample: the people's true future discs (all of them, or only
// those in sight at the sample) and the sample's static channel. In the dynamic channel,
// or, with standing_as_movable, a person who moves less than 0.25 m over the horizon in
// the movable one.
void oracle_sogm(const CapturedSample& s, const PeopleTruth& recorded, bool visible_only, bool standing_as_movable,
                 perception::Sogm& o) {
  const auto& truth = recorded.positions;
  o = perception::Sogm{};
  o.origin = s.origin;
  o.stamp_ns = s.stamp_ns;
  std::copy(s.static_occupancy.begin(), s.static_occupancy.end(), o.static_occupancy.begin());
  const size_t last = recorded.tick_after(s.tick, perception::Sogm::step_time_s(kSogmSteps - 1));
  for (size_t k = 0; k < kSogmSteps; ++k) {
    const size_t future = recorded.tick_after(s.tick, perception::Sogm::step_time_s(k));
    for (size_t person = 0; person < truth[future].size(); ++person) {
      const hal::Point2& p = truth[future][person];
      if (std::isnan(p.x_m) || (visible_only && !s.visible[person])) continue;
      const hal::Point2& now = truth[s.tick][person];
      const hal::Point2& end = truth[last][person];
      const bool standing = standing_as_movable && !std::isnan(now.x_m) && !std::isnan(end.x_m) &&
                            std::hypot(end.x_m - now.x_m, end.y_m - now.y_m) < 0.25;
      auto& channel = standing ? o.movable[k] : o.dynamic[k];
      for_each_cell_in_disc<perception::Sogm::kN>(o.origin, p, recorded.person_radius_m,
                                                  [&](size_t i) { channel[i] = 1.0f; });
    }
  }
}

void evaluate_pra(const sim::Episode& episode, uint64_t seed, const firmware::Parameters& params,
                  QualityTotals& totals) {
  std::vector<CapturedSample> samples;
  PeopleTruth recorded;
  if (!capture_samples(episode, seed, params, false, samples, recorded)) return;
  const auto& truth = recorded.positions;
  // The oracle is the analytic PRA on the true future, whichever PRA the run used.
  planning::AnalyticPra pra(params.pra);
  const double cylinder = pra.people_cylinder_m();
  std::array<planning::PraHeads, kMaxPaths> scratch;
  auto oracle_sogm_buffer = std::make_unique<perception::Sogm>();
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
  for (const CapturedSample& s : samples) {
    auto build_oracle = [&](bool visible_only, planning::RiskSet& out) {
      oracle_sogm(s, recorded, visible_only, false, *oracle_sogm_buffer);
      planning::associate_and_compile(pra, *oracle_sogm_buffer, s.paths, pra.params(), params.risk_compiler, scratch,
                                      out);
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
  std::printf("  PRA: %s; oracle: the analytic PRA and the compiler on the true future occupancy of the people\n",
              params.pra_selection.kind == planning::PraKind::kLearned ? "learned" : "analytic");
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
                          {{"pra", params.pra_selection.kind == planning::PraKind::kLearned ? "learned" : "analytic"},
                           {"episodes", set.episodes.size()},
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

// --- bench pra-dataset: the learned PRA's training samples ---------------------------

struct PraDatasetOptions {
  BenchEpisodeOptions episodes;
  std::string out;
  int shard = 0, shards = 1;  // this run's share of the episodes: index % shards == shard
};

// A validation or test split never becomes training data (they stay for evaluation):
// any source whose file name has a "val" or "test" token (R2R_val_seen, HA_val_seen, ...).
bool is_evaluation_split(const std::string& spec) {
  static const std::regex kToken("(^|[_.-])(val|test)([_.-]|$)", std::regex::icase);
  for (size_t start = 0; start <= spec.size();) {
    const size_t end = std::min(spec.find(',', start), spec.size());
    const std::string source = spec.substr(start, end - start);
    const std::string file = std::filesystem::path(source.substr(source.find(':') + 1)).filename().string();
    if (std::regex_search(file, kToken)) return true;
    start = end + 1;
  }
  return false;
}

int run_pra_dataset(const PraDatasetOptions& o) {
  if (o.episodes.episodes.empty() || is_evaluation_split(o.episodes.episodes)) {
    std::fprintf(stderr,
                 "ahead bench pra-dataset: --episodes must name training episodes (e.g. r2r:R2R_train.json or "
                 "builtin), never a validation or test split (got '%s')\n",
                 o.episodes.episodes.c_str());
    return kExitBadInput;
  }
  if (o.shards < 1 || o.shard < 0 || o.shard >= o.shards) {
    std::fprintf(stderr, "ahead bench pra-dataset: --shard I --shards N needs 0 <= I < N\n");
    return kExitBadInput;
  }
  EpisodeSet set;
  firmware::Parameters params;
  if (!load_bench_episodes(o.episodes, "pra-dataset", set, params)) return kExitBadInput;
  if (params.pra_selection.kind != planning::PraKind::kAnalytic) {
    std::fprintf(stderr, "ahead bench pra-dataset: the samples are taken with the analytic PRA (its U is an input)\n");
    return kExitBadInput;
  }
  planning::PraSampleWriter writer;
  std::string error;
  if (!writer.open(o.out, false, error)) {
    std::fprintf(stderr, "ahead bench pra-dataset: %s\n", error.c_str());
    return kExitBadInput;
  }
  planning::AnalyticPra pra(params.pra);
  std::array<planning::PraHeads, kMaxPaths> heads, oracle_heads;
  auto sogm = std::make_unique<perception::Sogm>();
  auto oracle_buffer = std::make_unique<perception::Sogm>();
  planning::RiskSet oracle;
  size_t records = 0, path_samples = 0, failed = 0;
  std::array<uint64_t, planning::kRiskLevels> levels{};
  for (size_t e = 0; e < set.episodes.size(); ++e) {
    if (static_cast<int>(e % static_cast<size_t>(o.shards)) != o.shard) continue;
    std::vector<CapturedSample> samples;
    PeopleTruth truth;
    if (!capture_samples(set.episodes[e], o.episodes.seed + e, params, true, samples, truth)) {
      spdlog::warn("pra-dataset: {} could not be set up: left out", set.episodes[e].id);
      ++failed;
      continue;
    }
    for (const CapturedSample& c : samples) {
      planning::dense_sogm(c.sogm, *sogm);
      sogm->origin = c.origin;
      sogm->stamp_ns = c.stamp_ns;
      const size_t paths = pra.associate(*sogm, c.paths, heads);
      oracle_sogm(c, truth, false, true, *oracle_buffer);
      planning::associate_and_compile(pra, *oracle_buffer, c.paths, pra.params(), params.risk_compiler, oracle_heads,
                                      oracle);
      planning::PraSample sample;
      sample.episode = static_cast<uint32_t>(e);
      sample.sogm = c.sogm;
      for (size_t k = 0; k < paths && k < oracle.paths.size(); ++k) {
        planning::PraPathInput input;
        planning::prepare_pra_path_input(*sogm, c.paths, k, heads[k], input);
        const planning::PathRisk& truth_risk = oracle.paths[k];
        planning::PraLabel label;
        label.U = truth_risk.heads.U;
        label.u = truth_risk.heads.u;
        label.level = static_cast<uint8_t>(truth_risk.summary.level);
        for (size_t s = 0; s < planning::kObstacleSources; ++s) label.sources[s] = truth_risk.summary.sources[s];
        ++levels[label.level];
        sample.inputs.push_back(input);
        sample.labels.push_back(label);
      }
      if (sample.inputs.empty()) continue;
      if (!writer.write(sample, error)) {
        std::fprintf(stderr, "ahead bench pra-dataset: %s\n", error.c_str());
        return kExitBadInput;
      }
      ++records;
      path_samples += sample.inputs.size();
    }
    report_progress(e + 1, set.episodes.size());
  }
  if (records == 0) {  // the writer's destructor removes the partial file
    std::fprintf(stderr, "ahead bench pra-dataset: no samples (%zu episodes could not be set up)\n", failed);
    return kExitFailure;
  }
  if (!writer.close(error)) {
    std::fprintf(stderr, "ahead bench pra-dataset: %s\n", error.c_str());
    return kExitBadInput;
  }
  std::printf(
      "AHead PRA dataset: %s -> %s: %zu samples, %zu path samples (levels none/low/medium/high: %llu %llu "
      "%llu %llu)\n",
      set.spec.c_str(), o.out.c_str(), records, path_samples, static_cast<unsigned long long>(levels[0]),
      static_cast<unsigned long long>(levels[1]), static_cast<unsigned long long>(levels[2]),
      static_cast<unsigned long long>(levels[3]));
  return write_bench_json(o.episodes.json_path, "pra-dataset",
                          {{"samples", records},
                           {"path_samples", path_samples},
                           {"episodes_left_out", failed},
                           {"levels", {levels[0], levels[1], levels[2], levels[3]}}});
}

}  // namespace

void add_planning_bench_commands(CLI::App& bench, int& exit_code) {
  auto p = std::make_shared<PraBenchOptions>();
  CLI::App* pra = bench.add_subcommand("pra", "Worst-case cost of the PRA + compiler for K = 5 (32 moving people)");
  pra->add_option("--iterations", p->iterations, "Calls to time")->capture_default_str()->check(CLI::PositiveNumber);
  pra->add_option("--seed", p->seed, "Seed")->capture_default_str();
  pra->add_option("--json", p->json_path, "Also write the results as JSON");
  pra->add_flag("--vs-libtorch", p->vs_libtorch,
                "With --pra learned: run the same weights in LibTorch on one thread too, and compare (a build with "
                "-DAHEAD_WITH_TORCH=ON)");
  add_config_options(pra, p->config);
  add_pra_option(pra, p->config);
  pra->callback([p, &exit_code] { exit_code = run_bench_pra(*p); });

  auto q = std::make_shared<BenchEpisodeOptions>();
  CLI::App* quality = bench.add_subcommand("pra-quality", "PRA events and levels against the simulator's true future");
  add_bench_episode_options(quality, *q, 40);
  add_pra_option(quality, q->config);
  quality->callback([q, &exit_code] { exit_code = run_bench_pra_quality(*q); });

  auto d = std::make_shared<PraDatasetOptions>();
  CLI::App* dataset = bench.add_subcommand(
      "pra-dataset", "Training samples for the learned PRA: the run's SOGM and paths, labels from the true future");
  add_bench_episode_options(dataset, d->episodes, 0);
  dataset->add_option("--out", d->out, "Dataset file (planning/pra_dataset.hpp)")->required();
  dataset->add_option("--shard", d->shard, "This run's share: episodes whose index % --shards is this")
      ->capture_default_str();
  dataset->add_option("--shards", d->shards, "Runs the episodes are shared among")->capture_default_str();
  dataset->callback([d, &exit_code] { exit_code = run_pra_dataset(*d); });
}

}  // namespace ahead::cli
