// LossyCanBus: a hal::CanBus decorator that simulates a lossy network (CAN over UDP on
// Wi-Fi, say) over any real or loopback bus: a fraction of the frames sent and of the
// frames received is thrown away, repeatably for a seed. Everything else (rejections,
// bus-off, the name, the inner bus's statistics) is the inner bus's.
// send() and receive() allocate nothing and make no syscall of their own, so the
// decorator may sit on the real-time path; single-threaded like the bus it wraps.
#pragma once

#include <algorithm>
#include <cstdint>

#include "hal/can.hpp"
#include "rt/clock.hpp"
#include "rt/random.hpp"
#include "rt/status.hpp"

namespace ahead::sim {

class LossyCanBus final : public hal::CanBus {
 public:
  // Received frames thrown away in one receive() at most, so that a flood cannot hold
  // the loop (kUnavailable then, as the backends do at their read limit).
  static constexpr int kMaxLossesPerReceive = 64;

  // inner must outlive this. Each frame is lost with loss_probability, clamped to
  // [0, 1] (NaN or <= 0: nothing is lost); sent and received frames draw from two
  // streams derived from seed, so one direction's traffic does not change the other's
  // losses and a run is repeatable.
  LossyCanBus(hal::CanBus& inner, double loss_probability, uint64_t seed) noexcept
      : inner_(inner),
        loss_probability_(!(loss_probability > 0.0) ? 0.0 : std::min(loss_probability, 1.0)),
        tx_rng_(rt::derive_seed(seed, 1)),
        rx_rng_(rt::derive_seed(seed, 2)) {}
  LossyCanBus(const LossyCanBus&) = delete;
  LossyCanBus& operator=(const LossyCanBus&) = delete;

  // A frame the inner bus would refuse outright (dlc > 8, deadline_ns on
  // CLOCK_MONOTONIC passed) goes to it to be refused and counted there, drawing nothing.
  // Otherwise a lost frame is counted in tx_dropped and send() returns ok: the network
  // ate it, the sender cannot know (consecutive_tx_drops stays: not a refusing bus).
  rt::Status send(const hal::CanFrame& frame, int64_t deadline_ns) noexcept override {
    if (frame.dlc <= 8 && rt::monotonic_now_ns() <= deadline_ns && lose(tx_rng_)) {
      ++tx_lost_;
      return rt::Status::ok();
    }
    return inner_.send(frame, deadline_ns);
  }

  // The inner bus's next data frame, unless lost (counted in rx_lost; the next one is
  // tried). Error frames and filtered frames are the inner bus's business and never lost.
  rt::Status receive(hal::CanRxFrame& out) noexcept override {
    for (int lost = 0; lost < kMaxLossesPerReceive; ++lost) {
      const rt::Status status = inner_.receive(out);
      if (!status.is_ok() || !lose(rx_rng_)) return status;
      ++rx_lost_;
    }
    return {rt::StatusCode::kUnavailable, "no CAN frame (loss limit per call reached)"};
  }

  bool bus_off() const noexcept override { return inner_.bus_off(); }

  // The inner bus's statistics with the losses: tx_dropped + frames lost sending,
  // rx_lost + frames lost receiving, and rx_frames less those (the inner bus counted
  // them, but receive() here never returned them). A member copy, refreshed per call.
  const hal::CanBusStats& stats() const noexcept override {
    stats_ = inner_.stats();
    stats_.tx_dropped += tx_lost_;
    stats_.rx_lost += rx_lost_;
    stats_.rx_frames -= std::min(stats_.rx_frames, rx_lost_);
    return stats_;
  }

  const char* name() const noexcept override { return inner_.name(); }

  double loss_probability() const noexcept { return loss_probability_; }
  uint64_t tx_lost() const noexcept { return tx_lost_; }  // frames lost sending
  uint64_t rx_lost() const noexcept { return rx_lost_; }  // frames lost receiving
  hal::CanBus& inner() noexcept { return inner_; }

 private:
  bool lose(rt::Rng& rng) noexcept { return loss_probability_ > 0.0 && rng.uniform() < loss_probability_; }

  hal::CanBus& inner_;
  double loss_probability_;
  rt::Rng tx_rng_;
  rt::Rng rx_rng_;
  uint64_t tx_lost_ = 0;
  uint64_t rx_lost_ = 0;
  mutable hal::CanBusStats stats_;
};

}  // namespace ahead::sim
