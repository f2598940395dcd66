// Wall-clock micro-benchmarks of the RT stages (advisory; docs/timing.md): the calls and
// the steady-state window the callgrind gates measure (stage_workload.hpp,
// timing_window.hpp). One benchmark iteration is one tick of the stage, timed alone
// (manual time) while the stages before and after it run untimed, so the iteration count
// is the window's and --benchmark_repetitions=N gives spreads. Run with tools/microbench.
// For the cheapest stages the two clock reads around each call (tens of ns) are a
// visible part of the figure.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include "tests/timing/stage_workload.hpp"
#include "tests/timing/timing_window.hpp"

namespace ahead::timing {
namespace {

size_t loop_ticks_needed() {
  size_t most = 0;
  for (const WindowStage& w : kWindowStages) {
    Stage stage;
    if (!stage_from_name(w.name, stage)) continue;
    most = std::max(most, static_cast<size_t>(w.ticks + 1) * loop_ticks_per_stage_tick(stage));
  }
  return kWarmupLoopTicks + most;
}

// Recorded once for every benchmark.
const Recording& shared_recording() {
  static const Recording recording = [] {
    Recording r;
    RecordOptions options;
    options.loop_ticks = loop_ticks_needed();
    std::string error;
    if (!record(options, r, error)) {
      std::fprintf(stderr, "ahead_stage_microbench: recording failed: %s\n", error.c_str());
      std::exit(1);
    }
    return r;
  }();
  return recording;
}

void stage_benchmark(benchmark::State& state, Stage stage) {
  const Recording& recording = shared_recording();
  StageReplay replay(recording);
  for (int i = 0; i < kWarmupLoopTicks; ++i) replay.run_tick();
  for (auto _ : state) {
    double seconds = -1.0;
    while (seconds < 0.0) {
      const bool ran = replay.run_tick(stage, [&](auto&& call) {
        const auto t0 = std::chrono::steady_clock::now();
        call();
        seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      });
      if (!ran) {
        state.SkipWithError("the recording ran out before the window's end");
        return;
      }
    }
    state.SetIterationTime(seconds);
  }
}

int register_benchmarks() {
  for (const WindowStage& w : kWindowStages) {
    Stage stage;
    if (!stage_from_name(w.name, stage)) continue;
    benchmark::RegisterBenchmark(w.name, stage_benchmark, stage)
        ->Iterations(w.ticks)
        ->UseManualTime()
        ->Unit(benchmark::kMicrosecond);
  }
  return 0;
}
const int registered = register_benchmarks();

}  // namespace
}  // namespace ahead::timing

BENCHMARK_MAIN();
