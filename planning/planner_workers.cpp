#include "planning/planner_workers.hpp"

#include <chrono>

namespace ahead::planning {

const char* planner_status_name(PlannerStatus status) {
  switch (status) {
    case PlannerStatus::kOk: return "ok";
    case PlannerStatus::kNoOption: return "no option";
    case PlannerStatus::kBackendError: return "backend error";
    case PlannerStatus::kInvalidAnswer: return "invalid answer";
  }
  return "?";
}

void OfflineBrainPolicy::reset(const hal::Mission& mission) {
  mission_ = mission;
  memory_ = BrainMemory{};
}

PlannerStatus OfflineBrainPolicy::decide(const DecisionContext& context, BrainDecision& out) {
  out = brain_.decide(context, mission_, memory_);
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
  {
    std::lock_guard lock(requests_mutex_);
    brain_requests_ = cerebellum_requests_ = PlannerRequestStats{};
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
  brain_channel_.wake();
  for (auto& c : cerebellum_channels_) c.wake();
  for (auto& t : threads_) t.join();
  threads_.clear();
}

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
  if (status != PlannerStatus::kBackendError && status != PlannerStatus::kInvalidAnswer) return;
  if (stats.failures++ == 0) stats.first_error = detail.empty() ? planner_status_name(status) : detail;
}

void PlannerWorkers::run_brain() {
  while (const DecisionContext* context = brain_channel_.wait_for_request(stop_)) {
    const auto t0 = std::chrono::steady_clock::now();
    BrainDecision d;
    PlannerAck& ack = brain_channel_.result_buffer();
    ack.context_id = context->id;
    ack.status = brain_->decide(*context, d);
    {
      std::lock_guard lock(requests_mutex_);
      count_request(ack.status, ack.status == PlannerStatus::kOk ? std::string() : brain_->last_error(),
                    brain_requests_);
    }
    if (ack.status == PlannerStatus::kOk) {
      d.context_id = context->id;
      decision_.publish(d);
    }
    ack.latency_s = seconds_since(t0);
    brain_channel_.publish();
  }
}

void PlannerWorkers::run_cerebellum(size_t first, size_t count) {
  CerebellumPolicy& policy = *cerebellum_[first % cerebellum_.size()];
  // Serial mode serves the channels in order, path 0 first; parallel mode one channel.
  for (size_t k = first;; k = first + (k - first + 1) % count) {
    CerebellumChannel& channel = cerebellum_channels_[k];
    const CerebellumRequest* request = channel.wait_for_request(stop_);
    if (request == nullptr) return;
    const auto t0 = std::chrono::steady_clock::now();
    PlannerAck& ack = channel.result_buffer();
    ack.context_id = request->context_id;
    if (!request->has_option) {
      ack.status = PlannerStatus::kNoOption;
    } else {
      ScriptRecord record;
      record.context_id = request->context_id;
      record.path_index = request->option_index;
      record.path = request->option.path;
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
