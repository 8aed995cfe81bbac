# Paper Figures 14-15 (group 2): the same kind of world with a local-minimum trap: three
# obstacles form a cup across the straight line just after the shore.
name: paper_3d_group2
start: {position: [0.0, 0.0, 0.0], yaw: 0.6}
goal:  {position: [11.0, 8.0, -1.5], tolerance: 0.25}
robot: {radius: 0.3}
obstacles:
  - {type: cylinder, center: [1.5, 2.2], radius: 0.3}
  - {type: sphere,   center: [2.6, 0.6, 0.0], radius: 0.4}
  - {type: cylinder, center: [3.6, 3.6], radius: 0.3}
  - {type: sphere,   center: [6.3, 4.6, -0.4], radius: 0.55}
  - {type: sphere,   center: [5.6, 5.6, -0.3], radius: 0.55}
  - {type: sphere,   center: [7.0, 3.6, -0.5], radius: 0.55}
  - {type: sphere,   center: [8.6, 7.6, -1.2], radius: 0.45}
  - {type: sphere,   center: [9.4, 5.6, -1.4], radius: 0.4}
  - {type: sphere,   center: [10.0, 9.2, -1.0], radius: 0.35}
  - {type: sphere,   center: [12.0, 7.0, -1.8], radius: 0.4}
water:
  polygon: [[5.0, -5.0], [20.0, -5.0], [20.0, 15.0], [5.0, 15.0]]
  surface_z: 0.0
  depth: 3.0
  shore_slope: 0.5
