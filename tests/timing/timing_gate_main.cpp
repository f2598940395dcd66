// The timing gates (docs/timing.md): runs ahead_timing_probe under callgrind, divides the
// instructions its loop thread collected by the ticks measured, and compares them with
// tests/timing/baseline.txt.
//   ahead_timing_gate --probe P --baseline B --work-dir D --stage NAME     one gate (ctest)
//   ahead_timing_gate --probe P --baseline B --work-dir D --update [--jobs N] [STAGE...]
//                                                                          rewrite B (tools/update-timing-baseline)
// A missing valgrind fails the gate: it never passes without measuring.
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "tests/timing/timing_gate.hpp"
#include "tests/timing/timing_window.hpp"

extern char** environ;

namespace {

using ahead::timing::BaselineEntry;

constexpr double kTolerancePercent = 3.0;

using GateStage = ahead::timing::WindowStage;
using ahead::timing::kWarmupLoopTicks;
using ahead::timing::kWindowStages;

std::string update_command(std::string_view stage) { return "tools/update-timing-baseline " + std::string(stage); }

bool read_file(const std::string& path, std::string& out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::ostringstream text;
  text << in.rdbuf();
  out = text.str();
  return true;
}

// The executable's path on PATH, or "" when it is not there.
std::string find_on_path(const std::string& name) {
  const char* path = std::getenv("PATH");
  std::string_view dirs = path != nullptr ? path : "";
  while (!dirs.empty()) {
    const size_t colon = dirs.find(':');
    const std::string dir(dirs.substr(0, colon));
    const std::string candidate = (dir.empty() ? "." : dir) + "/" + name;
    if (access(candidate.c_str(), X_OK) == 0) return candidate;
    if (colon == std::string_view::npos) break;
    dirs.remove_prefix(colon + 1);
  }
  return {};
}

struct Options {
  std::string probe, baseline, work_dir;
  bool update = false;
  int jobs = 1;
  std::vector<const GateStage*> stages;
};

// One probe under callgrind.
struct Run {
  const GateStage* stage = nullptr;
  std::string out_file, log_file;
  pid_t pid = -1;
  std::chrono::steady_clock::time_point start;
  double wall_s = 0.0;
  int exit_status = -1;
  double per_tick = 0.0;
  std::string error;
};

bool start_run(const std::string& valgrind, const Options& o, Run& run) {
  run.out_file = o.work_dir + "/" + run.stage->name + ".callgrind";
  run.log_file = o.work_dir + "/" + run.stage->name + ".valgrind.log";
  // Thread 1 (the loop) is the only one that collects; its file is <out>-01.
  std::vector<std::string> args = {valgrind,
                                   "--tool=callgrind",
                                   "--collect-atstart=no",
                                   "--instr-atstart=no",
                                   "--separate-threads=yes",
                                   "--callgrind-out-file=" + run.out_file,
                                   "--log-file=" + run.log_file,
                                   o.probe,
                                   "--stage",
                                   run.stage->name,
                                   "--ticks",
                                   std::to_string(run.stage->ticks),
                                   "--warmup-ticks",
                                   std::to_string(kWarmupLoopTicks)};
  std::remove((run.out_file + "-01").c_str());  // never read a previous run's counts
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  run.start = std::chrono::steady_clock::now();
  const int rc = posix_spawn(&run.pid, valgrind.c_str(), nullptr, nullptr, argv.data(), environ);
  if (rc != 0) {
    run.error = "could not start " + valgrind + ": " + std::strerror(rc);
    return false;
  }
  return true;
}

void finish_run(Run& run) {
  run.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - run.start).count();
  if (!WIFEXITED(run.exit_status) || WEXITSTATUS(run.exit_status) != 0) {
    std::string log;
    (void)read_file(run.log_file, log);
    run.error = "the probe failed under valgrind (status " + std::to_string(run.exit_status) + "); valgrind log " +
                run.log_file + ":\n" + log;
    return;
  }
  std::string text;
  if (!read_file(run.out_file + "-01", text)) {
    run.error = "no callgrind output " + run.out_file + "-01";
    return;
  }
  uint64_t instructions = 0;
  if (!ahead::timing::parse_callgrind_total(text, instructions, run.error)) {
    run.error = run.out_file + "-01: " + run.error;
    return;
  }
  run.per_tick = static_cast<double>(instructions) / run.stage->ticks;
  std::printf("%s: %llu instructions in %d ticks under callgrind, valgrind ran %.1f s\n", run.stage->name,
              static_cast<unsigned long long>(instructions), run.stage->ticks, run.wall_s);
}

// Runs the stages' probes, at most jobs at a time.
std::vector<Run> run_all(const std::string& valgrind, const Options& o) {
  std::vector<Run> runs(o.stages.size());
  size_t next = 0, running = 0;
  while (next < runs.size() || running > 0) {
    while (next < runs.size() && running < static_cast<size_t>(o.jobs)) {
      Run& r = runs[next];
      r.stage = o.stages[next];
      ++next;
      if (start_run(valgrind, o, r)) ++running;
    }
    if (running == 0) continue;
    int status = 0;
    const pid_t pid = wait(&status);
    if (pid < 0) break;
    for (Run& r : runs) {
      if (r.pid != pid) continue;
      r.exit_status = status;
      finish_run(r);
      --running;
    }
  }
  return runs;
}

std::string command_output(const std::string& command) {
  std::string out;
  if (FILE* f = popen(command.c_str(), "r")) {
    char buffer[256];
    while (std::fgets(buffer, sizeof buffer, f) != nullptr) out += buffer;
    pclose(f);
  }
  while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
  return out;
}

