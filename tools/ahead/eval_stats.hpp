// Statistics of an eval that a reviewer accepts: percentile-bootstrap 95 % intervals of
// an agent's mean metrics over its episodes, and the paired comparison of two agents on
// the same episodes (the episodes only one of them solved, the interval of the mean
// difference by resampling episodes). Pure; the resampling's seed is fixed, so the
// report stays byte-identical for a seed whatever --jobs or sharding ran it.
#pragma once

#include <cstdint>
#include <vector>

namespace ahead::cli {

inline constexpr int kBootstrapResamples = 2000;

struct Interval {
  double low = 0.0, high = 0.0;
  bool contains(double v) const { return low <= v && v <= high; }
};

// The 2.5th and 97.5th percentiles of the means of `resamples` resamples (with
// replacement, of the same size) of values; {0, 0} for no values.
Interval bootstrap_mean_interval(const std::vector<double>& values, uint64_t seed, int resamples = kBootstrapResamples);

// a[i] and b[i] belong to the same episode i: the interval of mean(a - b), episodes
// resampled together.
// a and b of different lengths: {0, 0}.
Interval paired_difference_interval(const std::vector<double>& a, const std::vector<double>& b, uint64_t seed,
                                    int resamples = kBootstrapResamples);

// The exact McNemar test of a paired 0/1 outcome: the two-sided p-value of `only_a`
// episodes only A solved against `only_b` only B solved (binomial, p = 1/2, over the
// discordant episodes); 1 when there are none. A small count of discordant episodes can
// make a bootstrap interval exclude 0 while this p stays large.
double mcnemar_exact_p(int only_a, int only_b);

}  // namespace ahead::cli
