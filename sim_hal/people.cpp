#include "sim_hal/people.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace ahead::sim {
namespace {
// An unseen robot is felt only when touching (gap below this).
constexpr double kFeltContactM = 0.01;
}  // namespace

void Crowd::configure(const CrowdParams& params, const WorldMap& map, const WalkGraph* graph,
                      std::vector<Region> regions, const std::vector<PersonSpec>& specs, uint64_t seed,
                      const std::vector<FlowSpec>& flows) {
  params_ = params;
  map_ = &map;
  graph_ = graph;
  regions_ = std::move(regions);
  specs_ = specs;
  flows_.clear();
  for (size_t f = 0; f < flows.size(); ++f) {
    Flow flow{flows[f], specs_.size(), flows[f].start_s, rt::Rng(rt::derive_seed(seed, 5000 + f))};
    PersonSpec slot = flows[f].person;
    slot.behavior = PersonBehavior::kFlow;
    slot.start_m = 0.5 * (flows[f].from.min_m + flows[f].from.max_m);
    specs_.insert(specs_.end(), static_cast<size_t>(std::max(0, flows[f].max_active)), slot);
    flows_.push_back(flow);
  }
  flow_counts_ = {};
  agents_.assign(specs_.size(), Agent{});
  states_.assign(specs_.size(), PersonState{});
  forces_.assign(specs_.size(), Point2{});
  present_.clear();
  present_.reserve(specs_.size());
  for (size_t i = 0; i < specs.size(); ++i) {  // kFlow is for a flow's own slots
    if (specs_[i].behavior == PersonBehavior::kFlow) specs_[i].behavior = PersonBehavior::kStanding;
  }
  for (size_t i = 0; i < specs_.size(); ++i) {
    const PersonSpec& spec = specs_[i];
    Agent& a = agents_[i];
    a.rng.reseed(rt::derive_seed(seed, 1000 + i));
    double speed = spec.preferred_speed_mps;
    if (speed < 0) {
      speed = std::clamp(a.rng.normal(params.speed_mean_mps, params.speed_std_mps), params.speed_min_mps,
                         params.speed_max_mps);
    }
    a.preferred_speed_mps = std::min(speed * spec.speed_factor, params.speed_max_mps);
    a.anchor_m = spec.start_m;
    a.sway_phase = a.rng.uniform(0.0, 2.0 * std::numbers::pi);
    a.see_robot = spec.see_robot.value_or(params.see_robot);
    a.sway_m = spec.sway_m.value_or(params.idle_sway_m);
    a.present = spec.behavior != PersonBehavior::kFlow;
    PersonState& s = states_[i];
    s.position_m = spec.start_m;
    s.radius_m = spec.radius_m.value_or(params.radius_m);
    s.height_m = params.height_m;
    s.id = static_cast<uint16_t>(i);
    s.behavior = spec.behavior;
    if (spec.behavior == PersonBehavior::kWalker) {
      if (spec.region < 0 && graph_ != nullptr && graph_->size() > 0) {
        size_t nearest = 0;
        for (size_t n = 1; n < graph_->size(); ++n) {
          if (squared_norm(graph_->nodes[n] - spec.start_m) < squared_norm(graph_->nodes[nearest] - spec.start_m)) {
            nearest = n;
          }
        }
        a.node = static_cast<uint16_t>(nearest);
      }
      pick_walker_goal(i);
    }
  }
  for (Flow& flow : flows_) {
    for (size_t k = 0; k < static_cast<size_t>(std::max(0, flow.spec.max_active)); ++k)
      agents_[flow.first_slot + k].flow = static_cast<int>(&flow - flows_.data());
  }
  int groups = 0;
  for (const PersonSpec& spec : specs_) groups = std::max(groups, spec.group + 1);
  group_center_.assign(static_cast<size_t>(groups), Point2{});
  group_size_.assign(static_cast<size_t>(groups), 0);
  collect_present();
}

Point2 Crowd::random_free_point(const Region& region, rt::Rng& rng, double radius_m) const noexcept {
  for (int attempt = 0; attempt < 64; ++attempt) {
    Point2 p = uniform_point(rng, region.min_m, region.max_m);
    if (map_->clearance_m(p) > radius_m + 0.05) return p;
  }
  return 0.5 * (region.min_m + region.max_m);
}

void Crowd::collect_present() noexcept {
  if (flows_.empty()) return;
  present_.clear();
  for (size_t i = 0; i < states_.size(); ++i) {
    if (agents_[i].present) present_.push_back(states_[i]);
  }
}

