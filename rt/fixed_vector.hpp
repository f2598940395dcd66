// FixedVector: a vector with inline storage of capacity N, for data on the real-time
// path and data that crosses threads (trivially copyable when T is). Never allocates;
// push_back on a full vector returns false instead of growing.
#pragma once

#include <array>
#include <cassert>
#include <cstddef>
#include <cstdint>
#include <span>

namespace ahead::rt {

template <typename T, size_t N>
class FixedVector {
 public:
  using value_type = T;
  static constexpr size_t kCapacity = N;

  constexpr size_t size() const noexcept { return size_; }
  static constexpr size_t capacity() noexcept { return N; }
  constexpr bool empty() const noexcept { return size_ == 0; }
  constexpr bool full() const noexcept { return size_ == N; }

  constexpr bool push_back(const T& value) noexcept {
    if (size_ == N) return false;
    items_[size_++] = value;
    return true;
  }
  constexpr void pop_back() noexcept {
    assert(size_ > 0);
    --size_;
  }
  constexpr void clear() noexcept { size_ = 0; }
  // Grows with value-initialised elements or shrinks; false (unchanged) if n > N.
  constexpr bool resize(size_t n) noexcept {
    if (n > N) return false;
    for (size_t i = size_; i < n; ++i) items_[i] = T{};
    size_ = static_cast<uint32_t>(n);
    return true;
  }
  constexpr void erase_at(size_t index) noexcept {
    assert(index < size_);
    for (size_t i = index + 1; i < size_; ++i) items_[i - 1] = items_[i];
    --size_;
  }

  constexpr T& operator[](size_t i) noexcept {
    assert(i < size_);
    return items_[i];
  }
  constexpr const T& operator[](size_t i) const noexcept {
    assert(i < size_);
    return items_[i];
  }
  constexpr T& back() noexcept { return (*this)[size_ - 1]; }
  constexpr const T& back() const noexcept { return (*this)[size_ - 1]; }
  constexpr T* data() noexcept { return items_.data(); }
  constexpr const T* data() const noexcept { return items_.data(); }
  constexpr T* begin() noexcept { return items_.data(); }
  constexpr T* end() noexcept { return items_.data() + size_; }
  constexpr const T* begin() const noexcept { return items_.data(); }
  constexpr const T* end() const noexcept { return items_.data() + size_; }
  constexpr std::span<T> span() noexcept { return {items_.data(), size_}; }
  constexpr std::span<const T> span() const noexcept { return {items_.data(), size_}; }

 private:
  std::array<T, N> items_{};
  uint32_t size_ = 0;
};

}  // namespace ahead::rt
