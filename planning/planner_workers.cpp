#include "planning/planner_workers.hpp"

#include <algorithm>
#include <chrono>
#include <exception>
#include <stdexcept>

namespace ahead::planning {

const char* planner_status_name(PlannerStatus status) {
  switch (status) {
    case PlannerStatus::kOk: return "ok";
    case PlannerStatus::kNoOption: return "no option";
    case PlannerStatus::kBackendError: return "backend error";
    case PlannerStatus::kInvalidAnswer: return "invalid answer";
    case PlannerStatus::kReplayMismatch: return "replay_mismatch";
  }
  return "?";
}

void OfflineBrainPolicy::reset(const hal::Mission& mission) {
  mission_ = mission;
  memory_ = BrainMemory{};
}

PlannerStatus OfflineBrainPolicy::decide(const DecisionContext& context, BrainDecision& out) {
  out = brain_.decide(context, mission_, memory_);
  if (out.kind == BrainDecision::Kind::kStop) {
    reason_ = "the goal is reached";
  } else if (out.kind == BrainDecision::Kind::kPath) {
    reason_ = std::string("the most progress along the route for its risk (") +
              (context.risk_available ? risk_level_name(context.options[out.choice].summary.level) : "not given") + ")";
  }
  return out.kind == BrainDecision::Kind::kNone ? PlannerStatus::kNoOption : PlannerStatus::kOk;
}

DecisionContext CerebellumRequest::as_context() const noexcept {
  DecisionContext context;
  context.id = context_id;
  context.stamp_ns = stamp_ns;
  context.pose = pose;
  context.speed_mps = speed_mps;
  context.risk_available = risk_available;
  context.options.push_back(option);
  context.people = people;
  return context;
}

PlannerStatus OfflineCerebellumPolicy::write(const CerebellumRequest& request, Script& out) {
  out = cerebellum_.write(request.as_context(), 0);
  return validate_script(out) == ScriptError::kNone ? PlannerStatus::kOk : PlannerStatus::kInvalidAnswer;
}

namespace {
float seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<float>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

void PlannerWorkers::start(const PlannerTiming& timing, const hal::Mission& mission, std::unique_ptr<BrainPolicy> brain,
                           std::vector<std::unique_ptr<CerebellumPolicy>> cerebellum_policies) {
  stop();
  timing_ = timing;
  brain_ = std::move(brain);
  brain_->reset(mission);
  cerebellum_ = std::move(cerebellum_policies);
  decision_.clear();
  stop_.store(false);
  brain_throw_from_job_.store(kNever);
  for (auto& h : hang_from_job_) h.store(kNever);
  brain_jobs_ = 0;
  cerebellum_jobs_.fill(0);
  diverged_.store(false);
  {
    std::lock_guard lock(requests_mutex_);
    brain_requests_ = cerebellum_requests_ = PlannerRequestStats{};
    fault_.clear();
    divergence_.clear();
  }
  brain_channel_.configure(timing.mode, timing.brain_latency_ns);
  for (size_t k = 0; k < kMaxPaths; ++k) {
    // Serial: path k's script comes after the k scripts before it.
    const int64_t latency = timing.cerebellum_latency_ns * (timing.serial ? static_cast<int64_t>(k + 1) : 1);
    cerebellum_channels_[k].configure(timing.mode, latency);
  }
  threads_.emplace_back([this] { run_brain(); });
  if (timing.serial) {
    threads_.emplace_back([this] { run_cerebellum(0, kMaxPaths); });
  } else {
    for (size_t k = 0; k < kMaxPaths; ++k) threads_.emplace_back([this, k] { run_cerebellum(k, 1); });
  }
}

void PlannerWorkers::stop() {
  if (threads_.empty()) return;
  stop_.store(true, std::memory_order_release);
  stop_.notify_all();  // an injected hang waits on it
  if (brain_) brain_->abort();
  for (auto& policy : cerebellum_) policy->abort();
  brain_channel_.wake();
  for (auto& c : cerebellum_channels_) c.wake();
  for (auto& t : threads_) t.join();
  threads_.clear();
}

bool PlannerWorkers::healthy() const noexcept {
  if (!brain_channel_.worker_alive()) return false;
  for (const auto& c : cerebellum_channels_) {
    if (!c.worker_alive()) return false;
  }
  return true;
}

std::string PlannerWorkers::fault() const {
  std::lock_guard lock(requests_mutex_);
  return fault_;
}

int64_t PlannerWorkers::oldest_request_age_ns(int64_t now_ns) const noexcept {
  int64_t age = 0;
  auto consider = [&](const auto& channel) {
    if (channel.busy()) age = std::max(age, now_ns - channel.submitted_ns());
  };
  consider(brain_channel_);
  for (const auto& c : cerebellum_channels_) consider(c);
  return age;
}

void PlannerWorkers::inject_hang() noexcept {
  if (timing_.mode == rt::TimingMode::kLockstep) {
    brain_channel_.hang();
    for (auto& c : cerebellum_channels_) c.hang();
    return;
  }
  hang_from_job_[0].store(brain_channel_.submitted() + 1, std::memory_order_release);
  for (size_t k = 0; k < kMaxPaths; ++k)
    hang_from_job_[1 + k].store(cerebellum_channels_[k].submitted() + 1, std::memory_order_release);
}

void PlannerWorkers::maybe_hang(size_t channel, uint64_t job) {
  if (timing_.mode != rt::TimingMode::kRealTime || job < hang_from_job_[channel].load(std::memory_order_acquire))
    return;
  while (!stop_.load(std::memory_order_acquire)) stop_.wait(false, std::memory_order_acquire);
}

template <class Body, class Channel>
void PlannerWorkers::contain(const char* role, Body body, Channel* channels, size_t count,
                             PlannerRequestStats& stats) noexcept {
  try {
    body();
  } catch (const std::exception& e) {
    on_death(role, e.what(), channels, count, stats);
  } catch (...) {
    on_death(role, "unknown exception", channels, count, stats);
  }
}

template <class Channel>
void PlannerWorkers::on_death(const char* role, const char* what, Channel* channels, size_t count,
                              PlannerRequestStats& stats) noexcept {
  try {  // first: whoever sees the worker dead may ask why
    std::lock_guard lock(requests_mutex_);
    const std::string detail = std::string(role) + " worker died: " + what;  // may throw: caught below
    count_request(PlannerStatus::kBackendError, detail, stats);
    if (fault_.empty()) fault_ = detail;
  } catch (...) {  // out of memory even here: the closed channels are what counts
  }
  for (size_t k = 0; k < count; ++k) {
    PlannerAck failed = channels[k].result_buffer();  // its context id (written before the policy ran)
    failed.status = PlannerStatus::kBackendError;
    channels[k].close(&failed);  // used only for the request the thread was on
  }
}

std::string PlannerWorkers::divergence() const {
  std::lock_guard lock(requests_mutex_);
  return divergence_;
}

PromptStats PlannerWorkers::brain_prompts() const { return brain_ ? brain_->prompt_stats() : PromptStats{}; }

PlannerRequestStats PlannerWorkers::brain_requests() const {
  std::lock_guard lock(requests_mutex_);
  return brain_requests_;
}

PlannerRequestStats PlannerWorkers::cerebellum_requests() const {
  std::lock_guard lock(requests_mutex_);
  return cerebellum_requests_;
}

void PlannerWorkers::count_request(PlannerStatus status, const std::string& detail, PlannerRequestStats& stats) {
  ++stats.requests;
  if (!planner_failed(status)) return;
  const std::string what = detail.empty() ? std::string(planner_status_name(status)) : detail;
  if (stats.failures++ == 0) stats.first_error = what;
  if (status == PlannerStatus::kReplayMismatch) {
    if (divergence_.empty()) divergence_ = what;  // the first: the later ones follow from it
    // Before the worker publishes its answer (release/acquire through the channel).
    diverged_.store(true, std::memory_order_release);
  }
}

void PlannerWorkers::run_brain() {
  contain(
      "Brain", [this] { brain_loop(); }, &brain_channel_, 1, brain_requests_);
}

void PlannerWorkers::brain_loop() {
  while (const DecisionContext* context = brain_channel_.wait_for_request(stop_)) {
    const auto t0 = std::chrono::steady_clock::now();
    BrainDecision d;
    PlannerAck& ack = brain_channel_.result_buffer();
    ack.context_id = context->id;
    const uint64_t job = ++brain_jobs_;
    if (job >= brain_throw_from_job_.load(std::memory_order_acquire)) {
      brain_throw_from_job_.store(kNever);
      throw std::runtime_error("injected fault (worker-throw)");
    }
    maybe_hang(0, job);
    if (stop_.load(std::memory_order_acquire)) return;
    if (instruction_.version() != instruction_seen_) {
      rt::FixedString<1023> text;
      while (instruction_.try_read(text, &instruction_seen_) == rt::SlotRead::kBusy) std::this_thread::yield();
      brain_->set_instruction(text.view());
    }
    ack.status = brain_->decide(*context, d);
    {
      std::lock_guard lock(requests_mutex_);
      count_request(ack.status, ack.status == PlannerStatus::kOk ? std::string() : brain_->last_error(),
                    brain_requests_);
    }
    if (ack.status == PlannerStatus::kOk) {
      d.context_id = context->id;
      BrainReason reason;
      reason.context_id = context->id;
      reason.text.assign(brain_->reason());
      brain_reason_.write(reason);
      decision_.publish(d);
    }
    ack.latency_s = seconds_since(t0);
    brain_channel_.publish();
  }
}

void PlannerWorkers::run_cerebellum(size_t first, size_t count) {
  contain(
      "Cerebellum", [this, first, count] { cerebellum_loop(first, count); }, &cerebellum_channels_[first], count,
      cerebellum_requests_);
}

void PlannerWorkers::cerebellum_loop(size_t first, size_t count) {
  CerebellumPolicy& policy = *cerebellum_[first % cerebellum_.size()];
  // Serial mode serves the channels in order, path 0 first; parallel mode one channel.
  for (size_t k = first;; k = first + (k - first + 1) % count) {
    CerebellumChannel& channel = cerebellum_channels_[k];
    const CerebellumRequest* request = channel.wait_for_request(stop_);
    if (request == nullptr) return;
    const auto t0 = std::chrono::steady_clock::now();
    const uint64_t job = ++cerebellum_jobs_[k];
    PlannerAck& ack = channel.result_buffer();
    ack.context_id = request->context_id;
    if (!request->has_option) {
      ack.status = PlannerStatus::kNoOption;
    } else {
      ScriptRecord record;
      record.context_id = request->context_id;
      record.path_index = request->option_index;
      record.path = request->option.path;
      maybe_hang(1 + k, job);
      if (stop_.load(std::memory_order_acquire)) return;
      ack.status = policy.write(*request, record.script);
      if (ack.status == PlannerStatus::kOk) scripts_.write(k, record);
      std::lock_guard lock(requests_mutex_);
      count_request(ack.status, ack.status == PlannerStatus::kOk ? std::string() : policy.last_error(),
                    cerebellum_requests_);
    }
    ack.latency_s = seconds_since(t0);
    channel.publish();
  }
}

}  // namespace ahead::planning
