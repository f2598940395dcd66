// Crowd: the simulated people. Social-force motion (Helbing & Molnar 1995, with the
// anisotropic person term of Helbing et al. 2000) toward behaviour-specific targets,
// hard non-penetration of walls and of the robot, deterministic from a seed. Whether
// people see and avoid the robot is a switch (default: they do not, CrowdNav's
// "invisible robot"); even then they cannot walk through it.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "rt/random.hpp"
#include "sim_hal/world_map.hpp"

namespace ahead::sim {

enum class PersonBehavior : uint8_t {
  kStanding,  // stays at its anchor with a small idle sway
  kPatrol,    // walks back and forth through its waypoints (pacing, vacuuming, ...)
  kWalker,    // walks to random goals (graph nodes, or points of its region), forever
  kScripted,  // waits until start_time_s, then walks its waypoints once (or in a loop)
  kFlow,      // a slot of a FlowSpec: enters in one region, walks to the other, leaves
};

// The most people one world may hold: the run view's ground-truth capacity
// (firmware_like/run_view.hpp). Scenario files are checked against it.
inline constexpr size_t kMaxPeople = 64;

// A uniform point in the box [lo, hi]. y is drawn before x: the order in which GCC
// evaluated the arguments of the former Eigen constructor, kept so crowds stay the same.
inline Point2 uniform_point(rt::Rng& rng, const Point2& lo, const Point2& hi) noexcept {
  const double y = rng.uniform(lo.y_m, hi.y_m);
  return {rng.uniform(lo.x_m, hi.x_m), y};
}

struct Region {
  Point2 min_m;
  Point2 max_m;
};

// Navigation graph for walkers: node positions and an all-pairs next-hop table.
struct WalkGraph {
  std::vector<Point2> nodes;
  std::vector<uint16_t> next_hop;  // next_hop[from * n + to]; kNoHop if unreachable
  static constexpr uint16_t kNoHop = 0xffff;
  size_t size() const { return nodes.size(); }
  uint16_t hop(size_t from, size_t to) const { return next_hop[from * nodes.size() + to]; }
};

struct PersonSpec {
  PersonBehavior behavior = PersonBehavior::kStanding;
  Point2 start_m;
  double heading_rad = 0.0;
  double preferred_speed_mps = -1.0;  // < 0: drawn from the crowd's distribution
  double speed_factor = 1.0;          // multiplies the drawn speed (running, pacing)
  std::vector<Point2> waypoints;      // patrol / scripted targets
  double start_time_s = 0.0;          // scripted: stands until then
  bool loop = false;                  // scripted: repeat the waypoints
  int region = -1;                    // walker: goals from this region; -1: graph nodes
  std::string label;                  // e.g. "bedroom:A person folding laundry on the bed."
  bool annotated = false;             // placed from the HA-VLN annotations
  // Unset: the crowd's value (CrowdParams).
  std::optional<double> radius_m;
  std::optional<double> sway_m;  // standing: amplitude of the idle motion
  std::optional<bool> see_robot;
  // A walking group's member: it keeps group_offset_m from the group's centre by slowing
  // down when ahead and hurrying when behind (after Moussaid et al. 2010's group
  // cohesion), instead of each member walking its own path at its own pace.
  int group = -1;
  Point2 group_offset_m;
};

// People entering at a rate: every 1/rate_per_s seconds (each gap varied uniformly by
// +-jitter of itself) someone appears at a free point of `from` and walks to a point of
// `to`, where they leave. At most max_active are in the world at once (preallocated
// slots); an arrival with no free slot waits for one. A slot stays empty
// kFlowSlotRestS after someone leaves it, so that a slot (PersonState::id) never holds two
// people within the tools' look-ahead (the benches' 4.8 s) or one trail sample.
inline constexpr double kFlowSlotRestS = 5.0;
struct FlowSpec {
  Region from;
  Region to;
  double rate_per_s = 0.2;
  double jitter = 0.5;  // 0: exactly periodic
  double start_s = 0.0;
  double end_s = -1.0;  // no arrivals after this (< 0: until the episode ends)
  int max_active = 8;
  PersonSpec person;  // speed, radius, whether they see the robot, label
};

// Trivially copyable snapshot of one person (truth for metrics, rendering, benches).
struct PersonState {
  Point2 position_m;
  Point2 velocity_mps;
  double radius_m = 0.25;
  double height_m = 1.7;
  uint16_t id = 0;
  PersonBehavior behavior = PersonBehavior::kStanding;
  bool blocked_by_robot = false;  // its last step was stopped by the robot
};

// Counts of a crowd's flows since configure (for tests and reports).
struct FlowCounts {
  uint32_t arrived = 0;  // people who entered
  uint32_t left = 0;     // people who reached their exit region and left
  uint32_t delayed = 0;  // steps an arrival waited for a free slot or a free spot
};

struct CrowdParams {
  double radius_m = 0.25;
  double height_m = 1.7;
  double speed_mean_mps = 1.2;  // preferred speed ~ N(mean, std) clipped to [min, max]
  double speed_std_mps = 0.2;
  double speed_min_mps = 0.5;
  double speed_max_mps = 1.8;
  bool see_robot = false;     // people avoid the robot (social force) when true
  double relaxation_s = 0.5;  // tau: time to reach the desired velocity
  double person_strength_mps2 = 2.1;
  double person_range_m = 0.3;
  double anisotropy = 0.35;  // lambda: weight of interactions behind a person
  double wall_strength_mps2 = 6.0;
  double wall_range_m = 0.1;
  double idle_sway_m = 0.08;  // amplitude of a standing person's idle motion
  double waypoint_reached_m = 0.3;
  double stuck_timeout_s = 6.0;  // a walker with no progress this long picks a new goal
};

class Crowd {
 public:
  // Set-up (allocates). graph may be null when no spec uses graph goals.
  // Flows get max_active slots each, after the specs (ids specs.size() and up).
  void configure(const CrowdParams& params, const WorldMap& map, const WalkGraph* graph, std::vector<Region> regions,
                 const std::vector<PersonSpec>& specs, uint64_t seed, const std::vector<FlowSpec>& flows = {});
  // Advances everyone by dt_s (allocation-free).
  void step(double dt_s, double time_s, const Point2& robot_position_m, double robot_radius_m) noexcept;

