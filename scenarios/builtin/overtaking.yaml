# A slow walker ahead in a 2 m corridor, going the same way.
summary: "slow walker (0.3 m/s) ahead in a 2 m corridor"
instruction: Follow the corridor to its far end and stop there; pass the slow walker ahead politely.
free:
  - rect: [0, -1, 16, 1]
robot:
  start: [1.0, 0.0]
  yaw_rad: 0.0
route: []
goal: [15.0, 0.0]
people:
  - behavior: scripted
    label: slow walker
    waypoints: [[3.5, 0.0], [15.5, 0.0]]
    speed_mps: 0.3
