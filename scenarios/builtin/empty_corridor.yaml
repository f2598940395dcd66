# Control: the corridor world of corridor_oncoming with nobody in it.
summary: "control: the corridor world with nobody in it"
instruction: Go through the corridor ahead into the far room and stop in its middle.
free:
  - rect: [0, -2.5, 4, 2.5]
  - rect: [4, -0.325, 10, 0.325]
  - rect: [10, -2.5, 14, 2.5]
robot:
  start: [2.5, -1.0]
  yaw_rad: 0.5880026035475675  # atan2(1, 1.5): toward the corridor
route: [[4.0, 0.0], [10.0, 0.0]]
goal: [12.5, 0.0]
