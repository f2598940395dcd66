// The planner threads: one Brain worker and the Cerebellum workers (one per candidate
// path in parallel mode, one for all paths in turn in serial mode, the paper's
// ablation). The loop hands each a request through a WorkerChannel (wait-free on the
// loop side); the Brain publishes its decision as one atomic word and each Cerebellum
// writes its script into its slot of the script pool, both tagged with the context id.
// The channel's acknowledgement tells the loop when the answer is visible: in lockstep
// mode exactly a modelled latency per role after the request (deterministic), in
// real-time mode when the thread is really done.
#pragma once

#include <array>
#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "hal/mission.hpp"
#include "planning/decision.hpp"
#include "planning/offline_planner.hpp"
#include "rt/fixed_string.hpp"
#include "rt/versioned_slot.hpp"
#include "rt/worker_channel.hpp"

namespace ahead::planning {

enum class PlannerStatus : uint8_t {
  kOk,
  kNoOption,       // nothing to plan for (empty option slot)
  kBackendError,   // the backend failed (timeout, HTTP, refusal, cut-off ...)
  kInvalidAnswer,  // the answer did not parse or is outside the allowed answers
  // Replay only: the run asked what the recording does not hold; it has diverged from the
  // recorded run and nothing after this is a replay of it (PlannerWorkers::diverged()).
  kReplayMismatch,
};
const char* planner_status_name(PlannerStatus status);
// The statuses counted as failed requests (kNoOption is not one: nothing was asked).
constexpr bool planner_failed(PlannerStatus status) noexcept {
  return status == PlannerStatus::kBackendError || status == PlannerStatus::kInvalidAnswer ||
         status == PlannerStatus::kReplayMismatch;
}

struct PlannerAck {
  uint64_t context_id = 0;
  PlannerStatus status = PlannerStatus::kOk;
  float latency_s = 0.0f;  // wall time the policy took
};

// What the workers saw of one role's requests in an episode (non-RT; for the report at
// its end): how many the policy got, how many failed, and the first failure's detail.
struct PlannerRequestStats {
  uint64_t requests = 0;
  uint64_t failures = 0;    // backend errors, invalid answers and replay mismatches
  std::string first_error;  // e.g. "http_error: HTTP 401: {...}"; empty without failures
};

// What a Cerebellum worker gets: the context of one option.
struct CerebellumRequest {
  uint64_t context_id = 0;
  int64_t stamp_ns = 0;
  hal::Pose2D pose;
  double speed_mps = 0.0;
  bool risk_available = true;
  bool has_option = false;
  uint8_t option_index = 0;
  PathOption option;
  rt::FixedVector<PersonNearby, kMaxContextPeople> people;
  // The one-option context the Cerebellum policies plan in (its option is index 0).
  DecisionContext as_context() const noexcept;
};

// What the Brain's requests carried (LLM policies; kept on the worker thread, read after
// stop()). Text tokens by the approximation of the history budget: 4 characters each.
struct PromptStats {
  uint64_t requests = 0;
  uint64_t text_tokens = 0;  // summed over the requests
  uint64_t text_tokens_max = 0;
  uint64_t images = 0;
  uint64_t image_bytes = 0;    // PNG bytes, summed
  uint64_t views_missing = 0;  // views no longer kept: sent blank, marked "no view"
  double render_s = 0.0;       // rendering and encoding the views, summed per request
  double render_s_max = 0.0;
};

// The Brain's reason for its decision about one context (telemetry: the Plan topic).
inline constexpr size_t kMaxBrainReasonBytes = 159;
struct BrainReason {
  uint64_t context_id = 0;
  rt::FixedString<kMaxBrainReasonBytes> text;
};

// The policies the workers run (offline, or an LLM backend); called on worker threads.
class BrainPolicy {
 public:
  virtual ~BrainPolicy() = default;
  virtual void reset(const hal::Mission& mission) = 0;  // a new episode
  // The operator's new instruction, for the decisions from now on (worker thread).
  virtual void set_instruction(std::string_view text) = 0;
  // The decision for the context (context_id set); status kOk or why not.
  virtual PlannerStatus decide(const DecisionContext& context, BrainDecision& out) = 0;
  // One line on the last failed decide() (empty: only the status is known).
  virtual std::string last_error() const { return {}; }
  // Why the last successful decide() chose what it did, one line (empty: not said).
  virtual std::string reason() const { return {}; }
  // Shutdown: make a decide() in progress return soon (abort its transfers). Any thread.
  virtual void abort() noexcept {}
  virtual PromptStats prompt_stats() const { return {}; }  // (the offline Brain asks nobody)
};

class CerebellumPolicy {
 public:
  virtual ~CerebellumPolicy() = default;
  // A validated script for request.option; status kOk or why not.
  virtual PlannerStatus write(const CerebellumRequest& request, Script& out) = 0;
  // One line on the last failed write() (empty: only the status is known).
  virtual std::string last_error() const { return {}; }
  virtual void abort() noexcept {}  // as BrainPolicy::abort()
};

// Offline (deterministic) policies.
class OfflineBrainPolicy final : public BrainPolicy {
 public:
  explicit OfflineBrainPolicy(const OfflineBrainParams& params = {}) : brain_(params) {}
  void reset(const hal::Mission& mission) override;
  void set_instruction(std::string_view text) override { mission_.instruction.assign(text); }
  PlannerStatus decide(const DecisionContext& context, BrainDecision& out) override;
  std::string reason() const override { return reason_; }

