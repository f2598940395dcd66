name: x
free:
  - rect: [[0, 0], [10, 4]]
robot: {start: [1, 2], yaw_deg: 0}
goal: [9, 2]
people:
  - scripted: {waypoints: [[5, 2], [5, 3]], speed_mps: 9}
