#include "rt/executive.hpp"

namespace ahead::rt {

Status Executive::configure(const ExecutiveConfig& config) noexcept {
  if (state_ == State::kActive) return {StatusCode::kInvalidArgument, "configure() while active"};
  if (config.period_ns <= 0) return {StatusCode::kInvalidArgument, "period must be positive"};
  config_ = config;
  stage_count_ = 0;
  reset_stats();
  state_ = State::kConfigured;
  return Status::ok();
}

Status Executive::add_stage(const StageSpec& spec, Stage& stage) noexcept {
  if (state_ != State::kConfigured) return {StatusCode::kInvalidArgument, "add_stage() needs the configured state"};
  if (stage_count_ == kMaxStages) return {StatusCode::kCapacity, "too many stages"};
  if (spec.divisor == 0 || spec.phase >= spec.divisor) {
    return {StatusCode::kInvalidArgument, "stage divisor must be >= 1 and phase < divisor"};
  }
  Entry& entry = stages_[stage_count_++];
  entry.spec = spec;
  entry.stage = &stage;
  entry.stats = StageStats{};
  return Status::ok();
}

Status Executive::activate(const RtSetupRequest* rt_request, RtSetupReport* rt_report) noexcept {
  if (state_ != State::kConfigured) return {StatusCode::kInvalidArgument, "activate() needs the configured state"};
  rt_report_ = rt_request ? apply_rt_setup(*rt_request) : RtSetupReport{};
  if (rt_report) *rt_report = rt_report_;
  start_ns_ = clock_.now_ns();
  tick_ = 0;
  state_ = State::kActive;
  return Status::ok();
}

bool Executive::step() noexcept {
  if (state_ != State::kActive) return false;
  const int64_t period = config_.period_ns;
  int64_t release = next_release_ns();
  const int64_t now = clock_.now_ns();
  if (now > release) {
    // The previous tick ran past this release: skip every release already gone.
    const uint64_t skipped = static_cast<uint64_t>((now - release + period - 1) / period);
    tick_ += skipped;
    cycle_slips_ += skipped;
    release += static_cast<int64_t>(skipped) * period;
    if (config_.log)
      config_.log->push(LogLevel::kWarn, release, "cycle slip: the last tick ran late, {} releases skipped", skipped);
  }
  const int64_t wake = clock_.sleep_until_ns(release);
  wakeup_latency_.record(wake - release);
  const TickInfo info{tick_, release, wake};

  const Clock& timer = config_.stage_timer ? *config_.stage_timer : clock_;
  const bool separate_timer = &timer != &clock_;
  int64_t tick_compute_ns = 0, group_compute_ns = 0;
  bool group_ran = false;
  for (size_t i = 0; i < stage_count_; ++i) {
    Entry& entry = stages_[i];
    if (tick_ % entry.spec.divisor != entry.spec.phase) continue;
    const int64_t sched_start = clock_.now_ns();
    const int64_t timer_start = separate_timer ? timer.now_ns() : sched_start;
    entry.stage->run(info);
    const int64_t sched_run_ns = clock_.now_ns() - sched_start;
    const bool overrun = entry.spec.budget_ns > 0 && sched_run_ns > entry.spec.budget_ns;
    StageStats& stats = entry.stats;
    if (overrun) {
      ++stats.overruns;
      entry.stage->on_overrun(entry.spec.overrun);
    } else {
      entry.stage->commit();
    }
    const int64_t stage_ns = (separate_timer ? timer.now_ns() : clock_.now_ns()) - timer_start;

    if (!entry.spec.simulator) tick_compute_ns += stage_ns;
    if (entry.spec.grouped) {
      group_compute_ns += stage_ns;
      group_ran = true;
    }
    ++stats.runs;
    stats.last_time_ns = stage_ns;
    stats.last_tick = tick_;
    stats.time_ns.add(static_cast<double>(stage_ns));
    stats.time_hist.record(stage_ns);
    if (overrun || (entry.spec.budget_ns > 0 && stage_ns > entry.spec.budget_ns)) ++stats.misses;
    // An overrun is logged at the 1st, 2nd, 4th, 8th ... one of a stage, so a stage that
    // overruns on every tick does not flood the log (the count says how many there were).
    // A miss on the measuring clock alone changes nothing and is only counted (in
    // lockstep the host's timing would make the log differ from run to run).
    if (overrun && config_.log && (stats.overruns & (stats.overruns - 1)) == 0) {
      config_.log->push(LogLevel::kWarn, release, "stage {} over budget ({} overruns): {:.3f} ms > {:.3f} ms, {}",
                        entry.spec.name, stats.overruns, static_cast<double>(sched_run_ns) * 1e-6,
                        static_cast<double>(entry.spec.budget_ns) * 1e-6,
                        entry.spec.overrun == OverrunPolicy::kDropResult ? "result dropped" : "previous result kept");
    }
  }
  tick_compute_.record(tick_compute_ns);
  tick_response_.record(clock_.now_ns() - release);
  if (group_ran) group_compute_.record(group_compute_ns);
  ++tick_;
  ++ticks_run_;
  return true;
}

void Executive::run_ticks(uint64_t ticks) noexcept {
  for (uint64_t i = 0; i < ticks && step(); ++i) {
  }
}

void Executive::run_until(const std::atomic<bool>& stop) noexcept {
  while (!stop.load(std::memory_order_acquire) && step()) {
  }
}

Status Executive::deactivate() noexcept {
  if (state_ != State::kActive) return {StatusCode::kInvalidArgument, "deactivate() while not active"};
  release_rt_setup(rt_report_);
  state_ = State::kConfigured;
  return Status::ok();
}

void Executive::reset_stats() noexcept {
  for (size_t i = 0; i < stage_count_; ++i) stages_[i].stats = StageStats{};
  wakeup_latency_.reset();
  tick_compute_.reset();
  tick_response_.reset();
  group_compute_.reset();
  ticks_run_ = 0;
  cycle_slips_ = 0;
}

uint64_t Executive::total_misses() const noexcept {
  uint64_t misses = 0;
  for (size_t i = 0; i < stage_count_; ++i) misses += stages_[i].stats.misses;
  return misses;
}

uint64_t Executive::total_overruns() const noexcept {
  uint64_t overruns = 0;
  for (size_t i = 0; i < stage_count_; ++i) overruns += stages_[i].stats.overruns;
  return overruns;
}

}  // namespace ahead::rt
