// Time in the real-time kernel: int64 nanoseconds everywhere (DESIGN.md section 5).
#pragma once

#include <cstdint>

namespace ahead::rt {

inline constexpr int64_t kNsPerUs = 1'000;
inline constexpr int64_t kNsPerMs = 1'000'000;
inline constexpr int64_t kNsPerS = 1'000'000'000;

constexpr int64_t us_to_ns(double us) { return static_cast<int64_t>(us * kNsPerUs); }
constexpr int64_t ms_to_ns(double ms) { return static_cast<int64_t>(ms * kNsPerMs); }
constexpr int64_t s_to_ns(double s) { return static_cast<int64_t>(s * kNsPerS); }
constexpr double ns_to_us(int64_t ns) { return static_cast<double>(ns) / kNsPerUs; }
constexpr double ns_to_ms(int64_t ns) { return static_cast<double>(ns) / kNsPerMs; }
constexpr double ns_to_s(int64_t ns) { return static_cast<double>(ns) / kNsPerS; }

}  // namespace ahead::rt
