// CanLoopback: two hal::CanBus endpoints joined in process: what a() sends, b()
// receives, and the other way round. For unit tests and lockstep simulation (the
// emulated base firmware on one end, the controller on the other).
// Single-threaded: both endpoints must be used from one thread (tests step both sides
// in turn); there is no synchronisation. Fixed capacity, no allocation after
// construction. Receive stamps come from set_clock()'s clock (a SimulatedClock keeps a
// lockstep run deterministic), else CLOCK_MONOTONIC. send() deadlines are always
// CLOCK_MONOTONIC, as hal/can.hpp says of every backend, whatever clock is set.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "hal/can.hpp"
#include "hal/can_detail.hpp"
#include "rt/clock.hpp"
#include "rt/status.hpp"

namespace ahead::hal {

class CanLoopback {
 public:
  static constexpr size_t kQueueCapacity = 256;  // frames waiting at each endpoint

  class Endpoint final : public CanBus {
   public:
    Endpoint(const Endpoint&) = delete;
    Endpoint& operator=(const Endpoint&) = delete;

    // Deadline (CLOCK_MONOTONIC) passed: kCapacity, tx_dropped. The peer's queue full:
    // kCapacity, counted like ENOBUFS (tx_dropped, tx_enobufs, consecutive_tx_drops). An
    // error frame sent here reaches the peer as one (fault injection: bus-off, restart).
    rt::Status send(const CanFrame& frame, int64_t deadline_ns) noexcept override {
      if (const rt::Status checked = detail::check_send(frame, deadline_ns, stats_); !checked) return checked;
      if (!peer_->deliver(frame, owner_->stamp_now_ns())) {
        detail::count_tx_queue_full(stats_);
        return {rt::StatusCode::kCapacity, "CAN loopback queue full; frame dropped"};
      }
      detail::count_tx_sent(stats_);
      return rt::Status::ok();
    }

    rt::Status receive(CanRxFrame& out) noexcept override {
      if (size_ == 0) return {rt::StatusCode::kUnavailable, "no CAN frame"};
      out = queue_[head_];
      head_ = (head_ + 1) % kQueueCapacity;
      --size_;
      ++stats_.rx_frames;
      return rt::Status::ok();
    }

    bool bus_off() const noexcept override { return bus_off_; }
    const CanBusStats& stats() const noexcept override { return stats_; }
    const char* name() const noexcept override { return name_; }

    // Frames this endpoint accepts (none: all), applied when a frame arrives (as the
    // kernel's filter does); false when there are more than kMaxCanFilters.
    bool set_filters(std::span<const CanFilter> filters) noexcept { return filters_.assign(filters); }
    size_t pending() const noexcept { return size_; }

   private:
    friend class CanLoopback;
    Endpoint(CanLoopback* owner, const char* name) : owner_(owner), name_(name) {}

    // false when the queue is full (the sender counts the drop).
    bool deliver(const CanFrame& frame, int64_t stamp_ns) noexcept {
      if (!detail::take_received_frame(frame, &filters_, stats_, bus_off_)) return true;  // consumed here
      if (size_ == kQueueCapacity) return false;
      CanRxFrame& slot = queue_[(head_ + size_) % kQueueCapacity];
      slot.frame = CanFrame{};
      slot.frame.id = frame.id;
      slot.frame.dlc = frame.dlc;
      // Only the payload travels, as on a real bus: bytes past dlc (all of a remote frame's) are zero.
      for (size_t i = 0; i < (frame.remote() ? 0u : frame.dlc); ++i) slot.frame.data[i] = frame.data[i];
      slot.stamp_ns = stamp_ns;
      ++size_;
      return true;
    }

    CanLoopback* owner_;
    Endpoint* peer_ = nullptr;
    const char* name_;
    bool bus_off_ = false;
    CanFilterSet filters_;
    CanBusStats stats_;
    std::array<CanRxFrame, kQueueCapacity> queue_{};
    size_t head_ = 0;
    size_t size_ = 0;
  };

  CanLoopback() {
    a_.peer_ = &b_;
    b_.peer_ = &a_;
  }
  CanLoopback(const CanLoopback&) = delete;
  CanLoopback& operator=(const CanLoopback&) = delete;

  Endpoint& a() noexcept { return a_; }
  Endpoint& b() noexcept { return b_; }

  // The clock for receive stamps only (not owned; must outlive this); nullptr:
  // CLOCK_MONOTONIC. Deadlines stay on CLOCK_MONOTONIC.
  void set_clock(const rt::Clock* clock) noexcept { clock_ = clock; }

 private:
  int64_t stamp_now_ns() const noexcept { return clock_ != nullptr ? clock_->now_ns() : rt::monotonic_now_ns(); }

  const rt::Clock* clock_ = nullptr;
  Endpoint a_{this, "loopback:a"};
  Endpoint b_{this, "loopback:b"};
};

}  // namespace ahead::hal
