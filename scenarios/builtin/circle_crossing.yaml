# CrowdNav's circle crossing: 5 people on a 4 m circle, each heading to the opposite
# point (at -60 + 72 k degrees; the coordinates are 4 cos, 4 sin of those angles).
summary: "CrowdNav circle crossing: 5 people on a 4 m circle to the opposite point"
instruction: Cross the open hall to the opposite side and stop; people are crossing it too.
free:
  - rect: [-6, -6, 6, 6]
robot:
  start: [0.0, -4.0]
  yaw_rad: 1.5707963267948966  # pi / 2
route: []
goal: [0.0, 4.0]
people:
  - {behavior: scripted, label: circle crosser, speed_mps: 1.0, waypoints: [[2.0000000000000004, -3.4641016151377544], [-2.0000000000000004, 3.4641016151377544]]}
  - {behavior: scripted, label: circle crosser, speed_mps: 1.0, waypoints: [[3.9125904029352228, 0.8316467632710373], [-3.9125904029352228, -0.8316467632710373]]}
  - {behavior: scripted, label: circle crosser, speed_mps: 1.0, waypoints: [[0.41811385307061383, 3.978087581473093], [-0.41811385307061383, -3.978087581473093]]}
  - {behavior: scripted, label: circle crosser, speed_mps: 1.0, waypoints: [[-3.654181830570403, 1.6269465723032017], [3.654181830570403, -1.6269465723032017]]}
  - {behavior: scripted, label: circle crosser, speed_mps: 1.0, waypoints: [[-2.676522425435434, -2.972579301909576], [2.676522425435434, 2.972579301909576]]}
