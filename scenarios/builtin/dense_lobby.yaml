# A 10 m x 10 m lobby with 30 random walkers (0.3 people per m^2).
summary: "10 m x 10 m lobby with 30 random walkers (0.3 people/m^2)"
instruction: Cross the crowded lobby to the opposite corner and stop there.
free:
  - rect: [0, 0, 10, 10]
robot:
  start: [1.0, 1.0]
  yaw_rad: 0.7853981633974483  # pi / 4
route: []
goal: [9.0, 9.0]
people:
  - behavior: random_walk
    label: background walker
    region: [0.3, 0.3, 9.7, 9.7]
    count: 30
