# An open-plan office: a polygonal floor (an L), desks (0.75 m) and a full-height
# cabinet, people walking at random between the desks, one person on a phone.
summary: "open-plan office: an L-shaped floor, desks, random walkers"
instruction: Walk to the meeting corner at the far end of the office and stop there.
seed: 3                        # this file's own crowd: mixed into the run's seed
free:
  - polygon: [[0, 0], [14, 0], [14, 5], [5, 5], [5, 12], [0, 12]]
obstacles:
  - {box: [1.5, 3, 3.5, 4], height_m: 0.75}     # desks
  - {box: [1.5, 7, 3.5, 8], height_m: 0.75}
  - {box: [7, 1.5, 9, 2.5], height_m: 0.75}
  - {box: [10.5, 1.5, 12.5, 2.5], height_m: 0.75}
  - {polygon: [[13.4, 3.8], [14, 3.8], [14, 5], [13.4, 5]]}   # a cabinet, full height
robot:
  start: [1.0, 11.0]
  yaw_rad: -1.5707963267948966
goal: [12.5, 4.0]
people:
  - behavior: random_walk
    region: [0.3, 0.3, 4.7, 11.7]
    count: 4
  - behavior: random_walk
    region: [5.3, 0.3, 13.3, 4.7]
    count: 3
    speed_mps: 0.9
  - {behavior: standing, at: [4.2, 5.5], label: on the phone, sway_m: 0.3}