  // The people in the world now (a flow's slot only while someone is in it); PersonState::id
  // is the slot (0..capacity()-1), stable while the person stays.
  std::span<const PersonState> people() const {
    return flows_.empty() ? std::span<const PersonState>(states_) : present_;
  }
  size_t capacity() const { return states_.size(); }
  const CrowdParams& params() const { return params_; }
  FlowCounts flow_counts() const { return flow_counts_; }

 private:
  struct Agent {
    double preferred_speed_mps = 1.2;
    size_t waypoint = 0;     // index into the spec's waypoints / the current walker path
    int direction = 1;       // patrol direction through the waypoints
    uint16_t node = 0;       // walker: node just left or reached
    uint16_t goal_node = 0;  // walker: goal node
    Point2 goal_m;
    Point2 anchor_m;
    double sway_phase = 0.0;
    double last_progress_time_s = 0.0;
    double best_goal_distance_m = 1e9;
    bool finished = false;  // scripted, not looping, last waypoint reached
    bool present = true;    // false: a flow slot nobody is in
    bool see_robot = false;
    double sway_m = 0.0;
    int flow = -1;            // the flow of a slot
    double left_at_s = -1e9;  // ... and when its last person left
    rt::Rng rng;
  };
  struct Flow {
    FlowSpec spec;
    size_t first_slot = 0;
    double next_arrival_s = 0.0;
    rt::Rng rng;
  };
  Point2 current_target(size_t i, double time_s, bool& walking) noexcept;
  void advance_target(size_t i, double time_s) noexcept;
  void pick_walker_goal(size_t i) noexcept;
  Point2 random_free_point(const Region& region, rt::Rng& rng, double radius_m) const noexcept;
  void admit_arrivals(double time_s, const Point2& robot_position_m, double robot_radius_m) noexcept;
  bool enter(Flow& flow, double time_s, const Point2& robot_position_m, double robot_radius_m) noexcept;
  void collect_present() noexcept;

  CrowdParams params_;
  const WorldMap* map_ = nullptr;
  const WalkGraph* graph_ = nullptr;
  std::vector<Region> regions_;
  std::vector<PersonSpec> specs_;
  std::vector<Agent> agents_;
  std::vector<PersonState> states_;
  std::vector<Point2> forces_;  // scratch, sized at configure
  std::vector<Flow> flows_;
  std::vector<PersonState> present_;  // with flows: the states of the present people
  std::vector<Point2> group_center_;  // per walking group, this step (sized at configure)
  std::vector<int> group_size_;
  FlowCounts flow_counts_;
};

}  // namespace ahead::sim
