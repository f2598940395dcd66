# A lift lobby at rush hour: people leave the two lifts at a rate and walk to the exit
# corridor, a few wait in front of the lifts, a bench (0.45 m: lower than a person)
# stands in the middle. The robot crosses the lobby to the corridor the people use.
summary: "lift lobby at rush hour: a flow out of the lifts, people waiting, a bench"
instruction: Cross the lift lobby and go down the corridor on the right; stop at its end.
time_limit_s: 90
free:
  - rect: [0, 0, 10, 8]        # the lobby
  - rect: [10, 3, 18, 5]       # the exit corridor, 2 m wide
  - rect: [2, 8, 4, 9.5]       # two lift cars
  - rect: [6, 8, 8, 9.5]
obstacles:
  - {box: [4.2, 3.6, 5.8, 4.2], height_m: 0.45}   # a bench
robot:
  start: [1.0, 1.0]
  yaw_deg: 30
goal: [17.0, 4.0]              # no route: one is planned around the bench
people:
  - behavior: flow             # out of the left lift, down the corridor
    from: [2.2, 8.2, 3.8, 9.3]
    to: [16.5, 3.2, 17.8, 4.8]
    rate_per_min: 6
    max_active: 5
    speed_mps: 1.3
  - behavior: flow             # out of the right lift, from 5 s on
    from: [6.2, 8.2, 7.8, 9.3]
    to: [16.5, 3.2, 17.8, 4.8]
    rate_per_min: 6
    max_active: 5
    start_s: 5
  - {behavior: standing, at: [3.0, 7.2], label: waiting for the lift}
  - {behavior: standing, at: [3.7, 7.0], label: waiting for the lift, sway_m: 0.15}
  - {behavior: standing, at: [7.2, 7.3], label: waiting for the lift, radius_m: 0.3}
