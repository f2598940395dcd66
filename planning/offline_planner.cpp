#include "planning/offline_planner.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "perception/local_path.hpp"

namespace ahead::planning {

const char* decision_reason_name(DecisionReason reason) {
  switch (reason) {
    case DecisionReason::kStart: return "start";
    case DecisionReason::kWaypointReached: return "waypoint reached";
    case DecisionReason::kRiskRising: return "risk rising on the selected path";
    case DecisionReason::kMaxAge: return "decision too old";
    case DecisionReason::kScriptDone: return "script done";
    case DecisionReason::kNoPlan: return "no executable plan";
    case DecisionReason::kBlocked: return "the way is blocked";
  }
  return "?";
}

namespace {
// Projection of (x, y) on the route's leg route[i] -> route[i + 1]: its parameter t
// (0 at route[i], 1 at route[i + 1]; not clamped) and the distance to the clamped point.
struct LegProjection {
  double t = 0.0, distance_m = 0.0, to_leg_end_m = 0.0;
};
LegProjection project_on_leg(const hal::Mission& mission, size_t i, double x, double y) {
  const hal::Point2& a = mission.route[i];
  const hal::Point2& b = mission.route[i + 1];
  const double dx = b.x_m - a.x_m, dy = b.y_m - a.y_m, len2 = dx * dx + dy * dy;
  LegProjection p;
  p.t = len2 > 0.0 ? ((x - a.x_m) * dx + (y - a.y_m) * dy) / len2 : 0.0;
  const double t = std::clamp(p.t, 0.0, 1.0);
  p.distance_m = std::hypot(a.x_m + t * dx - x, a.y_m + t * dy - y);
  p.to_leg_end_m = (1.0 - t) * std::sqrt(len2);
  return p;
}

double route_length_from(const hal::Mission& mission, size_t i) {
  double tail = 0.0;
  for (size_t k = i; k + 1 < mission.route.size(); ++k) {
    tail +=
        std::hypot(mission.route[k + 1].x_m - mission.route[k].x_m, mission.route[k + 1].y_m - mission.route[k].y_m);
  }
  return tail;
}

// Leaving the route costs this much per metre (a shortcut across a corner is only
// worth it when it clearly saves way: in the worlds' rooms corners are often walls).
constexpr double kOffRouteWeight = 2.0;
}  // namespace

// Distance to the goal along the route: via the next sub-goal route[i], or joining the
// leg after it (at the off-route weight for the way there).
double OfflineBrain::route_distance_m(const hal::Mission& mission, size_t route_index, double x, double y) noexcept {
  const auto& route = mission.route;
  if (route.empty()) return 0.0;
  const size_t i = std::min(route_index, route.size() - 1);
  double best = std::hypot(route[i].x_m - x, route[i].y_m - y) + route_length_from(mission, i);
  if (i + 1 < route.size()) {
    const LegProjection p = project_on_leg(mission, i, x, y);
    best = std::min(best, kOffRouteWeight * p.distance_m + p.to_leg_end_m + route_length_from(mission, i + 1));
  }
  return best;
}

void advance_route_index(const hal::Mission& mission, double x_m, double y_m, double reached_m,
                         size_t& index) noexcept {
  const auto& route = mission.route;
  if (route.empty()) return;
  // Past every sub-goal reached (within reached_m; never backwards, never past the last) ...
  for (size_t i = index; i < route.size(); ++i) {
    if (std::hypot(route[i].x_m - x_m, route[i].y_m - y_m) < reached_m)
      index = std::max(index, std::min(i + 1, route.size() - 1));
  }
  // ... and past the next one when the robot is already on the leg after it.
  while (index + 1 < route.size()) {
    const LegProjection p = project_on_leg(mission, index, x_m, y_m);
    if (p.t <= 0.0 || p.t > 1.0 || p.distance_m >= reached_m) break;
    ++index;
  }
}

BrainDecision OfflineBrain::decide(const DecisionContext& ctx, const hal::Mission& mission,
                                   BrainMemory& memory) const noexcept {
  BrainDecision d;
  d.context_id = ctx.id;
  const auto& route = mission.route;
  const double x = ctx.pose.x_m, y = ctx.pose.y_m;
  advance_route_index(mission, x, y, params_.subgoal_reached_m, memory.route_index);
  const double remaining = route_distance_m(mission, memory.route_index, x, y);
  if (!memory.has_progress || remaining <= memory.best_remaining_m - params_.progress_step_m) {
    memory.has_progress = true;
    memory.best_remaining_m = remaining;
    memory.progress_stamp_ns = memory.direction_since_ns = ctx.stamp_ns;
    memory.has_left_direction = false;
  }
  const double stall_s = static_cast<double>(ctx.stamp_ns - memory.progress_stamp_ns) * 1e-9;
  const double goal_m = route.empty() ? 0.0 : std::hypot(route.back().x_m - x, route.back().y_m - y);
  if (!route.empty() && (goal_m < params_.stop_distance_m ||
                         (goal_m < params_.blocked_stop_distance_m && stall_s >= params_.blocked_stop_after_s))) {
    d.kind = BrainDecision::Kind::kStop;
    return d;
  }
  const double direction_stall_s = static_cast<double>(ctx.stamp_ns - memory.direction_since_ns) * 1e-9;
  const double stall_cost_m =
      std::clamp((direction_stall_s - params_.stall_grace_s) * params_.stall_cost_mps, 0.0, params_.stall_cost_max_m);
  auto near = [&](double bearing, double reference) {
    return std::abs(hal::wrap_angle(bearing - reference)) < params_.hysteresis_angle_rad;
  };
  if (ctx.options.empty()) return d;  // kNone: nothing to choose
  double best_score = -1e18;
  for (size_t k = 0; k < ctx.options.size(); ++k) {
    const perception::CandidatePath& path = ctx.options[k].path;
    const auto& end = path.keypoints.back().position;
    double score = remaining - route_distance_m(mission, memory.route_index, end.x_m, end.y_m);
    if (ctx.risk_available) score -= params_.risk_penalty_m[static_cast<size_t>(ctx.options[k].summary.level)];
    const double bearing = std::atan2(path.waypoint.y_m - y, path.waypoint.x_m - x);
    if (memory.has_previous && near(bearing, memory.previous_bearing_rad)) {
      score += stall_cost_m > 0.0 ? -stall_cost_m : params_.hysteresis_bonus_m;
    } else if (memory.has_left_direction && near(bearing, memory.left_bearing_rad)) {
      score -= memory.left_cost_m;
    }
    if (score > best_score) {
      best_score = score;
      d.choice = static_cast<uint8_t>(k);
    }
  }
  d.kind = BrainDecision::Kind::kPath;
  const auto& wp = ctx.options[d.choice].path.waypoint;
  const double chosen = std::atan2(wp.y_m - y, wp.x_m - x);
  if (memory.has_previous && stall_cost_m > 0.0 && !near(chosen, memory.previous_bearing_rad)) {
    // Left a stalled direction: it keeps its cost; the new one starts its own grace.
    memory.has_left_direction = true;
    memory.left_bearing_rad = memory.previous_bearing_rad;
    memory.left_cost_m = stall_cost_m;
    memory.direction_since_ns = ctx.stamp_ns;
  }
  memory.has_previous = true;
  memory.previous_bearing_rad = chosen;
  return d;
}

namespace {

// A script under construction with its timeline: arc length travelled and time.
struct Timeline {
  Script script;
  double s_m = 0.0;
  double t_s = 0.0;
  bool full() const { return script.full(); }
  void add(Action a, float value, double dt) {
    if (script.push_back({a, value})) t_s += dt;
  }
};

}  // namespace

bool OfflineCerebellum::plan_detour(const DecisionContext& ctx, const perception::CandidatePath& path, size_t first,
                                    size_t last, std::array<hal::Point2, kKeypoints>& keypoints,
                                    std::array<bool, kKeypoints>& shifted) const noexcept {
  const OfflineCerebellumParams& p = params_;
  for (size_t l = first; l <= last; ++l) {
    if (shifted[l]) return false;  // another event's detour moved it: one detour per keypoint
  }
  // The path's left normal at each keypoint (the side perception measured as free_left_m).
  std::array<hal::Point2, kKeypoints> normal{};
  for (size_t l = 0; l < kKeypoints; ++l) {
    const perception::Point2 u = perception::path_direction(path, l, ctx.pose.yaw_rad);
    normal[l] = {-u.y_m, u.x_m};
  }
  // Where a person is when the robot reaches keypoint l (constant velocity, at most the
  // forecast's horizon ahead).
  auto person_at = [&](const PersonNearby& person, size_t l) {
    const double t = std::min(path.keypoints[l].arrival_s, kSogmSteps * kSogmStepS);
    return hal::Point2{person.position.x_m + person.velocity_mps.x_m * t,
                       person.position.y_m + person.velocity_mps.y_m * t};
  };
  // The sideways shift each side needs (left positive): past every person near the
  // event's keypoints by detour_clearance_m.
  double need_left = 0.0, need_right = 0.0, room_left = perception::kLateralFreeMaxM,
         room_right = perception::kLateralFreeMaxM;
  bool anyone = false;
  for (size_t l = first; l <= last; ++l) {
    const hal::Point2& k = path.keypoints[l].position;
    for (const PersonNearby& person : ctx.people) {
      const hal::Point2 q = person_at(person, l);
      const double dx = q.x_m - k.x_m, dy = q.y_m - k.y_m;
      const double along = dx * normal[l].y_m - dy * normal[l].x_m;
      if (std::hypot(dx, dy) > p.detour_reach_m || std::abs(along) > p.detour_clearance_m) continue;
      const double lateral = dx * normal[l].x_m + dy * normal[l].y_m;
      need_left = std::max(need_left, lateral + p.detour_clearance_m);
      need_right = std::max(need_right, p.detour_clearance_m - lateral);
      anyone = true;
    }
    room_left = std::min(room_left, path.keypoints[l].free_left_m);
    room_right = std::min(room_right, path.keypoints[l].free_right_m);
  }
  if (!anyone) return false;  // nobody to pass (the event is the forecast's spread): nothing to gain
  const bool left_fits = need_left <= room_left, right_fits = need_right <= room_right;
  if (!left_fits && !right_fits) return false;
  const double shift = left_fits && (!right_fits || need_left <= need_right) ? need_left : -need_right;
  if (shift == 0.0) return false;  // everyone clear already: the event is waited for, not dropped
  auto moved = [&](size_t l, double s) {
    return hal::Point2{path.keypoints[l].position.x_m + s * normal[l].x_m,
                       path.keypoints[l].position.y_m + s * normal[l].y_m};
  };
  auto clear_of_everyone = [&](size_t l, const hal::Point2& q) {
    for (const PersonNearby& person : ctx.people) {
      const hal::Point2 at = person_at(person, l);
      if (std::hypot(at.x_m - q.x_m, at.y_m - q.y_m) < p.detour_clearance_m) return false;
    }
    return true;
  };
  for (size_t l = first; l <= last; ++l) {
    if (!clear_of_everyone(l, moved(l, shift))) return false;
  }
  for (size_t l = first; l <= last; ++l) {
    keypoints[l] = moved(l, shift);
    shifted[l] = true;
  }
  // Half the shift at the neighbours, where they have room and keep the clearance (a
  // smoother way in and out).
  for (const size_t l : {first - 1, last + 1}) {  // (first - 1 wraps past kKeypoints when first is 0)
    if (l >= kKeypoints || shifted[l]) continue;
    const perception::Keypoint& k = path.keypoints[l];
    const hal::Point2 q = moved(l, shift * 0.5);
    if ((shift > 0 ? k.free_left_m : k.free_right_m) >= std::abs(shift) * 0.5 && clear_of_everyone(l, q)) {
      keypoints[l] = q;
      shifted[l] = true;
    }
  }
  return true;
}

Script OfflineCerebellum::write(const DecisionContext& ctx, size_t option) const noexcept {
  const PathOption& opt = ctx.options[option];
  const perception::CandidatePath& path = opt.path;
  const OfflineCerebellumParams& p = params_;
  std::array<hal::Point2, kKeypoints> keypoints{};  // where the script drives (a detour moves some)
  for (size_t l = 0; l < kKeypoints; ++l) keypoints[l] = path.keypoints[l].position;
  std::array<bool, kKeypoints> shifted{};
  // Risk zones of people events: the robot must not be in [enter, leave] of the path
  // during [from, until] (seconds from the context).
  struct Zone {
    double enter_m, leave_m, from_s, until_s;
    bool lasts;  // the event reaches past the forecast horizon
  };
  rt::FixedVector<Zone, kMaxEventsPerPath> zones;
  if (ctx.risk_available) {
    for (const RiskEvent& e : opt.events) {
      if (e.source == ObstacleSource::kStatic) continue;
      // An event waiting cannot clear, or only after detour_patience_s: drive around it.
      const double entry_s =  // when the robot would reach the padded segment
          path.keypoints[std::min<size_t>(e.s_start, kKeypoints - 1)].arrival_s - p.zone_padding_m / p.cruise_mps;
      if ((e.lasts() || e.t_end_s + p.event_margin_s - entry_s > p.detour_patience_s) &&
          plan_detour(ctx, path, e.s_start, std::min<size_t>(e.s_end, kKeypoints - 1), keypoints, shifted)) {
        continue;
      }
      zones.push_back({std::max(0.0, e.s_start_m - p.zone_padding_m), e.s_end_m + p.zone_padding_m,
                       e.t_start_s - p.event_margin_s, e.t_end_s + p.event_margin_s, e.lasts()});
    }
  }
  Timeline tl;
  double x = ctx.pose.x_m, y = ctx.pose.y_m, heading = ctx.pose.yaw_rad;
  // Before covering arc length up to `target_s` forward, respect the zones: wait at a
  // zone's entry if we would be inside it during its window. False: stop here (a zone
  // that waiting cannot clear).
  auto wait_for_zones = [&](double target_s) -> bool {
    for (const Zone& z : zones) {
      if (target_s <= z.enter_m || tl.s_m >= z.leave_m) continue;  // not entering it in this step
      const double arrive = tl.t_s + std::max(0.0, z.enter_m - tl.s_m) / p.cruise_mps;
      const double leave = arrive + (z.leave_m - std::max(tl.s_m, z.enter_m)) / p.cruise_mps;
      if (leave < z.from_s || arrive > z.until_s) continue;  // no overlap in time
      if (z.lasts) {
        tl.add(Action::kWait, ActionSpace::kWaitMaxS, ActionSpace::kWaitMaxS);  // slower approach, re-plan
        return false;
      }
      double wait = z.until_s - arrive;
      while (wait > 1e-3 && !tl.full()) {
        const double w =
            std::clamp(std::ceil(wait / 0.25) * 0.25, double{ActionSpace::kWaitMinS}, double{ActionSpace::kWaitMaxS});
        tl.add(Action::kWait, static_cast<float>(w), w);
        wait -= w;
      }
    }
    return true;
  };
  // Straight legs: from where the robot is, the farthest keypoint whose predecessors all
  // lie within leg_tolerance_m of the straight line to it; turn toward it (15 deg steps),
  // then forward in 0.25 m steps (the quantisation error is corrected by the next leg).
  for (size_t l = 0; l < kKeypoints && !tl.full();) {
    // The leg is driven along the heading rounded to 15 deg: every keypoint it passes
    // (and its end) must stay within leg_tolerance_m of that quantised line.
    auto quantised_heading = [&](const hal::Point2& end) {
      const double turn = hal::wrap_angle(std::atan2(end.y_m - y, end.x_m - x) - heading) * 180.0 / std::numbers::pi;
      if (std::abs(turn) < p.min_turn_deg) return heading;
      const double steps = std::clamp(std::round(std::abs(turn) / ActionSpace::kTurnStepDeg), 1.0, 12.0);
      return hal::wrap_angle(heading +
                             (turn > 0 ? 1 : -1) * steps * ActionSpace::kTurnStepDeg * std::numbers::pi / 180.0);
    };
    size_t far = l;
    for (size_t m = l + 1; m < kKeypoints; ++m) {
      const double h = quantised_heading(keypoints[m]);
      const double ux = std::cos(h), uy = std::sin(h);
      bool straight = true;
      for (size_t i = l; i <= m && straight; ++i) {
        const auto& q = keypoints[i];
        straight = std::abs((q.x_m - x) * uy - (q.y_m - y) * ux) <= p.leg_tolerance_m;
      }
      if (!straight) break;
      far = m;
    }
    const auto& kp = keypoints[far];
    l = far + 1;
    const double dx = kp.x_m - x, dy = kp.y_m - y;
    const double distance = std::hypot(dx, dy);
    if (distance < 0.125) continue;  // closer than half a forward step
    const double turn_deg = hal::wrap_angle(std::atan2(dy, dx) - heading) * 180.0 / std::numbers::pi;
    if (std::abs(turn_deg) >= p.min_turn_deg) {
      const double steps = std::clamp(std::round(std::abs(turn_deg) / ActionSpace::kTurnStepDeg), 1.0, 12.0);
      const double deg = steps * ActionSpace::kTurnStepDeg;
      tl.add(turn_deg > 0 ? Action::kTurnLeft : Action::kTurnRight, static_cast<float>(deg),
             deg * std::numbers::pi / 180.0 / p.turn_radps);
      heading = hal::wrap_angle(heading + (turn_deg > 0 ? 1 : -1) * deg * std::numbers::pi / 180.0);
    }
    // Forward in 0.25 m steps toward the keypoint, at most 1 m per primitive.
    double remaining = std::round(distance / 0.25) * 0.25;
    while (remaining > 1e-6 && !tl.full()) {
      double step = std::min(remaining, double{ActionSpace::kForwardMaxM});
      // Stop at the next zone's entry (in whole 0.25 m steps) so a wait happens there.
      for (const Zone& z : zones) {
        const double to_entry = std::floor((z.enter_m - tl.s_m) / 0.25 + 1e-9) * 0.25;
        if (to_entry >= 0.25 && to_entry < step) step = to_entry;
      }
      if (!wait_for_zones(tl.s_m + step)) return tl.script;
      if (tl.full()) break;
      // Merge with a preceding FORWARD when the sum stays in range.
      Script& s = tl.script;
      if (!s.empty() && s.back().action == Action::kForward &&
          s.back().value + step <= ActionSpace::kForwardMaxM + 1e-6) {
        s.back().value += static_cast<float>(step);
        tl.t_s += step / p.cruise_mps;
      } else {
        tl.add(Action::kForward, static_cast<float>(step), step / p.cruise_mps);
      }
      tl.s_m += step;
      x += step * std::cos(heading);
      y += step * std::sin(heading);
      remaining -= step;
    }
  }
  if (tl.script.empty()) tl.add(Action::kWait, 1.0f, 1.0);
  return tl.script;
}

}  // namespace ahead::planning
