#include "tools/ahead/eval_stats.hpp"

#include <algorithm>
#include <cmath>

#include "rt/random.hpp"

namespace ahead::cli {

Interval bootstrap_mean_interval(const std::vector<double>& values, uint64_t seed, int resamples) {
  if (values.empty() || resamples < 1) return {};
  rt::Rng rng(seed);
  std::vector<double> means(static_cast<size_t>(resamples));
  for (double& mean : means) {
    double sum = 0.0;
    for (size_t i = 0; i < values.size(); ++i) sum += values[rng.below(values.size())];
    mean = sum / static_cast<double>(values.size());
  }
  std::sort(means.begin(), means.end());
  const auto at = [&](double q) {
    const auto i = static_cast<size_t>(std::lround(q * static_cast<double>(means.size() - 1)));
    return means[std::min(i, means.size() - 1)];
  };
  return {at(0.025), at(0.975)};
}

Interval paired_difference_interval(const std::vector<double>& a, const std::vector<double>& b, uint64_t seed,
                                    int resamples) {
  if (a.size() != b.size()) return {};
  std::vector<double> difference(a.size());
  for (size_t i = 0; i < difference.size(); ++i) difference[i] = a[i] - b[i];
  return bootstrap_mean_interval(difference, seed, resamples);
}

double mcnemar_exact_p(int only_a, int only_b) {
  const int n = only_a + only_b, k = std::min(only_a, only_b);
  if (n <= 0) return 1.0;
  // 2 P(X <= k), X ~ Binomial(n, 1/2), summed in logs (n can be in the thousands).
  double tail = 0.0;
  for (int i = 0; i <= k; ++i) {
    tail += std::exp(std::lgamma(n + 1.0) - std::lgamma(i + 1.0) - std::lgamma(n - i + 1.0) - n * std::log(2.0));
  }
  return std::min(1.0, 2.0 * tail);
}

}  // namespace ahead::cli
