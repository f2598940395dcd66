# A queue at a door: four people wait in line before a 1 m door, a group of three walks
# out through it toward the robot, and someone inside paces back and forth.
summary: "a queue at a 1 m door, a group coming out, someone pacing"
instruction: Go through the door into the hall and stop by the far wall.
free:
  - rect: [0, 0, 8, 6]         # the foyer
  - rect: [8.2, 0, 16, 6]      # the hall
doors:
  - {center: [8.1, 3.0], width_m: 1.0, depth_m: 0.2, axis: x}
obstacles:
  - {wall: [[2, 5.5], [6, 5.5]], thickness_m: 0.2}   # a partition in the foyer
robot:
  start: [1.0, 1.0]
route: [[7.0, 3.0], [9.5, 3.0]]
goal: [14.5, 3.0]
people:
  - behavior: group            # standing in line: members at explicit places
    label: queueing
    members: [[7.3, 3.6], [6.6, 3.7], [5.9, 3.8], [5.2, 3.8]]
    sway_m: 0.05
  - behavior: group            # walking out together, keeping their shape
    label: leaving together
    center: [12.5, 3.0]
    count: 3
    spacing_m: 0.9
    waypoints: [[9.2, 3.0], [7.0, 2.6], [3.0, 1.5]]
    start_s: 4
    speed_mps: 1.0
  - behavior: scripted         # pacing: a loop between two points
    label: pacing
    waypoints: [[11, 5], [15, 5]]
    loop: true
    speed_mps: 0.8
    sees_robot: true
