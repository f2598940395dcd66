// DoubleBuffer: a stage's result handed to later stages of the same loop thread (no
// atomics: one thread). The writer fills back() and publish()es it by swapping two
// pointers, so a large result (a static map, a risk set) is never copied on the loop and
// readers, which keep a const reference to the buffer, see the previous result until
// then. Both buffers are allocated at construction.
#pragma once

#include <memory>
#include <utility>

namespace ahead::rt {

template <typename T>
class DoubleBuffer {
 public:
  DoubleBuffer() : newest_(std::make_unique<T>()), back_(std::make_unique<T>()) {}

  const T& newest() const noexcept { return *newest_; }
  T& back() noexcept { return *back_; }
  void publish() noexcept { std::swap(newest_, back_); }
  void reset() {  // set-up time: both buffers back to T{}
    *newest_ = T{};
    *back_ = T{};
  }

 private:
  std::unique_ptr<T> newest_;
  std::unique_ptr<T> back_;
};

}  // namespace ahead::rt
