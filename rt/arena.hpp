// Arena: one block allocated at configure() time, handed out by bumping a pointer.
// For the real-time path's working memory: after activate() nothing is allocated from
// the heap, and reset() recycles the whole block at once.
#pragma once

#include <cstddef>
#include <memory>
#include <new>
#include <span>
#include <type_traits>
#include <utility>

namespace ahead::rt {

class Arena {
 public:
  Arena() = default;
  explicit Arena(size_t capacity_bytes)
      : block_(std::make_unique<std::byte[]>(capacity_bytes)), capacity_(capacity_bytes) {}

  // nullptr when exhausted (never throws, never allocates).
  void* allocate_bytes(size_t bytes, size_t alignment) noexcept {
    const size_t start = (used_ + alignment - 1) & ~(alignment - 1);
    if (start > capacity_ || bytes > capacity_ - start) {
      ++failed_allocations_;
      return nullptr;
    }
    used_ = start + bytes;
    if (used_ > high_water_) high_water_ = used_;
    return block_.get() + start;
  }
  // n value-initialised objects of a trivially destructible type (the arena never runs
  // destructors); an empty span when exhausted.
  template <typename T>
  std::span<T> allocate(size_t n) noexcept {
    static_assert(std::is_trivially_destructible_v<T>, "arena memory is never destroyed");
    void* p = allocate_bytes(n * sizeof(T), alignof(T));
    if (p == nullptr) return {};
    T* first = static_cast<T*>(p);
    for (size_t i = 0; i < n; ++i) new (first + i) T{};
    return {first, n};
  }
  template <typename T, typename... Args>
  T* create(Args&&... args) noexcept {
    static_assert(std::is_trivially_destructible_v<T>, "arena memory is never destroyed");
    void* p = allocate_bytes(sizeof(T), alignof(T));
    return p ? new (p) T(std::forward<Args>(args)...) : nullptr;
  }
  void reset() noexcept { used_ = 0; }

  size_t capacity() const noexcept { return capacity_; }
  size_t used() const noexcept { return used_; }
  size_t high_water() const noexcept { return high_water_; }
  size_t failed_allocations() const noexcept { return failed_allocations_; }

 private:
  std::unique_ptr<std::byte[]> block_;
  size_t capacity_ = 0;
  size_t used_ = 0;
  size_t high_water_ = 0;
  size_t failed_allocations_ = 0;
};

}  // namespace ahead::rt
