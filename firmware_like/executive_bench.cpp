#include "firmware_like/executive_bench.hpp"

#include <thread>

#include "rt/clock.hpp"
#include "rt/executive.hpp"

namespace ahead::firmware {
namespace {

// Spins for load_ns on the monotonic clock: a stand-in for a perception stage.
class SyntheticLoadStage final : public rt::Stage {
 public:
  explicit SyntheticLoadStage(int64_t load_ns) : load_ns_(load_ns) {}
  void run(const rt::TickInfo&) noexcept override {
    const int64_t end = rt::monotonic_now_ns() + load_ns_;
    uint64_t x = 0;
    while (rt::monotonic_now_ns() < end) x = x * 6364136223846793005ULL + 1;
    sink_ = x;
  }

 private:
  int64_t load_ns_;
  volatile uint64_t sink_ = 0;
};

}  // namespace

ExecutiveBenchReport run_executive_bench(const ExecutiveBenchConfig& config) {
  ExecutiveBenchReport report;
  report.config = config;
  if (report.config.budget_ns <= 0) report.config.budget_ns = config.period_ns / 2;
  report.kernel = rt::read_kernel_info();

  std::thread loop([&report] {
    const ExecutiveBenchConfig& cfg = report.config;
    rt::MonotonicClock clock;
    rt::Executive executive(clock);
    SyntheticLoadStage stage(cfg.load_ns);
    rt::Status s = executive.configure({.period_ns = cfg.period_ns});
    if (s) s = executive.add_stage({.name = "synthetic_load", .budget_ns = cfg.budget_ns}, stage);
    if (s) s = executive.activate(&cfg.rt, &report.rt_setup);
    if (!s) {
      report.error = s.message();
      return;
    }
    const int64_t start = clock.now_ns();
    executive.run_ticks(cfg.ticks);
    report.wall_s = rt::ns_to_s(clock.now_ns() - start);
    if (rt::Status d = executive.deactivate(); !d) report.error = d.message();
    report.ticks = executive.ticks_run();
    report.misses = executive.total_misses();
    report.cycle_slips = executive.cycle_slips();
    report.wakeup_latency = executive.wakeup_latency();
    report.stage_time = executive.stage_stats(0).time_hist;
  });
  loop.join();
  return report;
}

}  // namespace ahead::firmware
