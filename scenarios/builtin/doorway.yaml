# Two rooms joined by a 0.9 m door; three people come through it toward the robot.
summary: "0.9 m door, three people coming through it"
instruction: >-
  Walk through the door into the next room and stop near its far side.
  People are coming through the door.
free:
  - rect: [0, -3, 5, 3]
  - rect: [5.2, -3, 10, 3]
doors:
  - {center: [5.1, 0.0], width_m: 0.9, depth_m: 0.2, axis: x}
robot:
  start: [1.5, -1.0]
  yaw_rad: 0.3
route: [[5.1, 0.0]]
goal: [8.5, 0.5]
people:
  - behavior: scripted
    label: person through door
    waypoints: [[8.5, 1.5], [5.6, 0.0], [4.6, 0.0], [2.0, 2.2]]
    speed_mps: 1.1
  - behavior: scripted
    label: person through door
    waypoints: [[9.0, -1.5], [5.6, 0.0], [4.6, 0.0], [2.5, -2.5]]
    start_s: 3.0
    speed_mps: 1.2
  - behavior: scripted
    label: person through door
    waypoints: [[8.0, 2.5], [5.6, 0.0], [4.6, 0.0], [1.0, 2.5]]
    start_s: 6.0
    speed_mps: 1.0
