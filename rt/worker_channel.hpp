// WorkerChannel: one request in flight from the loop to a non-RT worker thread, and its
// result back. The loop side is wait-free in real-time mode: submit() refuses (and
// counts) while the worker is busy, poll() takes a finished result if there is one.
//
// Lockstep mode (simulated clock) models the worker's latency instead of measuring it:
// a result becomes visible exactly at submit time + modelled latency, and if the worker
// has not finished by then in wall time the loop waits for it (the simulated clock
// stands still meanwhile), so a run is bit-identical whatever the host's load.
//
// Ownership passes through one atomic state word: the request belongs to the worker
// from kRequested to kDone, the result to the loop from kDone until the next submit.
// A worker that dies close()s its channel, so the loop never waits for it (lockstep
// included) and submits nothing more; hang() models a worker that never answers.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <thread>
#include <type_traits>

namespace ahead::rt {

enum class TimingMode : uint8_t { kRealTime, kLockstep };

// Real time's timing-dependent decisions of a channel, for bit-exact replay of a
// recorded run: what a poll() with a request in flight found (the result not done yet,
// done, or the channel closed by a dying worker), and the first worker_alive() that
// found the worker gone. Recording notes each; replay answers them from the recording,
// waiting for the replay's worker where the recording says it had finished (or died).
// Loop thread only.
enum class PollOutcome : uint8_t { kNotDone = 0, kTook = 1, kClosed = 2, kDied = 3 };
class PollTrace {
 public:
  virtual ~PollTrace() = default;
  virtual bool replaying() const noexcept = 0;
  virtual void note(uint32_t channel, PollOutcome outcome) noexcept = 0;  // recording
  // Replay: the recorded outcome of this channel's poll (kNotDone, kTook or kClosed).
  virtual PollOutcome replay_poll(uint32_t channel) noexcept = 0;
  // Replay: true (and consumed) when the recording's next decision is this channel's death.
  virtual bool replay_died(uint32_t channel) noexcept = 0;
  // Replay: the replay's worker did not answer (or die) within kReplayWaitMs where the
  // recorded one had: a divergence.
  virtual void replay_stuck(uint32_t channel) noexcept = 0;
  static constexpr int kReplayWaitMs = 10'000;
};

template <typename Request, typename Result>
class WorkerChannel {
  static_assert(std::is_trivially_copyable_v<Request> && std::is_trivially_copyable_v<Result>);
  enum State : uint32_t { kIdle, kRequested, kWorking, kDone, kClosed };
  static_assert(std::atomic<uint32_t>::is_always_lock_free);

 public:
  // Set-up time (no worker running): also reopens a closed channel.
  void configure(TimingMode mode, int64_t modelled_latency_ns, int64_t worker_poll_ns = 1'000'000) {
    state_.store(kIdle);
    closed_.store(false);
    hung_ = dead_seen_ = in_flight_ = death_traced_ = false;
    mode_ = mode;
    latency_ns_ = modelled_latency_ns;
    poll_ns_ = worker_poll_ns;
  }

  // Real time: trace the polls (recording or replay); null: none. Set-up time.
  void set_poll_trace(PollTrace* trace, uint32_t channel) noexcept {
    trace_ = trace;
    trace_channel_ = channel;
  }

  // Loop side ---------------------------------------------------------------------
  // The request buffer to fill before submit() (only while !busy()).
  Request& request_buffer() noexcept { return request_; }
  // Busy while a request is in flight, and for good once closed.
  bool busy() const noexcept { return state_.load(std::memory_order_acquire) != kIdle; }
  // Hands request_buffer() to the worker; false (counted) while a request is in flight.
  bool submit(int64_t now_ns) noexcept {
    uint32_t idle = kIdle;
    if (!state_.compare_exchange_strong(idle, kRequested)) {
      ++refused_;
      return false;
    }
    if (closed_.load()) {  // closed meanwhile (seq_cst: close() sets the flag before its exchange)
      state_.store(kClosed);
      ++refused_;
      return false;
    }
    submitted_ns_ = now_ns;  // loop side only (the worker does not read it)
    ++submitted_;
    in_flight_ = true;
    if (mode_ == TimingMode::kLockstep) wake();  // lockstep is not real time: a futex wake is fine
    return true;
  }
  // The result visible at now_ns, if a new one is: true and out filled.
  bool poll(int64_t now_ns, Result& out) noexcept {
    uint32_t s = state_.load(std::memory_order_acquire);
    if (s == kIdle) return false;
    if (trace_ != nullptr && mode_ == TimingMode::kRealTime) [[unlikely]]
      s = traced_state(s);
    if (s == kClosed) {  // died; with a request in flight, seen dead when its answer was due
      if (in_flight_ && (mode_ == TimingMode::kRealTime || now_ns >= submitted_ns_ + latency_ns_)) dead_seen_ = true;
      return false;
    }
    if (hung_) return false;
    if (mode_ == TimingMode::kLockstep) {
      if (now_ns < submitted_ns_ + latency_ns_) return false;
      while (s != kDone) {   // the worker is late in wall time: the simulation waits
        if (s == kClosed) {  // ... unless it died: seen now, at the modelled time
          dead_seen_ = true;
          return false;
        }
        state_.wait(s, std::memory_order_acquire);
        s = state_.load(std::memory_order_acquire);
      }
    } else if (s != kDone) {
      return false;
    }
    out = result_;
    in_flight_ = false;
    state_.store(kIdle);
    if (closed_.load()) {  // its last answer (a submit() in between sees the flag and gives up)
      state_.store(kClosed);
      dead_seen_ = true;
    }
    return true;
  }
  // Loop side: false once the worker is known dead. Real time: as soon as it closed the
  // channel. Lockstep: when poll() met the closed channel where the request's answer was
  // due, so the moment is the same on every run.
  bool worker_alive() const noexcept {
    if (mode_ == TimingMode::kLockstep) return !dead_seen_;
    if (trace_ != nullptr) [[unlikely]]
      return traced_alive();
    return !closed_.load(std::memory_order_acquire);
  }
  // From now on no result becomes visible (fault injection: a hung worker). Loop side.
  void hang() noexcept { hung_ = true; }
  int64_t submitted_ns() const noexcept { return submitted_ns_; }
  uint64_t submitted() const noexcept { return submitted_; }
  uint64_t refused() const noexcept { return refused_; }

