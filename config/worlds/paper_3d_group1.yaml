# Paper Figures 12-13 (group 1): a 3-D land -> water world with 10 obstacles.
name: paper_3d_group1
start: {position: [0.0, 0.0, 0.0], yaw: 0.6}
goal:  {position: [10.0, 8.0, -1.5], tolerance: 0.25}
robot: {radius: 0.3}
obstacles:
  - {type: cylinder, center: [1.6, 1.7], radius: 0.3}
  - {type: sphere,   center: [2.8, 1.2, 0.0], radius: 0.4}
  - {type: cylinder, center: [3.0, 3.4], radius: 0.3}
  - {type: sphere,   center: [4.4, 3.0, 0.0], radius: 0.35}
  - {type: sphere,   center: [6.4, 5.4, -0.5], radius: 0.45}
  - {type: sphere,   center: [7.0, 4.0, -0.9], radius: 0.4}
  - {type: sphere,   center: [7.8, 6.8, -1.2], radius: 0.45}
  - {type: sphere,   center: [8.6, 5.6, -1.5], radius: 0.4}
  - {type: sphere,   center: [9.2, 7.2, -0.6], radius: 0.35}
  - {type: sphere,   center: [10.8, 6.6, -1.8], radius: 0.4}
water:
  polygon: [[5.0, -5.0], [20.0, -5.0], [20.0, 15.0], [5.0, 15.0]]
  surface_z: 0.0
  depth: 3.0
  shore_slope: 0.5