int check(const Run& run, const std::vector<BaselineEntry>& baseline) {
  const BaselineEntry* entry = ahead::timing::find_baseline(baseline, run.stage->name);
  if (entry == nullptr) {
    std::printf("timing gate %s: FAILED: %.0f instructions per tick, no baseline for this stage; add it with:\n  %s\n",
                run.stage->name, run.per_tick, update_command(run.stage->name).c_str());
    return 1;
  }
  const ahead::timing::Judgement j = ahead::timing::judge(run.stage->name, run.per_tick, entry->instructions_per_tick,
                                                          kTolerancePercent, update_command(run.stage->name));
  std::printf("%s\n  baseline measured: %s\n  callgrind output: %s-01 (callgrind_annotate it to see where)\n",
              j.message.c_str(), entry->comment.c_str(), run.out_file.c_str());
  return j.verdict == ahead::timing::Verdict::kSlower ? 1 : 0;
}

int update(const std::vector<Run>& runs, const Options& o, std::vector<BaselineEntry> baseline,
           const std::string& valgrind) {
  char date[16];
  const std::time_t now = std::time(nullptr);
  std::strftime(date, sizeof date, "%Y-%m-%d", std::gmtime(&now));
  const std::string how =
      std::string(date) + ", " + AHEAD_TIMING_COMPILER + ", " + command_output(valgrind + " --version");
  for (const Run& r : runs) {
    const BaselineEntry* old = ahead::timing::find_baseline(baseline, r.stage->name);
    if (old != nullptr) {
      std::printf("%-12s %12.0f -> %12.0f instructions per tick (%+.2f %%)\n", r.stage->name,
                  old->instructions_per_tick, r.per_tick,
                  (r.per_tick - old->instructions_per_tick) / old->instructions_per_tick * 100.0);
    } else {
      std::printf("%-12s %12s -> %12.0f instructions per tick (new)\n", r.stage->name, "", r.per_tick);
    }
    ahead::timing::set_baseline(baseline,
                                {r.stage->name, r.per_tick, how + ", " + std::to_string(r.stage->ticks) + " ticks"});
  }
  std::ofstream out(o.baseline, std::ios::trunc);
  out << ahead::timing::format_baseline(baseline);
  if (!out.flush()) {
    std::fprintf(stderr, "ahead_timing_gate: could not write %s\n", o.baseline.c_str());
    return 1;
  }
  std::printf("wrote %s\n", o.baseline.c_str());
  return 0;
}

int usage(const std::string& why) {
  std::fprintf(stderr,
               "ahead_timing_gate: %s\nusage: ahead_timing_gate --probe PATH --baseline FILE --work-dir DIR "
               "(--stage NAME | --update [--jobs N] [STAGE...])\n",
               why.c_str());
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string_view arg = argv[i];
    const bool has_value = i + 1 < argc;
    if (arg == "--update") {
      o.update = true;
    } else if ((arg == "--probe" || arg == "--baseline" || arg == "--work-dir" || arg == "--stage" ||
                arg == "--jobs") &&
               !has_value) {
      return usage("missing value after " + std::string(arg));
    } else if (arg == "--probe") {
      o.probe = argv[++i];
    } else if (arg == "--baseline") {
      o.baseline = argv[++i];
    } else if (arg == "--work-dir") {
      o.work_dir = argv[++i];
    } else if (arg == "--jobs") {
      o.jobs = std::max(1, std::atoi(argv[++i]));
    } else if (arg == "--stage" || !arg.starts_with("--")) {
      const std::string_view name = arg == "--stage" ? std::string_view(argv[++i]) : arg;
      const GateStage* stage = ahead::timing::find_window_stage(name);
      if (stage == nullptr) return usage("unknown stage '" + std::string(name) + "'");
      o.stages.push_back(stage);
    } else {
      return usage("unknown option " + std::string(arg));
    }
  }
  if (o.probe.empty() || o.baseline.empty() || o.work_dir.empty())
    return usage("--probe, --baseline and --work-dir are required");
  if (o.update && o.stages.empty()) {
    for (const GateStage& s : kWindowStages) o.stages.push_back(&s);
  }
  if (!o.update && o.stages.size() != 1) return usage("a gate checks one --stage");

  const std::string valgrind = find_on_path("valgrind");
  if (valgrind.empty()) {
    std::printf(
        "timing gate: FAILED: valgrind is not on PATH, so nothing was measured. The timing gates need it: tools/test "
        "installs it (tools/packages.txt), or run: apt-get install valgrind\n");
    return 1;
  }
  std::vector<BaselineEntry> baseline;
  std::string text, error;
  if (read_file(o.baseline, text) && !ahead::timing::parse_baseline(text, baseline, error)) {
    std::printf("timing gate: FAILED: %s: %s\n", o.baseline.c_str(), error.c_str());
    return 1;
  }
  if (!o.update && text.empty()) {
    std::printf("timing gate: FAILED: no baseline file %s; create it with:\n  tools/update-timing-baseline\n",
                o.baseline.c_str());
    return 1;
  }

  const std::vector<Run> runs = run_all(valgrind, o);
  int failed = 0;
  for (const Run& r : runs) {
    if (!r.error.empty()) {
      std::printf("timing gate %s: FAILED: %s\n", r.stage->name, r.error.c_str());
      ++failed;
    }
  }
  if (failed > 0) return 1;
  return o.update ? update(runs, o, baseline, valgrind) : check(runs.front(), baseline);
}