 private:
  // Real time with a trace (out of line: the loop's usual path stays short).
  [[gnu::noinline]] bool traced_alive() const noexcept {
    if (!trace_->replaying()) {
      const bool alive = !closed_.load(std::memory_order_acquire);
      if (!alive && !death_traced_) trace_->note(trace_channel_, PollOutcome::kDied);
      death_traced_ = death_traced_ || !alive;
      return alive;
    }
    if (!death_traced_ && trace_->replay_died(trace_channel_)) {
      death_traced_ = true;
      // The replay's worker dies on the same request; until it has, submit() would not refuse.
      if (!replay_wait([this] { return closed_.load(std::memory_order_acquire); })) {
        trace_->replay_stuck(trace_channel_);
      }
    }
    return !death_traced_;
  }
  // Real time with a trace: the state poll() acts on, noted (recording) or the recorded
  // one (replay: waiting for the replay's worker to finish or die where the recorded run
  // found it so; kNotDone reads as working whatever the worker is at).
  [[gnu::noinline]] uint32_t traced_state(uint32_t s) noexcept {
    if (!trace_->replaying()) {
      trace_->note(trace_channel_, s == kDone     ? PollOutcome::kTook
                                   : s == kClosed ? PollOutcome::kClosed
                                                  : PollOutcome::kNotDone);
      return s;
    }
    if (trace_->replay_poll(trace_channel_) == PollOutcome::kNotDone) return kWorking;
    if (!replay_wait([&] {
          s = state_.load(std::memory_order_acquire);
          return s == kDone || s == kClosed;
        })) {
      trace_->replay_stuck(trace_channel_);
      return kWorking;
    }
    return s;
  }
  // Replay only (not real time): polls done() for up to PollTrace::kReplayWaitMs.
  template <typename Done>
  static bool replay_wait(Done done) noexcept {
    for (int i = 0; i < PollTrace::kReplayWaitMs * 10; ++i) {
      if (done()) return true;
      std::this_thread::sleep_for(std::chrono::microseconds(100));
    }
    return done();
  }

 public:
  // Worker side -------------------------------------------------------------------
  // Waits for a request (polling in real-time mode, so the loop never makes a wake-up
  // syscall); null when stop is set.
  const Request* wait_for_request(const std::atomic<bool>& stop) noexcept {
    for (;;) {
      // Read the wake-up count first: a submit() or wake() after this read changes it,
      // so the wait below cannot miss them.
      const uint32_t seen = wakeups_.load(std::memory_order_acquire);
      if (stop.load(std::memory_order_acquire)) return nullptr;
      if (state_.load(std::memory_order_acquire) == kRequested) {
        state_.store(kWorking, std::memory_order_release);
        return &request_;
      }
      if (mode_ == TimingMode::kLockstep) {
        wakeups_.wait(seen, std::memory_order_acquire);
      } else {
        std::this_thread::sleep_for(std::chrono::nanoseconds(poll_ns_));
      }
    }
  }
  Result& result_buffer() noexcept { return result_; }
  void publish() noexcept {
    state_.store(kDone, std::memory_order_release);
    state_.notify_all();
  }
  // The worker is gone (it died): a request in flight is answered with failure if given
  // (else never), and nothing more is accepted. Worker side, from the dying thread.
  void close(const Result* failure) noexcept {
    closed_.store(true);
    uint32_t s = state_.load();
    for (;;) {
      // A request this worker was on gets the failure; a result not yet taken stays for
      // the loop (poll() then closes); anything else closes now.
      const bool answer = s == kWorking && failure != nullptr;
      if (answer) result_ = *failure;  // the worker owns the result while kWorking
      const uint32_t next = answer || s == kDone ? kDone : kClosed;
      if (state_.compare_exchange_weak(s, next)) break;
    }
    state_.notify_all();
  }
  // Wakes a worker blocked in wait_for_request (after setting its stop flag).
  void wake() noexcept {
    wakeups_.fetch_add(1, std::memory_order_acq_rel);
    wakeups_.notify_all();
  }

 private:
  std::atomic<uint32_t> state_{kIdle};
  std::atomic<uint32_t> wakeups_{0};
  std::atomic<bool> closed_{false};
  bool hung_ = false;           // loop side only
  PollTrace* trace_ = nullptr;  // real time: record or replay (loop side)
  uint32_t trace_channel_ = 0;
  mutable bool death_traced_ = false;  // worker_alive() traced the worker's death (loop side)
  bool dead_seen_ = false;             // loop side only
  bool in_flight_ = false;             // loop side: submitted, answer not taken yet
  TimingMode mode_ = TimingMode::kRealTime;
  int64_t latency_ns_ = 0;
  int64_t poll_ns_ = 1'000'000;
  int64_t submitted_ns_ = 0;
  uint64_t submitted_ = 0;
  uint64_t refused_ = 0;
  Request request_{};
  Result result_{};
};

}  // namespace ahead::rt
