#include "rt/latency_histogram.hpp"

#include <algorithm>
#include <bit>
#include <cmath>

namespace ahead::rt {

int LatencyHistogram::bucket_index(int64_t value_ns) noexcept {
  const uint64_t units = static_cast<uint64_t>(std::max<int64_t>(value_ns, 0) / kUnitNs);
  if (units < static_cast<uint64_t>(kLinearBuckets)) return static_cast<int>(units);
  const int msb = std::bit_width(units) - 1;  // >= 6
  const int octave = msb - 6;
  if (octave >= kOctaves) return -1;
  const int sub = static_cast<int>((units >> (msb - 5)) - kSubBuckets);  // top 6 bits, minus the leading 1
  return kLinearBuckets + octave * kSubBuckets + sub;
}

int64_t LatencyHistogram::bucket_lower_ns(int index) noexcept {
  if (index < kLinearBuckets) return index * kUnitNs;
  const int octave = (index - kLinearBuckets) / kSubBuckets;
  const int sub = (index - kLinearBuckets) % kSubBuckets;
  const int msb = octave + 6;
  return (static_cast<int64_t>(kSubBuckets + sub) << (msb - 5)) * kUnitNs;
}

int64_t LatencyHistogram::bucket_width_ns(int index) noexcept {
  if (index < kLinearBuckets) return kUnitNs;
  const int octave = (index - kLinearBuckets) / kSubBuckets;
  return (int64_t{1} << (octave + 1)) * kUnitNs;
}

void LatencyHistogram::record(int64_t value_ns) noexcept {
  if (value_ns < 0) value_ns = 0;
  if (count_ == 0 || value_ns < min_ns_) min_ns_ = value_ns;
  if (count_ == 0 || value_ns > max_ns_) max_ns_ = value_ns;
  ++count_;
  sum_ns_ += value_ns;
  const int index = bucket_index(value_ns);
  if (index < 0) {
    ++overflow_;
  } else {
    ++buckets_[static_cast<size_t>(index)];
  }
}

void LatencyHistogram::merge(const LatencyHistogram& other) noexcept {
  if (other.count_ == 0) return;
  if (count_ == 0 || other.min_ns_ < min_ns_) min_ns_ = other.min_ns_;
  if (count_ == 0 || other.max_ns_ > max_ns_) max_ns_ = other.max_ns_;
  count_ += other.count_;
  overflow_ += other.overflow_;
  sum_ns_ += other.sum_ns_;
  for (size_t i = 0; i < buckets_.size(); ++i) buckets_[i] += other.buckets_[i];
}

int64_t LatencyHistogram::percentile_ns(double q) const noexcept {
  if (count_ == 0) return 0;
  q = std::clamp(q, 0.0, 1.0);
  const uint64_t rank = std::max<uint64_t>(1, static_cast<uint64_t>(std::ceil(q * static_cast<double>(count_))));
  uint64_t seen = 0;
  for (int i = 0; i < kBuckets; ++i) {
    seen += buckets_[static_cast<size_t>(i)];
    if (seen >= rank) {
      const int64_t mid = bucket_lower_ns(i) + bucket_width_ns(i) / 2;
      return std::clamp(mid, min_ns_, max_ns_);
    }
  }
  return max_ns_;  // the rank falls in the overflow bucket
}

}  // namespace ahead::rt
