// TripleBuffer: latest-value handoff between one writer and one reader, wait-free on
// both sides. The writer fills its back buffer and publishes it by swapping it with the
// middle one; the reader swaps the middle one into its front when new data is there.
// The "new data" flag lives in the same atomic byte as the middle index, so a reader
// can never see the flag without the matching buffer.
#pragma once

#include <atomic>
#include <cstdint>
#include <type_traits>

namespace ahead::rt {

template <typename T>
class TripleBuffer {
  static_assert(std::is_trivially_copyable_v<T>, "only trivially copyable data crosses threads");
  static_assert(std::atomic<uint8_t>::is_always_lock_free);
  static constexpr uint8_t kIndexMask = 0x3;
  static constexpr uint8_t kNewData = 0x4;

 public:
  // Writer side: fill write_buffer() in place, then publish() it.
  T& write_buffer() noexcept { return buffers_[back_]; }
  void publish() noexcept {
    const uint8_t old_middle = middle_.exchange(static_cast<uint8_t>(back_ | kNewData), std::memory_order_acq_rel);
    back_ = old_middle & kIndexMask;
    publish_count_.store(publish_count_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  }
  void write(const T& value) noexcept {
    write_buffer() = value;
    publish();
  }

  // Reader side: update() takes the newest published value if there is one (true) and
  // read_buffer() then refers to it until the next update().
  bool update() noexcept {
    if ((middle_.load(std::memory_order_relaxed) & kNewData) == 0) return false;
    const uint8_t old_middle = middle_.exchange(front_, std::memory_order_acq_rel);
    front_ = old_middle & kIndexMask;
    has_value_ = true;
    return true;
  }
  const T& read_buffer() const noexcept { return buffers_[front_]; }
  bool has_value() const noexcept { return has_value_; }  // reader side: ever received one
  // Copies the newest value into out; returns whether it is new since the last read.
  bool read(T& out) noexcept {
    const bool fresh = update();
    out = buffers_[front_];
    return fresh;
  }

  uint64_t publish_count() const noexcept { return publish_count_.load(std::memory_order_relaxed); }

 private:
  T buffers_[3]{};
  alignas(64) std::atomic<uint8_t> middle_{1};
  alignas(64) uint8_t back_ = 0;  // writer-owned
  std::atomic<uint64_t> publish_count_{0};
  alignas(64) uint8_t front_ = 2;  // reader-owned
  bool has_value_ = false;
};

}  // namespace ahead::rt
