// LatencyHistogram: log-linear histogram of durations with fixed memory (4 KiB), O(1)
// record, no allocation. 1 us wide buckets below 64 us, then 32 buckets per octave
// (relative bucket width <= 1/32) up to 2^20 us (~1.05 s); larger values go to an
// overflow bucket but still count for max. Exact min and max are kept.
#pragma once

#include <array>
#include <cstdint>

namespace ahead::rt {

class LatencyHistogram {
 public:
  static constexpr int64_t kUnitNs = 1'000;  // bottom resolution: 1 us
  static constexpr int kLinearBuckets = 64;  // [0, 64) us, 1 us each
  static constexpr int kSubBuckets = 32;     // per octave above
  static constexpr int kOctaves = 14;        // 2^6 .. 2^20 us
  static constexpr int kBuckets = kLinearBuckets + kOctaves * kSubBuckets;
  static constexpr int64_t kMaxTrackedNs = (int64_t{1} << 20) * kUnitNs;

  void record(int64_t value_ns) noexcept;
  void merge(const LatencyHistogram& other) noexcept;
  void reset() noexcept { *this = LatencyHistogram{}; }

  uint64_t count() const noexcept { return count_; }
  uint64_t overflow_count() const noexcept { return overflow_; }
  int64_t min_ns() const noexcept { return count_ ? min_ns_ : 0; }
  int64_t max_ns() const noexcept { return count_ ? max_ns_ : 0; }
  double mean_ns() const noexcept { return count_ ? static_cast<double>(sum_ns_) / count_ : 0.0; }
  // The q-quantile (q in [0, 1]) as the containing bucket's midpoint, clamped to
  // [min, max]: the value of rank ceil(q * count) within one bucket's half-width.
  int64_t percentile_ns(double q) const noexcept;

  // Bucket geometry, exposed for tests and exporters.
  static int bucket_index(int64_t value_ns) noexcept;  // -1 = overflow
  static int64_t bucket_lower_ns(int index) noexcept;
  static int64_t bucket_width_ns(int index) noexcept;

 private:
  std::array<uint64_t, kBuckets> buckets_{};
  uint64_t count_ = 0;
  uint64_t overflow_ = 0;
  int64_t min_ns_ = 0;
  int64_t max_ns_ = 0;
  int64_t sum_ns_ = 0;
};

}  // namespace ahead::rt
