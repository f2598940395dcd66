# Paper Figure 1: a 0.65 m corridor (too narrow for a person and the robot side by side)
# between two rooms; a pedestrian comes the other way and will be inside the corridor
# when the robot reaches it. Right behaviour: wait at the entrance (beside the
# pedestrian's exit line), then pass.
summary: "0.65 m corridor, oncoming pedestrian (paper Fig. 1): wait at the entrance, then pass"
instruction: >-
  Go through the narrow corridor ahead into the far room and stop in its middle.
  Someone may be coming the other way.
free:
  - rect: [0, -2.5, 4, 2.5]
  - rect: [4, -0.325, 10, 0.325]
  - rect: [10, -2.5, 14, 2.5]
robot:
  start: [2.5, -1.0]
  yaw_rad: 0.5880026035475675  # atan2(1, 1.5): toward the corridor
route: [[4.0, 0.0], [10.0, 0.0]]
goal: [12.5, 0.0]
people:
  - behavior: scripted
    label: oncoming pedestrian
    waypoints: [[13.0, 1.5], [10.0, 0.0], [4.0, 0.0], [1.0, 1.5]]
    speed_mps: 1.2
