// SpscRing: bounded single-producer single-consumer queue (RT -> non-RT telemetry).
// Both sides are wait-free: try_push on a full ring fails (and counts the drop) rather
// than waiting, so the real-time producer never blocks on a slow consumer.
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <type_traits>

namespace ahead::rt {

inline constexpr size_t kCacheLineBytes = 64;

template <typename T, size_t Capacity>
class SpscRing {
  static_assert(std::is_trivially_copyable_v<T>, "only trivially copyable data crosses threads");
  static_assert(Capacity >= 2 && (Capacity & (Capacity - 1)) == 0, "capacity must be a power of two");
  static_assert(std::atomic<uint64_t>::is_always_lock_free);

 public:
  static constexpr size_t kCapacity = Capacity;

  // Producer side.
  bool try_push(const T& item) noexcept {
    const uint64_t head = head_.load(std::memory_order_relaxed);
    if (head - cached_tail_ >= Capacity) {
      cached_tail_ = tail_.load(std::memory_order_acquire);
      if (head - cached_tail_ >= Capacity) {
        dropped_.store(dropped_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
        return false;
      }
    }
    slots_[head & (Capacity - 1)] = item;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  // Consumer side.
  bool try_pop(T& out) noexcept {
    const uint64_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == cached_head_) {
      cached_head_ = head_.load(std::memory_order_acquire);
      if (tail == cached_head_) return false;
    }
    out = slots_[tail & (Capacity - 1)];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }

  // Either side; approximate while the other side runs.
  size_t size() const noexcept {
    return static_cast<size_t>(head_.load(std::memory_order_acquire) - tail_.load(std::memory_order_acquire));
  }
  uint64_t dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }

 private:
  alignas(kCacheLineBytes) std::atomic<uint64_t> head_{0};  // next slot to write
  uint64_t cached_tail_ = 0;                                // producer's view of tail_
  std::atomic<uint64_t> dropped_{0};
  alignas(kCacheLineBytes) std::atomic<uint64_t> tail_{0};  // next slot to read
  uint64_t cached_head_ = 0;                                // consumer's view of head_
  alignas(kCacheLineBytes) std::array<T, Capacity> slots_{};
};

}  // namespace ahead::rt
