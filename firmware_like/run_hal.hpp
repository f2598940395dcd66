// The HAL side of run recordings: decorators that pass every call through to the real
// (or simulated) HAL and note it and its result in a RunRecorder, and the replayed HAL
// that answers the controller's calls from a recording and checks that it makes the
// same calls with the same arguments (the velocity commands above all).
#pragma once

#include <string>

#include "firmware_like/run_record.hpp"
#include "hal/base.hpp"
#include "hal/sensors.hpp"
#include "rt/worker_channel.hpp"

namespace ahead::firmware {

class RecordingSensors final : public hal::Sensors {
 public:
  RecordingSensors(hal::Sensors& inner, RunRecorder& recorder) : inner_(inner), recorder_(recorder) {}
  const hal::CameraSpec& camera_spec() const noexcept override { return inner_.camera_spec(); }
  rt::Status read_panorama(hal::PanoramaFrame& frame) noexcept override;

 private:
  hal::Sensors& inner_;
  RunRecorder& recorder_;
};

class RecordingBase final : public hal::Base {
 public:
  RecordingBase(hal::Base& inner, RunRecorder& recorder) : inner_(inner), recorder_(recorder) {}
  const hal::BaseLimits& limits() const noexcept override { return inner_.limits(); }
  int64_t command_timeout_ns() const noexcept override { return inner_.command_timeout_ns(); }
  rt::Status enable() noexcept override { return note(HalCallKind::kEnable, inner_.enable()); }
  rt::Status disable() noexcept override { return note(HalCallKind::kDisable, inner_.disable()); }
  rt::Status clear_faults() noexcept override { return note(HalCallKind::kClearFaults, inner_.clear_faults()); }
  rt::Status send_velocity(const hal::VelocityCommand& command) noexcept override;
  rt::Status read_odometry(hal::OdometrySample& out) noexcept override;
  rt::Status read_status(hal::BaseStatus& out) noexcept override;

 private:
  rt::Status note(HalCallKind kind, rt::Status status) noexcept;
  hal::Base& inner_;
  RunRecorder& recorder_;
};

// Serves the recording's calls in order. A call that is not the recording's next (another
// kind, another command) or one past the tick's calls is a divergence: it is answered
// kUnavailable and described once (divergence()); the caller ends the run. After the
// last tick every base call succeeds unchecked (the shutdown's zero and disable) and no
// new panorama comes.
class ReplayHal final : public hal::Sensors, public hal::Base {
 public:
  ReplayHal(const RunRecording& recording, const hal::CameraSpec& camera, const hal::BaseLimits& limits,
            int64_t command_timeout_ns);
  const hal::CameraSpec& camera_spec() const noexcept override { return camera_; }
  rt::Status read_panorama(hal::PanoramaFrame& frame) noexcept override;
  const hal::BaseLimits& limits() const noexcept override { return limits_; }
  int64_t command_timeout_ns() const noexcept override { return command_timeout_ns_; }
  rt::Status enable() noexcept override { return simple(HalCallKind::kEnable); }
  rt::Status disable() noexcept override { return simple(HalCallKind::kDisable); }
  rt::Status clear_faults() noexcept override { return simple(HalCallKind::kClearFaults); }
  rt::Status send_velocity(const hal::VelocityCommand& command) noexcept override;
  rt::Status read_odometry(hal::OdometrySample& out) noexcept override;
  rt::Status read_status(hal::BaseStatus& out) noexcept override;

  size_t tick_index() const { return tick_; }  // the recorded tick being replayed
  bool finished() const { return tick_ >= recording_.ticks.size(); }
  // End of a tick: every recorded call of it must have been made; then the next tick.
  void end_tick() noexcept;
  void diverge(std::string why) noexcept;
  bool diverged() const { return !divergence_.empty(); }
  const std::string& divergence() const { return divergence_; }

 private:
  // The next recorded call if it is of this kind; null (and a divergence) if not.
  const HalCall* next(HalCallKind kind) noexcept;
  rt::Status simple(HalCallKind kind) noexcept;
  static rt::Status status_of(const HalCall& call) noexcept;

  const RunRecording& recording_;
  hal::CameraSpec camera_;
  hal::BaseLimits limits_;
  int64_t command_timeout_ns_;
  size_t tick_ = 0;  // index into recording_.ticks
  size_t call_ = 0;  // next call of that tick
  size_t next_frame_ = 0;
  std::string divergence_;
};

// A real-time run's worker polls, to the recorder.
class RecordingPollTrace final : public rt::PollTrace {
 public:
  explicit RecordingPollTrace(RunRecorder& recorder) : recorder_(recorder) {}
  bool replaying() const noexcept override { return false; }
  void note(uint32_t channel, rt::PollOutcome outcome) noexcept override { recorder_.note_poll(channel, outcome); }
  rt::PollOutcome replay_poll(uint32_t) noexcept override { return rt::PollOutcome::kNotDone; }
  bool replay_died(uint32_t) noexcept override { return false; }
  void replay_stuck(uint32_t) noexcept override {}

 private:
  RunRecorder& recorder_;
};

// A real-time recording's timing, replayed: the loop's clock reads in their order and the
// worker decisions' outcomes, each in the tick it was taken. A tick that reads the clock
// or takes decisions more or fewer times than the recorded one, or a decision about
// another channel (or of another kind), is a divergence.
class ReplayTiming final : public rt::PollTrace {
 public:
  ReplayTiming(const RunRecording& recording, ReplayHal& hal);
  bool replaying() const noexcept override { return true; }
  void note(uint32_t, rt::PollOutcome) noexcept override {}
  rt::PollOutcome replay_poll(uint32_t channel) noexcept override;
  bool replay_died(uint32_t channel) noexcept override;
  void replay_stuck(uint32_t channel) noexcept override;
  int64_t next_clock_read() noexcept;
  void end_tick() noexcept;  // before ReplayHal::end_tick(): every read and decision of the tick was made

 private:
  std::string tick_text() const;
  const RunRecording& recording_;
  ReplayHal& hal_;
  std::vector<int64_t> clock_reads_;
  std::vector<uint8_t> polls_;
  std::vector<size_t> reads_end_, polls_end_;  // per recorded tick: reads / decisions up to its end
  size_t next_read_ = 0, next_poll_ = 0;
  int64_t last_read_ = 0;
};

// "tick 12 (t=0.650 s)": where a replay differs.
std::string describe_tick(const TickRecord& tick);

}  // namespace ahead::firmware