// Someone enters through the flow's free slot, at a free spot of its entry region (away
// from the present people and the robot). false: no slot or no spot this step.
bool Crowd::enter(Flow& flow, double time_s, const Point2& robot_position_m, double robot_radius_m) noexcept {
  size_t slot = states_.size();
  for (size_t k = 0; k < static_cast<size_t>(std::max(0, flow.spec.max_active)); ++k) {
    const Agent& candidate = agents_[flow.first_slot + k];
    if (!candidate.present && time_s - candidate.left_at_s >= kFlowSlotRestS) {
      slot = flow.first_slot + k;
      break;
    }
  }
  if (slot == states_.size()) return false;
  PersonState& s = states_[slot];
  Agent& a = agents_[slot];
  for (int attempt = 0; attempt < 16; ++attempt) {
    const Point2 p = uniform_point(flow.rng, flow.spec.from.min_m, flow.spec.from.max_m);
    bool free =
        map_->clearance_m(p) > s.radius_m + 0.05 && norm(p - robot_position_m) > s.radius_m + robot_radius_m + 0.2;
    for (size_t j = 0; j < states_.size() && free; ++j) {
      if (agents_[j].present && norm(states_[j].position_m - p) < s.radius_m + states_[j].radius_m + 0.1) free = false;
    }
    if (!free) continue;
    const PersonSpec& spec = specs_[slot];
    const double speed = spec.preferred_speed_mps >= 0
                             ? spec.preferred_speed_mps
                             : std::clamp(a.rng.normal(params_.speed_mean_mps, params_.speed_std_mps),
                                          params_.speed_min_mps, params_.speed_max_mps);
    a.preferred_speed_mps = std::min(speed * spec.speed_factor, params_.speed_max_mps);
    a.goal_m = random_free_point(flow.spec.to, flow.rng, s.radius_m);
    a.best_goal_distance_m = 1e9;
    a.present = true;
    s.position_m = p;
    s.velocity_mps = Point2{};
    s.blocked_by_robot = false;
    return true;
  }
  return false;
}

void Crowd::admit_arrivals(double time_s, const Point2& robot_position_m, double robot_radius_m) noexcept {
  for (Flow& flow : flows_) {
    if (!(flow.spec.rate_per_s > 0.0)) continue;  // no arrivals (the loader refuses such a flow)
    const double interval_s = 1.0 / flow.spec.rate_per_s;
    while (time_s >= flow.next_arrival_s && (flow.spec.end_s < 0 || flow.next_arrival_s <= flow.spec.end_s)) {
      if (!enter(flow, time_s, robot_position_m, robot_radius_m)) {
        ++flow_counts_.delayed;  // tried again next step
        break;
      }
      ++flow_counts_.arrived;
      flow.next_arrival_s += interval_s * (1.0 + flow.spec.jitter * flow.rng.uniform(-1.0, 1.0));
    }
  }
}

void Crowd::pick_walker_goal(size_t i) noexcept {
  const PersonSpec& spec = specs_[i];
  Agent& a = agents_[i];
  a.best_goal_distance_m = 1e9;
  if (spec.region >= 0 && static_cast<size_t>(spec.region) < regions_.size()) {
    a.goal_m = random_free_point(regions_[static_cast<size_t>(spec.region)], a.rng, states_[i].radius_m);
    return;
  }
  if (graph_ == nullptr || graph_->size() < 2) {
    a.goal_m = states_[i].position_m;
    return;
  }
  for (int attempt = 0; attempt < 16; ++attempt) {
    const auto goal = static_cast<uint16_t>(a.rng.below(graph_->size()));
    if (goal != a.node && graph_->hop(a.node, goal) != WalkGraph::kNoHop) {
      a.goal_node = goal;
      break;
    }
  }
  const uint16_t next = graph_->hop(a.node, a.goal_node);
  a.goal_m = graph_->nodes[next == WalkGraph::kNoHop ? a.node : next];
}

// The point person i walks toward now; walking=false for people who only hold a place.
Point2 Crowd::current_target(size_t i, double time_s, bool& walking) noexcept {
  const PersonSpec& spec = specs_[i];
  Agent& a = agents_[i];
  walking = true;
  switch (spec.behavior) {
    case PersonBehavior::kStanding:
      walking = false;
      return a.anchor_m +
             a.sway_m * Point2{std::sin(0.6 * time_s + a.sway_phase), std::cos(0.4 * time_s + a.sway_phase)};
    case PersonBehavior::kPatrol:
      if (spec.waypoints.empty()) {
        walking = false;
        return a.anchor_m;
      }
      return spec.waypoints[a.waypoint];
    case PersonBehavior::kScripted:
      if (time_s < spec.start_time_s || a.finished || spec.waypoints.empty()) {
        walking = false;
        return a.finished && !spec.waypoints.empty() ? spec.waypoints.back() : spec.start_m;
      }
      return spec.waypoints[a.waypoint];
    case PersonBehavior::kWalker:
    case PersonBehavior::kFlow: return a.goal_m;
  }
  return states_[i].position_m;
}

