# A 2 m corridor crossed by a 2 m corridor carrying a flow of people in both directions:
# six pedestrians walking back and forth across, entering 1.5 s apart. Those waiting
# for their start queue at the entry points (0.2 m apart), which the overlap check
# allows for people who have not started yet.
summary: "perpendicular flow of six pedestrians across the hallway"
instruction: Go straight along the hallway, across the busy crossing, and stop at its end.
free:
  - rect: [0, -1, 14, 1]
  - rect: [6, -6, 8, 6]
robot:
  start: [1.0, 0.0]
  yaw_rad: 0.0
goal: [13.0, 0.0]
route: []
people:
  - {behavior: scripted, label: crossing pedestrian, waypoints: [[6.5, 5.5], [6.9, -5.5]], loop: true, start_s: 0.0, speed_mps: 1.0}
  - {behavior: scripted, label: crossing pedestrian, waypoints: [[6.7, -5.5], [7.1000000000000005, 5.5]], loop: true, start_s: 1.5, speed_mps: 1.1}
  - {behavior: scripted, label: crossing pedestrian, waypoints: [[6.9, 5.5], [7.300000000000001, -5.5]], loop: true, start_s: 3.0, speed_mps: 1.2}
  - {behavior: scripted, label: crossing pedestrian, waypoints: [[6.5, -5.5], [6.9, 5.5]], loop: true, start_s: 4.5, speed_mps: 1.0}
  - {behavior: scripted, label: crossing pedestrian, waypoints: [[6.7, 5.5], [7.1000000000000005, -5.5]], loop: true, start_s: 6.0, speed_mps: 1.1}
  - {behavior: scripted, label: crossing pedestrian, waypoints: [[6.9, -5.5], [7.300000000000001, 5.5]], loop: true, start_s: 7.5, speed_mps: 1.2}
