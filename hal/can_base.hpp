// CanBase: hal::Base over CAN (hal/agilex_protocol.hpp), the robot base driver. It keeps
// the base contract of hal/base.hpp:
//  - enable() switches the base to CAN control (0x421) and re-sends the switch until the
//    base reports CAN control; disable() sends zero, then standby. A base that leaves CAN
//    control by itself afterwards (an operator, its remote, a reset) is not taken back:
//    kFault with kBaseFaultLeftCanControl until clear_faults().
//  - send_velocity() sends the motion command (0x111, rolling counter, checksum) every
//    call, clamped to the limits; it is refused (kUnavailable) unless the host enabled the
//    base and the base reports CAN control with no e-stop or fault (a zero command still
//    goes out then: it keeps the link alive and asks for nothing).
//  - read_odometry() integrates the wheel odometry (0x311) into a pose and takes the
//    measured speed and rate (0x221); read_status() reports the base's state (0x211).
//  - The base is lost when no system state frame arrived for status_timeout_ns (300 ms):
//    read_status() says BaseState::kLost (the supervisor's SAFE_STOP), counted.
//  - The bus refusing our frames (bus-off, kCanTxDropsToFault drops in a row) is a fault
//    of the host's side: kFault with kBaseFaultCanBus.
//  - clear_faults() sends the clear frame (0x441) only when called: never by itself.
// Every call is non-blocking and allocation-free (RT path); wait_for_base() is set-up
// only. Times: the bus stamps frames (CLOCK_MONOTONIC) and the driver judges ages there;
// what it reports (odometry, status, stats) is on `clock`, the loop's clock, so the loop
// compares it with the tick's release time.
#pragma once

#include <cstdint>
#include <string>

#include "hal/agilex_protocol.hpp"
#include "hal/base.hpp"
#include "hal/can.hpp"
#include "rt/clock.hpp"

namespace ahead::hal {

struct CanBaseParams {
  BaseLimits limits;
  double wheel_track_m = 0.18;               // distance between the wheels (odometry)
  int64_t command_timeout_ns = 500'000'000;  // the base's own (hal::Base::command_timeout_ns)
  int64_t status_timeout_ns = 300'000'000;   // no 0x211 this long: the base is lost
  int64_t mode_retry_ns = 100'000'000;       // re-send CAN control until the base reports it
};

struct CanBaseStats {
  uint64_t state_frames = 0, motion_frames = 0, odometry_frames = 0;  // decoded
  uint64_t bad_frames = 0;                                            // our ids with a wrong length or value
  uint64_t other_frames = 0;                                          // ids that are not the base's
  uint64_t commands_sent = 0;                                         // motion commands the bus took
  uint64_t commands_dropped = 0;                                      // ... it did not (full queue)
  uint64_t mode_requests = 0;                                         // 0x421 frames sent
  uint64_t clear_requests = 0;                                        // 0x441 frames sent
  uint64_t lost_events = 0;                                           // the base went silent for status_timeout_ns
  int64_t last_state_ns = -1;       // last system state frame (loop clock, as of the last read_status())
  int64_t lost_detected_ns = -1;    // the first read_status() that said lost (loop clock)
  int64_t lost_last_state_ns = -1;  // ... and the last state frame before it (loop clock)
};

// Host-side fault bits (outside the protocol's layout), latched until clear_faults():
inline constexpr uint16_t kBaseFaultCanBus = 0x8000;          // the CAN bus refuses our frames
inline constexpr uint16_t kBaseFaultLeftCanControl = 0x4000;  // the base went to standby by itself

class CanBase final : public Base {
 public:
  // clock: the loop's clock (null: CLOCK_MONOTONIC). bus_clock: the clock the bus stamps
  // its frames on (null: CLOCK_MONOTONIC, as every real bus; tests give a loopback bus a
  // simulated one). Both outlive the driver, and so does the bus.
  CanBase(CanBus& bus, const CanBaseParams& params, const rt::Clock* clock = nullptr,
          const rt::Clock* bus_clock = nullptr);

  // Odometry restarts at this pose with the next odometry frame (the world frame when a
  // simulated world runs on the base). Set-up time.
  void set_odometry_origin(const Pose2D& pose) noexcept {
    origin_ = pose;
    have_odometry_ = false;
  }
  // The loop's clock, once it exists (null: CLOCK_MONOTONIC). Set-up time.
  void set_clock(const rt::Clock* clock) noexcept { clock_ = clock; }
  // Set-up only (blocks): waits until the base's first system state frame, up to
  // timeout_ns, asking for standby every 100 ms meanwhile (so a UDP peer nobody listens
  // on shows). false with a one-line reason naming the bus.
  [[nodiscard]] bool wait_for_base(int64_t timeout_ns, std::string& error);

  // hal::Base
  const BaseLimits& limits() const noexcept override { return params_.limits; }
  rt::Status enable() noexcept override;
  rt::Status disable() noexcept override;
  rt::Status clear_faults() noexcept override;
  int64_t command_timeout_ns() const noexcept override { return params_.command_timeout_ns; }
  rt::Status send_velocity(const VelocityCommand& command) noexcept override;
  rt::Status read_odometry(OdometrySample& out) noexcept override;
  rt::Status read_status(BaseStatus& out) noexcept override;

  const CanBaseStats& stats() const noexcept { return stats_; }
  const agilex::SystemStateFrame& last_state() const noexcept { return state_; }

 private:
  void poll() noexcept;  // decodes everything waiting (bounded)
  void handle(const CanRxFrame& rx) noexcept;
  rt::Status send(const CanFrame& frame) noexcept;
  int64_t bus_now_ns() const noexcept;
  int64_t to_loop_clock(int64_t bus_ns) const noexcept;
  BaseState state_now() const noexcept;  // judged on the bus's clock

  CanBus& bus_;
  CanBaseParams params_;
  const rt::Clock* clock_;
  const rt::Clock* bus_clock_;
  CanBaseStats stats_;
  bool host_enabled_ = false;
  bool can_control_confirmed_ = false;  // the base reported CAN control since enable()
  uint8_t counter_ = 0;
  int64_t last_mode_request_ns_ = -1;  // bus clock
  uint16_t host_fault_bits_ = 0;
  bool lost_ = false;
  // Decoded state; stamps on the bus's clock.
  agilex::SystemStateFrame state_;
  int64_t state_stamp_ns_ = -1;  // -1: never heard
  Pose2D origin_;
  OdometrySample odometry_;  // stamp_ns on the bus's clock (converted when read)
  bool have_odometry_ = false;
  agilex::OdometryFrame last_wheels_;
};

}  // namespace ahead::hal
