#include "firmware_like/tick_digest.hpp"

#include <bit>
#include <cstring>
#include <span>
#include <string_view>
#include <type_traits>

namespace ahead::firmware {
namespace {

// A word-at-a-time multiply-xorshift mix (fast enough for a whole SOGM per perception
// tick, about 0.2 M floats).
class Hasher {
 public:
  void word(uint64_t w) noexcept {
    h_ = (h_ ^ w) * 0x9E3779B97F4A7C15ull;
    h_ ^= h_ >> 29;
  }
  template <typename T>
  void add(T value) noexcept {
    if constexpr (std::is_same_v<T, double>) {
      word(std::bit_cast<uint64_t>(value));
    } else if constexpr (std::is_same_v<T, float>) {
      word(std::bit_cast<uint32_t>(value));
    } else {  // integers, bools and enums
      word(static_cast<uint64_t>(value));
    }
  }
  void add(const hal::Point2& p) noexcept {
    add(p.x_m);
    add(p.y_m);
  }
  void add(const hal::Pose2D& p) noexcept {
    add(p.x_m);
    add(p.y_m);
    add(p.yaw_rad);
  }
  void add(std::string_view text) noexcept {
    add(text.size());
    for (char c : text) add(static_cast<unsigned char>(c));
  }
  // Contiguous floats two at a time (their bits, no padding between them).
  void add(std::span<const float> values) noexcept {
    add(values.size());
    size_t i = 0;
    for (; i + 1 < values.size(); i += 2) {
      uint64_t w = 0;
      std::memcpy(&w, values.data() + i, sizeof w);
      word(w);
    }
    if (i < values.size()) add(values[i]);
  }
  uint64_t value() const noexcept { return h_ | 1; }  // never 0 (0: "not running")

 private:
  uint64_t h_ = 0xCBF29CE484222325ull;
};

}  // namespace

uint64_t digest(const perception::PathSet& paths) noexcept {
  Hasher h;
  h.add(paths.stamp_ns);
  h.add(paths.frame_sequence);
  h.add(paths.origin);
  h.add(paths.paths.size());
  for (const perception::CandidatePath& p : paths.paths) {
    h.add(p.id);
    h.add(p.waypoint);
    h.add(p.bearing_rad);
    h.add(p.distance_m);
    h.add(p.heat);
    h.add(p.free_range_m);
    h.add(p.length_m);
    for (const perception::Keypoint& k : p.keypoints) {
      h.add(k.position);
      h.add(k.arrival_s);
      h.add(k.s_m);
      h.add(k.free_left_m);
      h.add(k.free_right_m);
    }
    h.add(p.direction.view());
  }
  return h.value();
}

uint64_t digest(const perception::TrackSet& tracks) noexcept {
  Hasher h;
  h.add(tracks.stamp_ns);
  h.add(tracks.tracks.size());
  for (const perception::Track& t : tracks.tracks) {
    h.add(t.id);
    h.add(t.position);
    h.add(t.velocity_mps);
    h.add(t.position_var_m2);
    h.add(t.velocity_var_m2ps2);
    h.add(t.radius_m);
    h.add(t.last_update_ns);
    h.add(t.hits);
    h.add(t.confirmed);
    h.add(t.moving);
  }
  return h.value();
}

uint64_t digest(const perception::Sogm& sogm) noexcept {
  Hasher h;
  h.add(sogm.stamp_ns);
  h.add(sogm.origin.ix);
  h.add(sogm.origin.iy);
  h.add(std::span<const float>(sogm.static_occupancy));
  for (const auto& layer : sogm.movable) h.add(std::span<const float>(layer));
  for (const auto& layer : sogm.dynamic) h.add(std::span<const float>(layer));
  return h.value();
}

uint64_t digest(const planning::RiskSet& risk) noexcept {
  Hasher h;
  h.add(risk.stamp_ns);
  h.add(risk.frame_sequence);
  h.add(risk.paths.size());
  for (const planning::PathRisk& p : risk.paths) {
    h.add(p.path_id);
    h.add(std::span<const float>(p.heads.z_lvl));
    h.add(std::span<const float>(p.heads.z_obs));
    h.add(std::span<const float>(p.heads.u));
    for (const auto& row : p.heads.U) h.add(std::span<const float>(row));
    for (const auto& row : p.heads.U_source) {
      for (planning::ObstacleSource s : row) h.add(s);
    }
    for (const auto& row : p.heads.U_aligned) h.add(std::span<const float>(row));
    h.add(p.summary.level);
    h.add(std::span<const float>(p.summary.level_probability));
    for (bool b : p.summary.sources) h.add(b);
    h.add(p.events.size());
    for (const planning::RiskEvent& e : p.events) {
      h.add(e.id);
      h.add(e.level);
      h.add(e.source);
      h.add(e.t_start);
      h.add(e.t_end);
      h.add(e.t_start_s);
      h.add(e.t_end_s);
      h.add(e.s_start);
      h.add(e.s_end);
      h.add(e.s_start_m);
      h.add(e.s_end_m);
      h.add(e.peak);
      h.add(e.description.view());
    }
    h.add(p.dropped_events);
  }
  return h.value();
}

}  // namespace ahead::firmware
