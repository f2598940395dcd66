// Small hand-made worlds for the simulator's unit tests.
#pragma once

#include <memory>

#include "sim_hal/episode.hpp"

namespace ahead::sim::testing {

// A closed rectangular room [0, w] x [0, h] (free), walls beyond.
inline std::shared_ptr<WorldMap> room(double w, double h, double resolution = 0.05) {
  auto map = std::make_shared<WorldMap>();
  map->begin(Point2{-1, -1}, Point2{w + 1, h + 1}, resolution);
  map->add_free_rect(Point2{0, 0}, Point2{w, h});
  map->finish(0.0, 2.5);
  return map;
}

inline Episode room_episode(double w, double h, const hal::Pose2D& start, const Point2& goal) {
  Episode e;
  e.id = "test:room";
  e.scan = "room";
  e.instruction = "go";
  e.start = start;
  e.goal_m = goal;
  e.route = {goal};
  e.shortest_path_m = norm(goal - Point2{start.x_m, start.y_m});
  e.map = room(w, h);
  return e;
}

}  // namespace ahead::sim::testing
