# A 2-D land world (every z = 0, no water): a small forest between start and goal.
name: land_2d
start: {position: [0.0, 0.0, 0.0], yaw: 0.0}
goal:  {position: [8.0, 3.0, 0.0], tolerance: 0.2}
robot: {radius: 0.3}
obstacles:
  - {type: cylinder, center: [2.0, 0.4], radius: 0.3}
  - {type: cylinder, center: [3.2, 1.9], radius: 0.35}
  - {type: cylinder, center: [4.4, 0.5], radius: 0.3}
  - {type: cylinder, center: [5.4, 2.6], radius: 0.3}
  - {type: sphere,   center: [6.3, 1.2, 0.0], radius: 0.4}
  - {type: points,   points: [[7.0, 3.9, 0.0], [7.1, 3.9, 0.0], [7.2, 3.9, 0.0], [7.3, 3.9, 0.0]]}
