// The callgrind probe of one RT stage (docs/timing.md): records the workload, warms the
// pipeline up, then runs the stage for --ticks steady-state ticks with callgrind's
// collection on only around the stage's calls:
//   valgrind --tool=callgrind --collect-atstart=no --instr-atstart=no --separate-threads=yes
//       ahead_timing_probe --stage perception --ticks 30
// The measured region runs on this thread only (the planner workers' instructions go to
// their own threads' counts). Outside valgrind the client requests are no-ops, so the
// probe also runs natively and prints its wall time per tick.
#include <valgrind/callgrind.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "tests/timing/stage_workload.hpp"
#include "tests/timing/timing_window.hpp"

namespace {

using ahead::timing::Stage;

int usage(const char* why) {
  std::fprintf(stderr,
               "ahead_timing_probe: %s\n"
               "usage: ahead_timing_probe --stage perception|forecast|pra|controller|supervisor --ticks N\n"
               "         [--warmup-ticks LOOP_TICKS] [--scenario NAME] [--seed N] [--trace 1]\n",
               why);
  return 2;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  Stage stage = Stage::kCount;
  long ticks = 0;
  long warmup_ticks = ahead::timing::kWarmupLoopTicks;  // the gates pass theirs explicitly
  bool trace = false;  // a line per loop tick: what the stages saw (to choose the window)
  ahead::timing::RecordOptions record_options;
  for (int i = 1; i < argc; ++i) {
    const std::string_view arg = argv[i];
    if (i + 1 >= argc) return usage(("missing value after " + std::string(arg)).c_str());
    const char* value = argv[++i];
    if (arg == "--stage") {
      if (!ahead::timing::stage_from_name(value, stage))
        return usage(("unknown stage '" + std::string(value) + "'").c_str());
    } else if (arg == "--ticks") {
      ticks = std::strtol(value, nullptr, 10);
    } else if (arg == "--warmup-ticks") {
      warmup_ticks = std::strtol(value, nullptr, 10);
    } else if (arg == "--scenario") {
      record_options.scenario = value;
    } else if (arg == "--trace") {
      trace = std::string_view(value) != "0";
    } else if (arg == "--seed") {
      record_options.seed = std::strtoull(value, nullptr, 10);
    } else {
      return usage(("unknown option " + std::string(arg)).c_str());
    }
  }
  if (stage == Stage::kCount) return usage("--stage is required");
  if (ticks <= 0 || warmup_ticks < 0) return usage("--ticks must be > 0 and --warmup-ticks >= 0");

  const auto t0 = std::chrono::steady_clock::now();
  const uint32_t per_tick = ahead::timing::loop_ticks_per_stage_tick(stage);
  // One spare stage period: the first measured tick may wait for the stage's phase.
  record_options.loop_ticks = static_cast<size_t>(warmup_ticks + (ticks + 1) * per_tick);
  ahead::timing::Recording recording;
  std::string error;
  if (!ahead::timing::record(record_options, recording, error)) {
    std::fprintf(stderr, "ahead_timing_probe: recording failed: %s\n", error.c_str());
    return 1;
  }
  const double record_s = seconds_since(t0);

  ahead::timing::StageReplay replay(recording);
  const ahead::timing::StagePipeline& p = replay.pipeline();
  auto print_trace = [&](const char* phase) {
    if (!trace) return;
    const ahead::hal::OdometrySample& odometry = recording.ticks[p.ticks() - 1].odometry;
    std::printf(
        "%s tick %3llu: x %5.2f y %5.2f v %4.2f | %zu tracks %zu paths %zu risk | %llu contexts %llu plans "
        "%llu reflex | %s\n",
        phase, static_cast<unsigned long long>(p.ticks() - 1), odometry.pose.x_m, odometry.pose.y_m,
        odometry.linear_mps, p.tracks().tracks.size(), p.paths().paths.size(), p.risk().paths.size(),
        static_cast<unsigned long long>(p.controller().stats().contexts),
        static_cast<unsigned long long>(p.controller().stats().plans_selected),
        static_cast<unsigned long long>(p.controller().stats().reflex_stops),
        ahead::firmware::failsafe_state_name(p.supervisor().state()));
  };
  for (long i = 0; i < warmup_ticks; ++i) {
    replay.run_tick();
    print_trace("warm-up ");
  }
  // Instrumentation (slow) from here on; collection only inside the stage's calls.
  CALLGRIND_START_INSTRUMENTATION;
  long measured = 0;
  double stage_s = 0.0;
  while (measured < ticks) {
    const bool ran = replay.run_tick(stage, [&](auto&& call) {
      const auto c0 = std::chrono::steady_clock::now();
      CALLGRIND_TOGGLE_COLLECT;
      call();
      CALLGRIND_TOGGLE_COLLECT;
      stage_s += seconds_since(c0);
      ++measured;
    });
    if (!ran) break;
    print_trace("measured");
  }
  CALLGRIND_STOP_INSTRUMENTATION;
  if (measured < ticks) {
    std::fprintf(stderr, "ahead_timing_probe: the recording ran out after %ld of %ld ticks\n", measured, ticks);
    return 1;
  }
  std::printf(
      "ahead_timing_probe: stage %s, %ld ticks measured after %ld warm-up loop ticks (%s, seed %llu); "
      "%.1f us wall per tick (native timing only outside valgrind)\n",
      ahead::timing::stage_name(stage), measured, warmup_ticks, recording.scenario.c_str(),
      static_cast<unsigned long long>(recording.seed), stage_s / static_cast<double>(measured) * 1e6);
  std::printf(
      "  at the end: %zu tracks, %zu paths, %zu risk paths, %llu plans selected, %llu reflex stops, supervisor %s; "
      "recorded %zu loop ticks in %.1f s, %.1f s in all\n",
      p.tracks().tracks.size(), p.paths().paths.size(), p.risk().paths.size(),
      static_cast<unsigned long long>(p.controller().stats().plans_selected),
      static_cast<unsigned long long>(p.controller().stats().reflex_stops),
      ahead::firmware::failsafe_state_name(p.supervisor().state()), recording.ticks.size(), record_s,
      seconds_since(t0));
  return 0;
}