void Crowd::advance_target(size_t i, double time_s) noexcept {
  const PersonSpec& spec = specs_[i];
  Agent& a = agents_[i];
  a.best_goal_distance_m = 1e9;
  a.last_progress_time_s = time_s;
  switch (spec.behavior) {
    case PersonBehavior::kStanding: break;
    case PersonBehavior::kPatrol: {
      const size_t n = spec.waypoints.size();
      if (n < 2) break;
      if ((a.direction > 0 && a.waypoint + 1 == n) || (a.direction < 0 && a.waypoint == 0)) a.direction = -a.direction;
      a.waypoint = static_cast<size_t>(static_cast<long>(a.waypoint) + a.direction);
      break;
    }
    case PersonBehavior::kScripted:
      if (a.waypoint + 1 < spec.waypoints.size()) {
        ++a.waypoint;
      } else if (spec.loop) {
        a.waypoint = 0;
      } else {
        a.finished = true;
      }
      break;
    case PersonBehavior::kWalker:
      if (spec.region < 0 && graph_ != nullptr && graph_->size() > 1) {
        const uint16_t next = graph_->hop(a.node, a.goal_node);
        if (next != WalkGraph::kNoHop) a.node = next;
        if (a.node == a.goal_node) {
          pick_walker_goal(i);
        } else {
          const uint16_t after = graph_->hop(a.node, a.goal_node);
          a.goal_m = graph_->nodes[after == WalkGraph::kNoHop ? a.node : after];
        }
      } else {
        pick_walker_goal(i);
      }
      break;
    case PersonBehavior::kFlow:  // at the exit: leaves the world
      a.present = false;
      a.left_at_s = time_s;
      ++flow_counts_.left;
      break;
  }
}

