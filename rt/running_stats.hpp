// RunningStats: count, min, max, mean and variance of a stream (Welford), O(1) memory.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>

namespace ahead::rt {

class RunningStats {
 public:
  void add(double x) noexcept {
    ++count_;
    if (x < min_) min_ = x;
    if (x > max_) max_ = x;
    const double delta = x - mean_;
    mean_ += delta / static_cast<double>(count_);
    m2_ += delta * (x - mean_);
  }
  void reset() noexcept { *this = RunningStats{}; }

  uint64_t count() const noexcept { return count_; }
  double min() const noexcept { return count_ ? min_ : 0.0; }
  double max() const noexcept { return count_ ? max_ : 0.0; }
  double mean() const noexcept { return mean_; }
  // Sample variance (n - 1 in the denominator); 0 below two samples.
  double variance() const noexcept { return count_ > 1 ? m2_ / static_cast<double>(count_ - 1) : 0.0; }
  double stddev() const noexcept { return std::sqrt(variance()); }

 private:
  uint64_t count_ = 0;
  double min_ = std::numeric_limits<double>::infinity();
  double max_ = -std::numeric_limits<double>::infinity();
  double mean_ = 0.0;
  double m2_ = 0.0;
};

}  // namespace ahead::rt
