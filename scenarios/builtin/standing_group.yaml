# A group of four standing on the straight line to the goal in a lobby.
summary: "group of four standing on the straight line to the goal"
instruction: Cross the lobby to the far side and stop; go around the group chatting in the middle.
free:
  - rect: [0, -4, 10, 4]
robot:
  start: [1.0, 0.0]
  yaw_rad: 0.0
route: []
goal: [9.0, 0.0]
people:
  - behavior: group
    label: group member
    members: [[5.0, 0.05], [4.6, 0.5], [4.6, -0.45], [5.4, 0.55]]
