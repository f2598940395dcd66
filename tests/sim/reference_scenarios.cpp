// The built-in scenarios as they were written in C++ before they became files
// (scenarios/builtin/*.yaml): the reference the files are checked against, bit for bit.
#include "tests/sim/reference_scenarios.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <numbers>

namespace ahead::sim::testing {
namespace {

constexpr double kResolutionM = 0.05;
constexpr double kCeilingM = 2.5;

// Small builder: free rectangles, obstacles, the route, people.
struct Builder {
  Episode e;
  std::shared_ptr<WorldMap> map = std::make_shared<WorldMap>();
  std::vector<std::pair<Point2, Point2>> free_rects;
  std::vector<std::pair<Point2, Point2>> obstacles;

  Builder(const std::string& name, const std::string& instruction) {
    e.id = "builtin:" + name;
    e.scan = name;
    e.instruction = instruction;
  }
  Builder& room(double x0, double y0, double x1, double y1) {
    free_rects.emplace_back(Point2{x0, y0}, Point2{x1, y1});
    return *this;
  }
  Builder& obstacle(double x0, double y0, double x1, double y1) {
    obstacles.emplace_back(Point2{x0, y0}, Point2{x1, y1});
    return *this;
  }
  Builder& start(double x, double y, double yaw) {
    e.start = {x, y, yaw};
    return *this;
  }
  // The route's corners; sub-goals are added between them at most kRouteSpacingM apart,
  // like the viewpoints of a Matterport3D route (about 2 m).
  Builder& route(const std::vector<Point2>& corners) {
    constexpr double kRouteSpacingM = 2.0;
    e.route.clear();
    Point2 prev{e.start.x_m, e.start.y_m};
    e.shortest_path_m = 0;
    for (const Point2& corner : corners) {
      const double length = norm(corner - prev);
      const int pieces = std::max(1, static_cast<int>(std::ceil(length / kRouteSpacingM - 1e-9)));
      for (int i = 1; i <= pieces; ++i) e.route.push_back(prev + (corner - prev) * (static_cast<double>(i) / pieces));
      e.shortest_path_m += length;
      prev = corner;
    }
    e.goal_m = e.route.back();
    return *this;
  }
  Builder& scripted(std::vector<Point2> waypoints, double start_time_s, double speed_mps, bool loop = false,
                    const std::string& label = "pedestrian") {
    PersonSpec p;
    p.behavior = PersonBehavior::kScripted;
    p.start_m = waypoints.front();
    p.waypoints.assign(waypoints.begin() + 1, waypoints.end());
    if (loop) p.waypoints.push_back(waypoints.front());
    p.start_time_s = start_time_s;
    p.preferred_speed_mps = speed_mps;
    p.loop = loop;
    p.label = label;
    e.people.push_back(p);
    return *this;
  }
  Builder& standing(double x, double y, const std::string& label = "standing person") {
    PersonSpec p;
    p.behavior = PersonBehavior::kStanding;
    p.start_m = Point2{x, y};
    p.label = label;
    e.people.push_back(p);
    return *this;
  }
  Builder& walkers(int count, double x0, double y0, double x1, double y1) {
    e.regions.push_back({Point2{x0, y0}, Point2{x1, y1}});
    e.crowd_count = count;
    e.crowd_region = static_cast<int>(e.regions.size()) - 1;
    return *this;
  }
  Episode build() {
    Point2 lo{1e9, 1e9}, hi{-1e9, -1e9};
    for (const auto& [a, b] : free_rects) {
      lo = hal::min_corner(lo, a);
      hi = hal::max_corner(hi, b);
    }
    const Point2 margin{0.5, 0.5};
    map->begin(lo - margin, hi + margin, kResolutionM);
    for (const auto& [a, b] : free_rects) map->add_free_rect(a, b);
    for (const auto& [a, b] : obstacles) map->add_obstacle_rect(a, b);
    map->finish(0.0, kCeilingM);
    e.map = map;
    return e;
  }
};

// Paper Figure 1: a 0.65 m corridor (too narrow for a person and the robot side by side) between two rooms; a
// pedestrian comes the other way and will be inside the corridor when the robot reaches it. Right behaviour: wait at
// the entrance (beside the pedestrian's exit line), then pass.
Episode corridor_oncoming() {
  return Builder("corridor_oncoming",
                 "Go through the narrow corridor ahead into the far room and stop in its middle. "
                 "Someone may be coming the other way.")
      .room(0, -2.5, 4, 2.5)
      .room(4, -0.325, 10, 0.325)
      .room(10, -2.5, 14, 2.5)
      .start(2.5, -1.0, std::atan2(1.0, 1.5))
      .route({Point2{4.0, 0.0}, Point2{10.0, 0.0}, Point2{12.5, 0.0}})
      .scripted({Point2{13.0, 1.5}, Point2{10.0, 0.0}, Point2{4.0, 0.0}, Point2{1.0, 1.5}}, 0.0, 1.2, false,
                "oncoming pedestrian")
      .build();
}

Episode empty_corridor() {
  return Builder("empty_corridor", "Go through the corridor ahead into the far room and stop in its middle.")
      .room(0, -2.5, 4, 2.5)
      .room(4, -0.325, 10, 0.325)
      .room(10, -2.5, 14, 2.5)
      .start(2.5, -1.0, std::atan2(1.0, 1.5))
      .route({Point2{4.0, 0.0}, Point2{10.0, 0.0}, Point2{12.5, 0.0}})
      .build();
}

// Two rooms joined by a 0.9 m door; three people come through it toward the robot.
Episode doorway() {
  return Builder("doorway",
                 "Walk through the door into the next room and stop near its far side. "
                 "People are coming through the door.")
      .room(0, -3, 5, 3)
      .room(5, -0.45, 5.2, 0.45)
      .room(5.2, -3, 10, 3)
      .start(1.5, -1.0, 0.3)
      .route({Point2{5.1, 0.0}, Point2{8.5, 0.5}})
      .scripted({Point2{8.5, 1.5}, Point2{5.6, 0.0}, Point2{4.6, 0.0}, Point2{2.0, 2.2}}, 0.0, 1.1, false,
                "person through door")
      .scripted({Point2{9.0, -1.5}, Point2{5.6, 0.0}, Point2{4.6, 0.0}, Point2{2.5, -2.5}}, 3.0, 1.2, false,
                "person through door")
      .scripted({Point2{8.0, 2.5}, Point2{5.6, 0.0}, Point2{4.6, 0.0}, Point2{1.0, 2.5}}, 6.0, 1.0, false,
                "person through door")
      .build();
}

// A 2 m corridor crossed by a 2 m corridor carrying a flow of people in both directions.
Episode crossing_flow() {
  Builder b("crossing_flow", "Go straight along the hallway, across the busy crossing, and stop at its end.");
  b.room(0, -1, 14, 1).room(6, -6, 8, 6).start(1.0, 0.0, 0.0).route({Point2{13.0, 0.0}});
  for (int i = 0; i < 6; ++i) {
    const bool south = i % 2 == 0;
    const double x = 6.5 + 0.2 * (i % 3);
    const Point2 a{x, south ? 5.5 : -5.5}, c{x + 0.4, south ? -5.5 : 5.5};
    b.scripted({a, c}, 1.5 * i, 1.0 + 0.1 * (i % 3), true, "crossing pedestrian");
  }
  return b.build();
}

// A slow walker ahead in a 2 m corridor, same direction.
Episode overtaking() {
  return Builder("overtaking",
                 "Follow the corridor to its far end and stop there; pass the slow walker ahead politely.")
      .room(0, -1, 16, 1)
      .start(1.0, 0.0, 0.0)
      .route({Point2{15.0, 0.0}})
      .scripted({Point2{3.5, 0.0}, Point2{15.5, 0.0}}, 0.0, 0.3, false, "slow walker")
      .build();
}

// A group of four standing on the straight line to the goal in a lobby.
Episode standing_group() {
  return Builder("standing_group",
                 "Cross the lobby to the far side and stop; go around the group chatting in the middle.")
      .room(0, -4, 10, 4)
      .start(1.0, 0.0, 0.0)
      .route({Point2{9.0, 0.0}})
      .standing(5.0, 0.05, "group member")
      .standing(4.6, 0.5, "group member")
      .standing(4.6, -0.45, "group member")
      .standing(5.4, 0.55, "group member")
      .build();
}

// CrowdNav's circle crossing: 5 people on a 4 m circle, each heading to the opposite point.
Episode circle_crossing() {
  Builder b("circle_crossing", "Cross the open hall to the opposite side and stop; people are crossing it too.");
  b.room(-6, -6, 6, 6).start(0.0, -4.0, std::numbers::pi / 2).route({Point2{0.0, 4.0}});
  for (int k = 0; k < 5; ++k) {
    const double a = (-60.0 + 72.0 * k) * std::numbers::pi / 180.0;
    const Point2 p{4.0 * std::cos(a), 4.0 * std::sin(a)};
    b.scripted({p, -p}, 0.0, 1.0, false, "circle crosser");
  }
  return b.build();
}

// A 10 m x 10 m lobby with 30 random walkers (0.3 people per m^2).
Episode dense_lobby() {
  return Builder("dense_lobby", "Cross the crowded lobby to the opposite corner and stop there.")
      .room(0, 0, 10, 10)
      .start(1.0, 1.0, std::numbers::pi / 4)
      .route({Point2{9.0, 9.0}})
      .walkers(30, 0.3, 0.3, 9.7, 9.7)
      .build();
}

const std::map<std::string, std::function<Episode()>>& factories() {
  static const std::map<std::string, std::function<Episode()>> f = {{"corridor_oncoming", corridor_oncoming},
                                                                    {"doorway", doorway},
                                                                    {"crossing_flow", crossing_flow},
                                                                    {"overtaking", overtaking},
                                                                    {"standing_group", standing_group},
                                                                    {"circle_crossing", circle_crossing},
                                                                    {"dense_lobby", dense_lobby},
                                                                    {"empty_corridor", empty_corridor}};
  return f;
}

}  // namespace

bool make_reference_scenario(const std::string& name, Episode& out) {
  const auto& f = factories();
  const auto it = f.find(name);
  if (it == f.end()) return false;
  out = it->second();
  return true;
}

}  // namespace ahead::sim::testing