void Crowd::step(double dt_s, double time_s, const Point2& robot_position_m, double robot_radius_m) noexcept {
  const CrowdParams& p = params_;
  const size_t n = states_.size();
  admit_arrivals(time_s, robot_position_m, robot_radius_m);
  if (!group_center_.empty()) {
    std::fill(group_center_.begin(), group_center_.end(), Point2{});
    std::fill(group_size_.begin(), group_size_.end(), 0);
    for (size_t i = 0; i < n; ++i) {
      if (const int g = specs_[i].group; g >= 0) {
        group_center_[static_cast<size_t>(g)] += states_[i].position_m - specs_[i].group_offset_m;
        ++group_size_[static_cast<size_t>(g)];
      }
    }
    for (size_t g = 0; g < group_center_.size(); ++g) group_center_[g] *= 1.0 / std::max(1, group_size_[g]);
  }
  // Forces from the current state of everyone (synchronous update: order-independent).
  for (size_t i = 0; i < n; ++i) {
    PersonState& s = states_[i];
    Agent& a = agents_[i];
    if (!a.present) continue;
    bool walking = true;
    const Point2 target = current_target(i, time_s, walking);
    const Point2 to_target = target - s.position_m;
    const double distance = norm(to_target);
    if (walking && distance < p.waypoint_reached_m) {
      advance_target(i, time_s);
    } else if (walking) {
      if (distance < a.best_goal_distance_m - 0.2) {
        a.best_goal_distance_m = distance;
        a.last_progress_time_s = time_s;
      } else if (time_s - a.last_progress_time_s > p.stuck_timeout_s) {
        if (specs_[i].behavior == PersonBehavior::kWalker) {
          pick_walker_goal(i);  // jammed: go somewhere else
          a.last_progress_time_s = time_s;
        } else if (specs_[i].behavior == PersonBehavior::kFlow) {
          a.goal_m = random_free_point(flows_[static_cast<size_t>(a.flow)].spec.to, a.rng, s.radius_m);
          a.best_goal_distance_m = 1e9;
          a.last_progress_time_s = time_s;
        }
      }
    }
    const Point2 heading = distance > 1e-6 ? to_target / distance : Point2{};
    double cruise = walking ? a.preferred_speed_mps : 0.3;
    Point2 to_place;  // a walking group's member: from where it is to its place in the group
    if (const int g = specs_[i].group; g >= 0 && walking) {
      to_place = group_center_[static_cast<size_t>(g)] + specs_[i].group_offset_m - s.position_m;
      cruise *= std::clamp(1.0 + dot(to_place, heading) / 0.25, 0.2, 1.3);  // ahead of its place: slower
      to_place -= dot(to_place, heading) * heading;                         // beside it: steers back
    }
    const double speed = std::min(cruise, distance / p.relaxation_s);
    Point2 force = specs_[i].group < 0
                       ? (speed * heading - s.velocity_mps) / p.relaxation_s
                       : (speed * heading + to_place / p.relaxation_s - s.velocity_mps) / p.relaxation_s;

    const Point2 facing = norm(s.velocity_mps) > 0.1 ? normalized(s.velocity_mps) : heading;
    auto repel = [&](const Point2& other, double other_radius, double strength, double range) {
      const Point2 d = s.position_m - other;
      const double dist = norm(d);
      if (dist > 3.0 || dist < 1e-9) return;
      const Point2 normal = d / dist;
      const double cos_phi = -dot(normal, facing);
      const double weight = p.anisotropy + (1.0 - p.anisotropy) * 0.5 * (1.0 + cos_phi);
      force += strength * std::exp((s.radius_m + other_radius - dist) / range) * weight * normal;
    };
    for (size_t j = 0; j < n; ++j) {
      if (j != i && agents_[j].present)
        repel(states_[j].position_m, states_[j].radius_m, p.person_strength_mps2, p.person_range_m);
    }
    // An unseen robot is felt on contact: people then step around it, to their right
    // (the sidestep breaks the symmetry of a head-on meeting).
    const Point2 from_robot = s.position_m - robot_position_m;
    const double robot_gap = norm(from_robot) - s.radius_m - robot_radius_m;
    if (a.see_robot || robot_gap < kFeltContactM)
      repel(robot_position_m, robot_radius_m, p.person_strength_mps2, p.person_range_m);
    if (robot_gap < kFeltContactM && dot(heading, from_robot) < 0.0) {
      force += p.person_strength_mps2 * Point2{heading.y_m, -heading.x_m};
    }
    const double clearance = map_->clearance_m(s.position_m);
    if (clearance < 1.0) {
      force += p.wall_strength_mps2 * std::exp((s.radius_m - clearance) / p.wall_range_m) *
               map_->clearance_gradient(s.position_m);
    }
    forces_[i] = force;
  }

  for (size_t i = 0; i < n; ++i) {
    PersonState& s = states_[i];
    if (!agents_[i].present) continue;
    const double max_speed = std::max(1.3 * agents_[i].preferred_speed_mps, 0.3);
    Point2 v = s.velocity_mps + forces_[i] * dt_s;
    if (norm(v) > max_speed) v *= max_speed / norm(v);
    Point2 next = s.position_m + v * dt_s;
    // Walls are hard: slide along them, or stay.
    if (map_->clearance_m(next) < s.radius_m) {
      const Point2 g = map_->clearance_gradient(next);
      Point2 delta = next - s.position_m;
      delta -= std::min(0.0, dot(delta, g)) * g;
      next = s.position_m + delta;
      if (map_->clearance_m(next) < std::min(s.radius_m, map_->clearance_m(s.position_m))) next = s.position_m;
    }
    // The robot is hard too: nobody walks through it, seen or not. A person who bumps
    // into it slides around it (where the walls leave room), like along a wall.
    const double contact = s.radius_m + robot_radius_m;
    const double robot_distance_next = norm(next - robot_position_m);
    s.blocked_by_robot = robot_distance_next < contact && robot_distance_next < norm(s.position_m - robot_position_m);
    if (s.blocked_by_robot) {
      const Point2 away = s.position_m - robot_position_m;
      const Point2 normal = norm(away) > 1e-9 ? normalized(away) : Point2{1.0, 0.0};
      Point2 delta = next - s.position_m;
      delta -= std::min(0.0, dot(delta, normal)) * normal;
      next = s.position_m + delta;
      if (norm(next - robot_position_m) < std::min(contact, norm(away)) ||
          map_->clearance_m(next) < std::min(s.radius_m, map_->clearance_m(s.position_m))) {
        next = s.position_m;
      }
    }
    s.velocity_mps = (next - s.position_m) / dt_s;
    s.position_m = next;
  }
  collect_present();
}

}  // namespace ahead::sim