 private:
  OfflineBrain brain_;
  hal::Mission mission_;
  BrainMemory memory_;
  std::string reason_;
};

class OfflineCerebellumPolicy final : public CerebellumPolicy {
 public:
  explicit OfflineCerebellumPolicy(const OfflineCerebellumParams& params = {}) : cerebellum_(params) {}
  PlannerStatus write(const CerebellumRequest& request, Script& out) override;

 private:
  OfflineCerebellum cerebellum_;
};

struct PlannerTiming {
  rt::TimingMode mode = rt::TimingMode::kLockstep;
  int64_t brain_latency_ns = 1'500'000'000;     // modelled (lockstep); the paper's gpt-4o
  int64_t cerebellum_latency_ns = 800'000'000;  // modelled (lockstep); gpt-3.5-turbo
  bool serial = false;                          // one Cerebellum for all paths, in turn
};

class PlannerWorkers {
 public:
  using BrainChannel = rt::WorkerChannel<DecisionContext, PlannerAck>;
  using CerebellumChannel = rt::WorkerChannel<CerebellumRequest, PlannerAck>;

  ~PlannerWorkers() { stop(); }
  // Set-up (allocates, starts the threads). cerebellum_policies: one per worker thread
  // (kMaxPaths in parallel mode, 1 in serial mode) since a policy may keep state.
  void start(const PlannerTiming& timing, const hal::Mission& mission, std::unique_ptr<BrainPolicy> brain,
             std::vector<std::unique_ptr<CerebellumPolicy>> cerebellum_policies);
  // Bounded: aborts the policies' transfers in flight (and any injected hang), then joins.
  void stop();

  // Health (loop side, wait-free): false once a worker thread died. Every thread body
  // catches everything: the request in flight is answered kBackendError, the thread's
  // channels are closed, and the thread ends (its policy's state is not to be trusted).
  // Lockstep: from the tick its failed answer was due (rt::WorkerChannel::worker_alive).
  bool healthy() const noexcept;
  // Non-RT: what killed the first worker that died ("" while healthy).
  std::string fault() const;
  // Replay divergence (loop side, wait-free): true from the first request a policy answered
  // kReplayMismatch until the next start(). The run no longer replays its recording and
  // must end. Set on the worker thread as soon as the policy returns, before the answer
  // is published: a loop that has polled that answer sees it set (lockstep: possibly a
  // few ticks earlier, in wall time).
  bool diverged() const noexcept { return diverged_.load(std::memory_order_acquire); }
  // Non-RT: the first mismatch, as the policy's last_error() put it, e.g.
  // "replay_mismatch: FILE:LINE: replay mismatch for cerebellum context 12 path 3: ..."
  // ("" while not diverged).
  std::string divergence() const;
  // Age of the oldest request in flight at now_ns (0: none).
  int64_t oldest_request_age_ns(int64_t now_ns) const noexcept;

