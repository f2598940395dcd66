// Histogram percentiles against an exact sort; bucket geometry; running statistics.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "rt/latency_histogram.hpp"
#include "rt/running_stats.hpp"
#include "rt/time.hpp"

namespace ahead::rt {
namespace {

int64_t exact_quantile(const std::vector<int64_t>& sorted, double q) {
  const size_t rank = std::max<size_t>(1, static_cast<size_t>(std::ceil(q * static_cast<double>(sorted.size()))));
  return sorted[rank - 1];
}

// Allowed error: half a bucket, i.e. 0.5 us at the bottom and 1/64 relative above.
int64_t tolerance_ns(int64_t exact) { return std::max<int64_t>(LatencyHistogram::kUnitNs / 2, exact / 64 + 1); }

class HistogramVsSort : public ::testing::TestWithParam<int> {};

TEST_P(HistogramVsSort, PercentilesMatchExactSortWithinBucketResolution) {
  std::mt19937_64 rng(static_cast<uint64_t>(GetParam()));
  // Log-normal around 20 us with a heavy tail up to ~100 ms: latency-like data.
  std::lognormal_distribution<double> dist(std::log(20'000.0), 1.6);
  std::vector<int64_t> samples;
  LatencyHistogram h;
  for (int i = 0; i < 200'000; ++i) {
    const int64_t v = std::min<int64_t>(static_cast<int64_t>(dist(rng)), 900'000'000);
    samples.push_back(v);
    h.record(v);
  }
  std::sort(samples.begin(), samples.end());
  for (double q : {0.0, 0.01, 0.5, 0.9, 0.99, 0.999, 0.9999, 1.0}) {
    const int64_t exact = exact_quantile(samples, q);
    EXPECT_NEAR(static_cast<double>(h.percentile_ns(q)), static_cast<double>(exact),
                static_cast<double>(tolerance_ns(exact)))
        << "q=" << q;
  }
  EXPECT_EQ(h.max_ns(), samples.back());
  EXPECT_EQ(h.min_ns(), samples.front());
  EXPECT_EQ(h.count(), samples.size());
  EXPECT_EQ(h.overflow_count(), 0u);
}

INSTANTIATE_TEST_SUITE_P(Seeds, HistogramVsSort, ::testing::Values(1, 2, 3));

TEST(LatencyHistogram, BucketsTileTheRangeWithoutGaps) {
  int previous = -1;
  for (int64_t v = 0; v < LatencyHistogram::kMaxTrackedNs; v += (v < 200'000 ? 250 : v / 97)) {
    const int index = LatencyHistogram::bucket_index(v);
    ASSERT_GE(index, 0) << v;
    ASSERT_LT(index, LatencyHistogram::kBuckets);
    EXPECT_LE(LatencyHistogram::bucket_lower_ns(index), v);
    EXPECT_LT(v, LatencyHistogram::bucket_lower_ns(index) + LatencyHistogram::bucket_width_ns(index));
    EXPECT_GE(index, previous);
    EXPECT_LE(index, previous + 1);  // steps are smaller than a bucket
    previous = index;
  }
  EXPECT_EQ(LatencyHistogram::bucket_index(LatencyHistogram::kMaxTrackedNs), -1);
  EXPECT_EQ(LatencyHistogram::bucket_index(999), 0);
  EXPECT_EQ(LatencyHistogram::bucket_index(1'000), 1);
  // Relative width never exceeds 1/32 above the linear range.
  for (int i = LatencyHistogram::kLinearBuckets; i < LatencyHistogram::kBuckets; ++i) {
    EXPECT_LE(LatencyHistogram::bucket_width_ns(i) * 32, LatencyHistogram::bucket_lower_ns(i));
  }
}

TEST(LatencyHistogram, OverflowStillCountsForMaxAndTail) {
  LatencyHistogram h;
  for (int i = 0; i < 99; ++i) h.record(5'000);
  h.record(3 * kNsPerS);
  EXPECT_EQ(h.overflow_count(), 1u);
  EXPECT_EQ(h.max_ns(), 3 * kNsPerS);
  EXPECT_EQ(h.percentile_ns(1.0), 3 * kNsPerS);
  EXPECT_NEAR(static_cast<double>(h.percentile_ns(0.5)), 5'000.0, 500.0);
}

TEST(LatencyHistogram, MergeEqualsRecordingEverythingInOne) {
  LatencyHistogram a, b, all;
  for (int64_t v = 0; v < 5'000'000; v += 7'919) {
    ((v / 7'919) % 2 ? a : b).record(v);
    all.record(v);
  }
  a.merge(b);
  EXPECT_EQ(a.count(), all.count());
  EXPECT_EQ(a.max_ns(), all.max_ns());
  EXPECT_EQ(a.min_ns(), all.min_ns());
  for (double q : {0.1, 0.5, 0.99}) EXPECT_EQ(a.percentile_ns(q), all.percentile_ns(q));
}

TEST(LatencyHistogram, EmptyAndNegative) {
  LatencyHistogram h;
  EXPECT_EQ(h.percentile_ns(0.5), 0);
  h.record(-5);
  EXPECT_EQ(h.min_ns(), 0);
  EXPECT_EQ(h.count(), 1u);
}

TEST(RunningStats, MatchesTwoPassComputation) {
  std::mt19937 rng(7);
  std::normal_distribution<double> dist(3.0, 2.0);
  std::vector<double> xs(10'000);
  RunningStats s;
  for (double& x : xs) {
    x = dist(rng);
    s.add(x);
  }
  double mean = 0;
  for (double x : xs) mean += x;
  mean /= static_cast<double>(xs.size());
  double var = 0;
  for (double x : xs) var += (x - mean) * (x - mean);
  var /= static_cast<double>(xs.size() - 1);
  EXPECT_NEAR(s.mean(), mean, 1e-9);
  EXPECT_NEAR(s.variance(), var, 1e-7);
  EXPECT_EQ(s.min(), *std::min_element(xs.begin(), xs.end()));
  EXPECT_EQ(s.max(), *std::max_element(xs.begin(), xs.end()));
  EXPECT_EQ(s.count(), xs.size());
}

}  // namespace
}  // namespace ahead::rt
