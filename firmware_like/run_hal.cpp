#include "firmware_like/run_hal.hpp"

#include <bit>
#include <cstdio>

namespace ahead::firmware {
namespace {

HalCall call_of(HalCallKind kind, const rt::Status& status) noexcept {
  HalCall c;
  c.kind = kind;
  c.status = status.code();
  if (!status) c.message.assign(status.message());
  return c;
}

bool same_command(const hal::VelocityCommand& a, const hal::VelocityCommand& b) {
  return a.stamp_ns == b.stamp_ns && std::bit_cast<uint64_t>(a.linear_mps) == std::bit_cast<uint64_t>(b.linear_mps) &&
         std::bit_cast<uint64_t>(a.angular_radps) == std::bit_cast<uint64_t>(b.angular_radps) &&
         a.stop_episode == b.stop_episode;
}

std::string command_text(const hal::VelocityCommand& c) {
  char text[128];
  std::snprintf(text, sizeof text, "{t=%lld ns, %.17g m/s, %.17g rad/s%s}", static_cast<long long>(c.stamp_ns),
                c.linear_mps, c.angular_radps, c.stop_episode ? ", stop" : "");
  return text;
}

}  // namespace

std::string describe_tick(const TickRecord& tick) {
  char text[64];
  std::snprintf(text, sizeof text, "tick %llu (t=%.3f s)", static_cast<unsigned long long>(tick.tick),
                static_cast<double>(tick.release_ns) * 1e-9);
  return text;
}

// ---- recording ----

rt::Status RecordingSensors::read_panorama(hal::PanoramaFrame& frame) noexcept {
  const rt::Status s = inner_.read_panorama(frame);
  HalCall c = call_of(HalCallKind::kReadPanorama, s);
  if (s) {
    c.frame_sequence = frame.sequence;
    recorder_.note_frame(frame);
  }
  recorder_.note_call(c);
  return s;
}

rt::Status RecordingBase::note(HalCallKind kind, rt::Status status) noexcept {
  recorder_.note_call(call_of(kind, status));
  return status;
}

rt::Status RecordingBase::send_velocity(const hal::VelocityCommand& command) noexcept {
  const rt::Status s = inner_.send_velocity(command);
  HalCall c = call_of(HalCallKind::kSendVelocity, s);
  c.command = command;
  recorder_.note_call(c);
  return s;
}

rt::Status RecordingBase::read_odometry(hal::OdometrySample& out) noexcept {
  const rt::Status s = inner_.read_odometry(out);
  HalCall c = call_of(HalCallKind::kReadOdometry, s);
  c.odometry = out;  // on failure what the caller's sample holds (the previous one): replayed the same
  recorder_.note_call(c);
  return s;
}

rt::Status RecordingBase::read_status(hal::BaseStatus& out) noexcept {
  const rt::Status s = inner_.read_status(out);
  HalCall c = call_of(HalCallKind::kReadStatus, s);
  c.base_status = out;
  recorder_.note_call(c);
  return s;
}

// ---- replay ----

ReplayHal::ReplayHal(const RunRecording& recording, const hal::CameraSpec& camera, const hal::BaseLimits& limits,
                     int64_t command_timeout_ns)
    : recording_(recording), camera_(camera), limits_(limits), command_timeout_ns_(command_timeout_ns) {}

void ReplayHal::diverge(std::string why) noexcept {
  if (divergence_.empty()) divergence_ = std::move(why);
}

rt::Status ReplayHal::status_of(const HalCall& call) noexcept {
  if (call.status == rt::StatusCode::kOk) return rt::Status::ok();
  return {call.status, call.message.c_str()};  // the recording outlives the replay
}

const HalCall* ReplayHal::next(HalCallKind kind) noexcept {
  if (finished() || diverged()) return nullptr;
  const TickRecord& tick = recording_.ticks[tick_];
  if (call_ >= tick.call_count) {
    diverge(describe_tick(tick) + ": the controller called " + hal_call_name(kind) + " after the " +
            std::to_string(tick.call_count) + " HAL calls the recording has");
    return nullptr;
  }
  const HalCall& c = tick.calls[call_];
  if (c.kind != kind) {
    diverge(describe_tick(tick) + ": HAL call " + std::to_string(call_ + 1) + " is " + hal_call_name(kind) +
            ", the recording's is " + hal_call_name(c.kind));
    return nullptr;
  }
  ++call_;
  return &c;
}

rt::Status ReplayHal::simple(HalCallKind kind) noexcept {
  if (finished()) return rt::Status::ok();
  const HalCall* c = next(kind);
  return c ? status_of(*c) : rt::Status{rt::StatusCode::kUnavailable, "replay diverged"};
}

rt::Status ReplayHal::send_velocity(const hal::VelocityCommand& command) noexcept {
  if (finished()) return rt::Status::ok();
  const HalCall* c = next(HalCallKind::kSendVelocity);
  if (c == nullptr) return {rt::StatusCode::kUnavailable, "replay diverged"};
  if (!same_command(command, c->command)) {
    diverge(describe_tick(recording_.ticks[tick_]) + ": the command to the base differs: recorded " +
            command_text(c->command) + ", replayed " + command_text(command));
  }
  return status_of(*c);
}

rt::Status ReplayHal::read_odometry(hal::OdometrySample& out) noexcept {
  if (finished()) return rt::Status::ok();  // (the caller's sample stays)
  const HalCall* c = next(HalCallKind::kReadOdometry);
  if (c == nullptr) return {rt::StatusCode::kUnavailable, "replay diverged"};
  out = c->odometry;
  return status_of(*c);
}

rt::Status ReplayHal::read_status(hal::BaseStatus& out) noexcept {
  if (finished()) return rt::Status::ok();
  const HalCall* c = next(HalCallKind::kReadStatus);
  if (c == nullptr) return {rt::StatusCode::kUnavailable, "replay diverged"};
  out = c->base_status;
  return status_of(*c);
}

rt::Status ReplayHal::read_panorama(hal::PanoramaFrame& frame) noexcept {
  if (finished()) return {rt::StatusCode::kUnavailable, "no new panorama (the recording has ended)"};
  const HalCall* c = next(HalCallKind::kReadPanorama);
  if (c == nullptr) return {rt::StatusCode::kUnavailable, "replay diverged"};
  if (!status_of(*c)) return status_of(*c);
  const TickRecord& tick = recording_.ticks[tick_];
  while (next_frame_ < recording_.frames.size() && recording_.frames[next_frame_].sequence < c->frame_sequence) {
    ++next_frame_;
  }
  if (next_frame_ >= recording_.frames.size() || recording_.frames[next_frame_].sequence != c->frame_sequence) {
    diverge(describe_tick(tick) + ": frame " + std::to_string(c->frame_sequence) + " is not in the recording");
    return {rt::StatusCode::kUnavailable, "replay diverged"};
  }
  std::string why;
  if (!decode_frame(recording_.frames[next_frame_], frame, why)) {
    diverge(describe_tick(tick) + ": " + why);
    return {rt::StatusCode::kDataError, "recorded frame unreadable"};
  }
  return rt::Status::ok();
}

ReplayTiming::ReplayTiming(const RunRecording& recording, ReplayHal& hal) : recording_(recording), hal_(hal) {
  for (const TickRecord& t : recording.ticks) {
    clock_reads_.insert(clock_reads_.end(), t.clock_reads.begin(), t.clock_reads.begin() + t.clock_read_count);
    polls_.insert(polls_.end(), t.polls.begin(), t.polls.begin() + t.poll_count);
    reads_end_.push_back(clock_reads_.size());
    polls_end_.push_back(polls_.size());
  }
}

std::string ReplayTiming::tick_text() const {
  return hal_.finished() ? std::string("after the last tick") : describe_tick(recording_.ticks[hal_.tick_index()]);
}

int64_t ReplayTiming::next_clock_read() noexcept {
  if (hal_.finished()) return last_read_;  // the shutdown reads on
  if (next_read_ >= reads_end_[hal_.tick_index()]) {
    hal_.diverge(tick_text() + ": the replay read the loop's clock more often than the recorded run");
    return last_read_;
  }
  return last_read_ = clock_reads_[next_read_++];
}

rt::PollOutcome ReplayTiming::replay_poll(uint32_t channel) noexcept {
  if (hal_.finished()) return rt::PollOutcome::kNotDone;  // the shutdown's
  if (next_poll_ >= polls_end_[hal_.tick_index()]) {
    hal_.diverge(tick_text() + ": the replay polled worker channel " + std::to_string(channel) +
                 " where the recorded run made no further worker poll");
    return rt::PollOutcome::kNotDone;
  }
  const uint32_t recorded_channel = polls_[next_poll_] & (kMaxTracedChannels - 1);
  const auto outcome = static_cast<rt::PollOutcome>(polls_[next_poll_] >> 6);
  if (recorded_channel != channel || outcome == rt::PollOutcome::kDied) {
    hal_.diverge(tick_text() + ": the replay polled worker channel " + std::to_string(channel) +
                 " where the recorded run " +
                 (outcome == rt::PollOutcome::kDied ? "saw a worker die on channel " : "polled channel ") +
                 std::to_string(recorded_channel));
    return rt::PollOutcome::kNotDone;
  }
  ++next_poll_;
  return outcome;
}

bool ReplayTiming::replay_died(uint32_t channel) noexcept {
  if (hal_.finished() || next_poll_ >= polls_end_[hal_.tick_index()] ||
      polls_[next_poll_] != (channel | static_cast<uint32_t>(rt::PollOutcome::kDied) << 6))
    return false;
  ++next_poll_;
  return true;
}

void ReplayTiming::replay_stuck(uint32_t channel) noexcept {
  hal_.diverge(tick_text() + ": the replay's worker on channel " + std::to_string(channel) + " did not answer within " +
               std::to_string(rt::PollTrace::kReplayWaitMs / 1000) + " s where the recorded one had");
}

void ReplayTiming::end_tick() noexcept {
  if (hal_.finished()) return;
  const size_t t = hal_.tick_index();
  if (next_read_ != reads_end_[t]) {
    hal_.diverge(tick_text() + ": the replay read the loop's clock " + std::to_string(reads_end_[t] - next_read_) +
                 " times less than the recorded run");
  } else if (next_poll_ != polls_end_[t]) {
    hal_.diverge(tick_text() + ": the recorded run made worker polls the replay did not (the next on channel " +
                 std::to_string(polls_[next_poll_] & (kMaxTracedChannels - 1)) + ")");
  }
}

void ReplayHal::end_tick() noexcept {
  if (finished()) return;
  const TickRecord& tick = recording_.ticks[tick_];
  if (!diverged() && call_ != tick.call_count) {
    diverge(describe_tick(tick) + ": the controller made " + std::to_string(call_) + " HAL calls, the recording has " +
            std::to_string(tick.call_count) + " (the next: " + hal_call_name(tick.calls[call_].kind) + ")");
  }
  ++tick_;
  call_ = 0;
}

}  // namespace ahead::firmware