  // Fault injection (loop side). throw: the Brain worker throws inside its thread on the
  // first request submitted from now on. hang: requests from now on never come back
  // (lockstep: their answers never become visible; real time: the threads block on them
  // until stop()). Both pick the request by its number, not by when the worker happens to
  // take it, so a recorded real-time run and its replay fail on the same request.
  void inject_throw() noexcept {
    brain_throw_from_job_.store(brain_channel_.submitted() + 1, std::memory_order_release);
  }
  void inject_hang() noexcept;
  // The operator's new instruction (loop side, wait-free): the Brain's requests taken
  // from now on read it.
  void set_instruction(std::string_view text) noexcept { instruction_.write(rt::FixedString<1023>(text)); }
  // Real time, for record and replay (rt::PollTrace): channel 0 the Brain's, 1 + k the
  // Cerebellum's. Set-up time.
  void set_poll_trace(rt::PollTrace* trace) noexcept {
    brain_channel_.set_poll_trace(trace, 0);
    for (size_t k = 0; k < cerebellum_channels_.size(); ++k)
      cerebellum_channels_[k].set_poll_trace(trace, static_cast<uint32_t>(1 + k));
  }

  // Loop side.
  BrainChannel& brain_channel() { return brain_channel_; }
  CerebellumChannel& cerebellum_channel(size_t k) { return cerebellum_channels_[k]; }
  const BrainDecisionWord& decision() const { return decision_; }
  // The Brain's reason for its newest decision (wait-free; false while being written or
  // when none was given).
  bool brain_reason(BrainReason& out) const noexcept { return brain_reason_.try_read(out) == rt::SlotRead::kOk; }
  const ScriptPool& scripts() const { return scripts_; }
  const PlannerTiming& timing() const { return timing_; }
  // Non-RT (e.g. after stop()): the requests of this episode, per role.
  PlannerRequestStats brain_requests() const;
  PlannerRequestStats cerebellum_requests() const;
  PromptStats brain_prompts() const;  // after stop(): what the Brain's requests carried

 private:
  void run_brain();
  void brain_loop();
  void run_cerebellum(size_t first, size_t count);
  void cerebellum_loop(size_t first, size_t count);
  // Runs a thread body behind the exception barrier; on an exception the channels
  // [first, first + count) of role close with a kBackendError answer.
  template <class Body, class Channel>
  void contain(const char* role, Body body, Channel* channels, size_t count, PlannerRequestStats& stats) noexcept;
  template <class Channel>
  void on_death(const char* role, const char* what, Channel* channels, size_t count,
                PlannerRequestStats& stats) noexcept;
  // Worker side, real time: blocks until stop() when job (1, 2, ... of channel: 0 the
  // Brain's, 1 + k the Cerebellum's) is at or past an injected hang.
  void maybe_hang(size_t channel, uint64_t job);
  // Under requests_mutex_: counts the request and latches a replay divergence.
  void count_request(PlannerStatus status, const std::string& detail, PlannerRequestStats& stats);

  PlannerTiming timing_;
  std::unique_ptr<BrainPolicy> brain_;
  std::vector<std::unique_ptr<CerebellumPolicy>> cerebellum_;
  BrainChannel brain_channel_;
  std::array<CerebellumChannel, kMaxPaths> cerebellum_channels_;
  BrainDecisionWord decision_;
  ScriptPool scripts_;
  std::vector<std::thread> threads_;
  std::atomic<bool> stop_{false};
  static constexpr uint64_t kNever = UINT64_MAX;
  std::atomic<uint64_t> brain_throw_from_job_{kNever};
  std::array<std::atomic<uint64_t>, 1 + kMaxPaths> hang_from_job_{};  // real time; kNever: none
  uint64_t brain_jobs_ = 0;                                           // Brain thread
  std::array<uint64_t, kMaxPaths> cerebellum_jobs_{};                 // each channel's thread
  std::atomic<bool> diverged_{false};
  rt::VersionedSlot<rt::FixedString<1023>> instruction_;  // the operator's newest instruction
  rt::VersionedSlot<BrainReason> brain_reason_;           // written before the decision it explains
  uint64_t instruction_seen_ = 0;                         // its version the Brain has (Brain thread)
  static_assert(std::atomic<bool>::is_always_lock_free);
  std::string fault_;                  // under requests_mutex_
  std::string divergence_;             // under requests_mutex_
  mutable std::mutex requests_mutex_;  // worker threads only (the loop never takes it)
  PlannerRequestStats brain_requests_, cerebellum_requests_;
};

}  // namespace ahead::planning
