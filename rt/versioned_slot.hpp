// VersionedSlot / SlotPool: fixed-size records published by non-RT writers and read by
// the RT loop without ever waiting or seeing a torn record (a sequence lock whose
// reader makes one attempt and reports "busy" instead of retrying). The record is kept
// as atomic 64-bit words so concurrent copies are well-defined C++ (and clean under
// ThreadSanitizer). Writers of one slot serialize among themselves; they are non-RT.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <cstring>
#include <type_traits>

namespace ahead::rt {

enum class SlotRead : uint8_t {
  kOk,     // out holds a complete record
  kEmpty,  // never written
  kBusy,   // a write was in progress; out untouched, try again next tick
};

template <typename T>
class VersionedSlot {
  static_assert(std::is_trivially_copyable_v<T>, "only trivially copyable data crosses threads");
  static_assert(std::atomic<uint64_t>::is_always_lock_free);
  static constexpr size_t kWords = (sizeof(T) + 7) / 8;

 public:
  // Writer side (non-RT). Returns the record's version (1, 2, ...).
  uint64_t write(const T& value) noexcept {
    uint64_t seq = seq_.load(std::memory_order_relaxed);
    for (;;) {
      if ((seq & 1) == 0 &&
          seq_.compare_exchange_weak(seq, seq + 1, std::memory_order_acquire, std::memory_order_relaxed)) {
        break;
      }
      seq = seq_.load(std::memory_order_relaxed);
    }
    // Release stores: a reader that sees any new word also sees the odd sequence.
    uint64_t words[kWords] = {};
    std::memcpy(words, &value, sizeof(T));
    for (size_t i = 0; i < kWords; ++i) words_[i].store(words[i], std::memory_order_release);
    seq_.store(seq + 2, std::memory_order_release);
    return (seq + 2) / 2;
  }

  // Reader side: wait-free, one attempt. version (if not null) gets the record's version.
  SlotRead try_read(T& out, uint64_t* version = nullptr) const noexcept {
    const uint64_t before = seq_.load(std::memory_order_acquire);
    if (before == 0) return SlotRead::kEmpty;
    if (before & 1) return SlotRead::kBusy;
    uint64_t words[kWords];
    // Acquire loads (no fences, which ThreadSanitizer cannot model): the re-check below
    // cannot move above them and sees any write whose words were read.
    for (size_t i = 0; i < kWords; ++i) words[i] = words_[i].load(std::memory_order_acquire);
    if (seq_.load(std::memory_order_relaxed) != before) return SlotRead::kBusy;
    std::memcpy(&out, words, sizeof(T));
    if (version) *version = before / 2;
    return SlotRead::kOk;
  }

  uint64_t version() const noexcept { return seq_.load(std::memory_order_acquire) / 2; }

 private:
  alignas(64) std::atomic<uint64_t> seq_{0};  // odd while a write is in progress
  std::array<std::atomic<uint64_t>, kWords> words_{};
};

// A fixed pool of N slots (e.g. one action script per candidate path).
template <typename T, size_t N>
class SlotPool {
 public:
  static constexpr size_t kSlots = N;
  uint64_t write(size_t slot, const T& value) noexcept { return slots_[slot].write(value); }
  SlotRead try_read(size_t slot, T& out, uint64_t* version = nullptr) const noexcept {
    return slots_[slot].try_read(out, version);
  }
  uint64_t version(size_t slot) const noexcept { return slots_[slot].version(); }

 private:
  std::array<VersionedSlot<T>, N> slots_{};
};

}  // namespace ahead::rt
