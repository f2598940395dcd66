#include "tools/ahead/episode_report.hpp"

#include <csignal>
#include <cstdio>

#include "rt/time.hpp"
#include "sim_hal/faults.hpp"
#include "tools/ahead/bench_common.hpp"
#include "tools/ahead/report.hpp"

namespace ahead::cli {

std::atomic<int> g_signal{0};

namespace {

extern "C" void on_stop_signal(int signo) { g_signal.store(signo); }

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

}  // namespace

void install_stop_signals() {
  struct sigaction action = {};
  action.sa_handler = on_stop_signal;
  action.sa_flags = SA_RESETHAND;  // a second signal ends the process at once
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

void print_episode_outcome(const firmware::SimEpisode& run, const firmware::EpisodeOutcome& outcome,
                           const std::string& agent, uint64_t seed, int signo) {
  const sim::Episode& episode = run.world().episode();
  const sim::EpisodeMetrics& m = outcome.metrics;
  std::printf("episode %s (%s), agent %s, seed %llu, %zu people\n", episode.id.c_str(), episode.scan.c_str(),
              agent.c_str(), static_cast<unsigned long long>(seed), run.world().people().size());
  std::printf(
      "  %s after %.1f s (%.0f steps): NE %.2f m, collisions %d (human %d, wall %d), success %s (human-only %s)\n",
      m.stopped                    ? "STOP"
      : outcome.ended_by_safe_stop ? "SAFE_STOP"
      : outcome.interrupted        ? "interrupted"
                                   : "time limit",
      m.time_s, m.steps, m.NE_m, m.collisions, m.collisions_human, m.collisions_wall, m.success ? "yes" : "no",
      m.success_h ? "yes" : "no");
  std::printf(
      "  path %.1f m (shortest %.1f m), SPL %.2f, min distance to a person %.2f m, intimate %.1f %%, "
      "personal %.1f %%, waiting %.1f s\n",
      m.path_length_m, m.shortest_path_m, m.SPL, std::isfinite(m.min_human_dist_m) ? m.min_human_dist_m : -1.0,
      100 * m.intimate_frac, 100 * m.personal_frac, m.wait_time_s);
  std::printf("  %llu ticks in %.3f s wall (%.0fx real time)\n", static_cast<unsigned long long>(outcome.ticks),
              outcome.wall_s, outcome.wall_s > 0 ? m.time_s / outcome.wall_s : 0.0);
  if (outcome.interrupted) {
    std::printf("  interrupted by %s: zero sent, base %s\n", signo == SIGINT ? "SIGINT" : "SIGTERM",
                outcome.base_disabled ? "disabled" : "NOT disabled");
  }
  {
    const firmware::FailsafeStats& f = outcome.failsafe;
    std::printf(
        "  failsafe: %llu transitions, %llu late / %llu held / %llu invalid / %llu clamped commands, "
        "%llu degraded / %llu safe-stop / %llu operator-hold ticks\n",
        static_cast<unsigned long long>(f.transitions), static_cast<unsigned long long>(f.late_commands),
        static_cast<unsigned long long>(f.held_commands), static_cast<unsigned long long>(f.invalid_commands),
        static_cast<unsigned long long>(f.clamped_commands), static_cast<unsigned long long>(f.degraded_ticks),
        static_cast<unsigned long long>(f.safe_stop_ticks), static_cast<unsigned long long>(f.operator_hold_ticks));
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
  if (outcome.real_time) {
    std::printf(
        "  paced in real time: %llu cycle slips, %llu stage deadline misses, %llu results dropped or reused, "
        "worst tick %.0f us\n",
        static_cast<unsigned long long>(outcome.cycle_slips), static_cast<unsigned long long>(outcome.deadline_misses),
        static_cast<unsigned long long>(outcome.stage_overruns), rt::ns_to_us(outcome.tick_worst_ns));
    std::printf("  rt setup of the loop thread:\n");
    print_rt_step("mlockall", outcome.rt_setup.memory_lock);
    print_rt_step("SCHED_FIFO", outcome.rt_setup.fifo_scheduling);
    if (outcome.rt_setup.cpu_affinity.requested) print_rt_step("CPU affinity", outcome.rt_setup.cpu_affinity);
  } else {
    std::printf(
        "  compute: worst tick %.0f us, %llu stage runs over budget on the monotonic clock (lockstep: "
        "counted, results used)\n",
        rt::ns_to_us(outcome.tick_worst_ns), static_cast<unsigned long long>(outcome.deadline_misses));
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
    std::string fallback_reasons;
    for (size_t r = 0; r < planning::kFallbackReasons; ++r) {
      if (p.fallbacks_by_reason[r] == 0) continue;
      fallback_reasons += (fallback_reasons.empty() ? "" : ", ") + std::to_string(p.fallbacks_by_reason[r]) + " " +
                          planning::fallback_reason_name(static_cast<planning::FallbackReason>(r));
    }
    if (fallback_reasons.empty()) fallback_reasons = "none";
    std::printf(
        "  planner: %llu contexts, %llu plans (%llu revised, %llu blocked, %llu held too long, %llu invalidated, %llu "
        "kept through a new event, %llu handed over), %llu fallbacks (%s), "
        "%llu reflex stops, %llu Brain switches, %llu Brain / %llu Cerebellum errors, decision latency p50 %.2f s max "
        "%.2f s\n",
        static_cast<unsigned long long>(p.contexts), static_cast<unsigned long long>(p.plans_selected),
        static_cast<unsigned long long>(p.plan_revisions), static_cast<unsigned long long>(p.plans_blocked),
        static_cast<unsigned long long>(p.plans_held), static_cast<unsigned long long>(p.plans_invalidated),
        static_cast<unsigned long long>(p.plans_kept), static_cast<unsigned long long>(p.handovers),
        static_cast<unsigned long long>(p.fallbacks), fallback_reasons.c_str(),
        static_cast<unsigned long long>(p.reflex_stops), static_cast<unsigned long long>(p.brain_switches),
        static_cast<unsigned long long>(p.brain_errors), static_cast<unsigned long long>(p.cerebellum_errors),
        p.decision_latency.percentile_ns(0.5) * 1e-9, p.decision_latency.max_ns() * 1e-9);
  }
  if (const planning::PromptStats& b = outcome.brain_prompts; b.requests > 0) {
    const double n = static_cast<double>(b.requests);
    std::printf(
        "  Brain prompts: %llu requests, text ~%.0f tokens mean (max %llu; 4 characters per token), %.1f images per "
        "request of %.1f kB mean (%llu views no longer kept), views rendered and encoded in %.1f ms mean (max %.1f) "
        "per request\n",
        static_cast<unsigned long long>(b.requests), static_cast<double>(b.text_tokens) / n,
        static_cast<unsigned long long>(b.text_tokens_max), static_cast<double>(b.images) / n,
        b.images ? static_cast<double>(b.image_bytes) / static_cast<double>(b.images) * 1e-3 : 0.0,
        static_cast<unsigned long long>(b.views_missing), b.render_s / n * 1e3, b.render_s_max * 1e3);
  }
}

bool report_run_recording(const std::string& path, const firmware::EpisodeOutcome& outcome) {
  if (!outcome.record_error.empty()) {
    std::fprintf(stderr, "--record-run %s: %s\n", path.c_str(), outcome.record_error.c_str());
    return false;
  }
  const double minutes = outcome.metrics.time_s / 60.0;
  std::printf(
      "  --record-run %s: %llu ticks, %.1f MB (%.1f MB per simulated minute), writer thread %.2f s CPU%s\n",
      path.c_str(), static_cast<unsigned long long>(outcome.ticks), static_cast<double>(outcome.record_bytes) * 1e-6,
      minutes > 0 ? static_cast<double>(outcome.record_bytes) * 1e-6 / minutes : 0.0, outcome.record_writer_cpu_s,
      outcome.record_ticks_lost > 0 ? (", " + std::to_string(outcome.record_ticks_lost) +
                                       " ticks lost (the writer fell behind): replay stops before them")
                                          .c_str()
                                    : "");
  if (outcome.record_view_ticks_lost + outcome.record_view_items_lost > 0) {
    std::printf(
        "  viewing channels: %llu ticks and %llu images/grids dropped (real time; the replay channel is whole)\n",
        static_cast<unsigned long long>(outcome.record_view_ticks_lost),
        static_cast<unsigned long long>(outcome.record_view_items_lost));
  }
  return true;
}

nlohmann::json brain_prompt_json(const planning::PromptStats& s) {
  if (s.requests == 0) return nullptr;
  const double n = static_cast<double>(s.requests);
  return {{"requests", s.requests},
          {"text_tokens_mean", static_cast<double>(s.text_tokens) / n},
          {"text_tokens_max", s.text_tokens_max},
          {"images_per_request", static_cast<double>(s.images) / n},
          {"image_bytes_mean", s.images ? static_cast<double>(s.image_bytes) / static_cast<double>(s.images) : 0.0},
          {"views_missing", s.views_missing},
          {"render_ms_mean", s.render_s / n * 1e3},
          {"render_ms_max", s.render_s_max * 1e3}};
}

nlohmann::json stage_worst_us_json(const firmware::EpisodeOutcome& outcome) {
  nlohmann::json j = nlohmann::json::object();
  for (const firmware::StageTiming& stage : outcome.stages) j[stage.name] = rt::ns_to_us(stage.worst_ns);
  j["tick"] = rt::ns_to_us(outcome.tick_worst_ns);
  return j;
}

nlohmann::json episode_json(const firmware::SimEpisode& run, const firmware::EpisodeOutcome& outcome,
                            const std::string& agent, uint64_t seed, int signo) {
  const sim::Episode& episode = run.world().episode();
  const sim::EpisodeMetrics& m = outcome.metrics;
  nlohmann::json j = metrics_json(m);
  j["episode"] = episode.id;
  j["scan"] = episode.scan;
  j["agent"] = agent;
  j["seed"] = seed;
  j["people"] = run.world().people().size();
  j["ticks"] = outcome.ticks;
  j["deadline_misses"] = outcome.deadline_misses;
  j["stage_overruns"] = outcome.stage_overruns;
  j["stage_worst_us"] = stage_worst_us_json(outcome);
  if (outcome.real_time) {
    j["real_time"] = true;
    j["cycle_slips"] = outcome.cycle_slips;
    j["rt_setup"] = {{"memory_lock", rt_step_json(outcome.rt_setup.memory_lock)},
                     {"fifo_scheduling", rt_step_json(outcome.rt_setup.fifo_scheduling)},
                     {"cpu_affinity", rt_step_json(outcome.rt_setup.cpu_affinity)}};
  }
  j["failsafe"] = failsafe_json(outcome);
  j["faults"] = faults_json(outcome);
  j["final_command"] = {{"linear_mps", outcome.final_command.linear_mps},
                        {"angular_radps", outcome.final_command.angular_radps}};
  j["base_disabled"] = outcome.base_disabled;
  j["stale_answers"] = outcome.planner.stale_answers;
  if (outcome.brain_prompts.requests > 0) j["brain_prompt"] = brain_prompt_json(outcome.brain_prompts);
  if (!outcome.planner_divergence.empty()) j["planner_divergence"] = outcome.planner_divergence;
  if (!outcome.pra.empty()) j["pra"] = outcome.pra;
  if (outcome.pra == "learned") j["pra_non_finite_outputs"] = outcome.pra_non_finite_outputs;
  if (!outcome.pra_fallback.empty()) j["pra_fallback"] = outcome.pra_fallback;
  if (outcome.interrupted) j["interrupted"] = signo == SIGINT ? "SIGINT" : "SIGTERM";
  return j;
}

}  // namespace ahead::cli
