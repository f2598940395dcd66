name: broken
free:
  - rect: [[0, 0], [1]]
