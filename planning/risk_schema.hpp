// The risk schema: what the PRA compiles the forecast into, per candidate path: the raw
// heads (level logits z_lvl, obstacle-source scores z_obs, per-keypoint risk u and
// per-keypoint-per-step risk U) and the symbolic outputs the planners read: the
// tactical summary S_k = (level, obstacle-source flags) for the Brain and the timed
// risk events R_k for the Cerebellum. Fixed size, trivially copyable.
#pragma once

#include <array>
#include <cstdint>

#include "rt/capacities.hpp"
#include "rt/fixed_string.hpp"
#include "rt/fixed_vector.hpp"

namespace ahead::planning {

enum class RiskLevel : uint8_t { kNone = 0, kLow = 1, kMedium = 2, kHigh = 3 };
enum class ObstacleSource : uint8_t { kStatic = 0, kMovable = 1, kDynamic = 2 };
inline constexpr size_t kRiskLevels = 4;
inline constexpr size_t kObstacleSources = 3;

const char* risk_level_name(RiskLevel level);             // "none", "low", "medium", "high"
const char* obstacle_source_name(ObstacleSource source);  // "static", "movable", "dynamic"

// The raw heads of a PRA (analytic or learned) for one path.
struct PraHeads {
  std::array<float, kRiskLevels> z_lvl{};                     // level logits
  std::array<float, kObstacleSources> z_obs{};                // obstacle-source logits
  std::array<float, kKeypoints> u{};                          // per-keypoint risk, aligned with the arrival time
  std::array<std::array<float, kSogmSteps>, kKeypoints> U{};  // per keypoint and forecast step
  // Which source dominates each (keypoint, step) cell of U (for the event types).
  std::array<std::array<ObstacleSource, kSogmSteps>, kKeypoints> U_source{};
  // U weighted by how likely the robot is at the keypoint at that step (arrival
  // alignment): events are reported only where this is high.
  std::array<std::array<float, kSogmSteps>, kKeypoints> U_aligned{};
};

struct TacticalSummary {
  RiskLevel level = RiskLevel::kNone;
  std::array<float, kRiskLevels> level_probability{};  // softmax(z_lvl)
  std::array<bool, kObstacleSources> sources{};        // obstacle-source flags o_k
};

// e = (id, type, t_start, t_end, s_start, s_end, description); type = (level, source).
struct RiskEvent {
  uint8_t id = 0;  // unique within the path
  RiskLevel level = RiskLevel::kNone;
  ObstacleSource source = ObstacleSource::kDynamic;
  uint8_t t_start = 0, t_end = 0;  // forecast steps, inclusive
  float t_start_s = 0.0f, t_end_s = 0.0f;
  uint8_t s_start = 0, s_end = 0;  // keypoint indices, inclusive
  float s_start_m = 0.0f, s_end_m = 0.0f;
  float peak = 0.0f;  // peak of U inside the event
  rt::FixedString<111> description;
  // It reaches the forecast's last step: nothing says when it ends.
  bool lasts() const noexcept { return t_end + 1u == kSogmSteps; }
};

struct PathRisk {
  uint8_t path_id = 0;
  PraHeads heads;
  TacticalSummary summary;
  rt::FixedVector<RiskEvent, kMaxEventsPerPath> events;
  uint16_t dropped_events = 0;  // past the capacity (the least severe are dropped)
};

struct RiskSet {
  int64_t stamp_ns = 0;         // forecast time
  uint64_t frame_sequence = 0;  // the frame the paths came from
  rt::FixedVector<PathRisk, kMaxPaths> paths;
};

}  // namespace ahead::planning
