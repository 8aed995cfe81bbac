# Default amphibious demo: start on land, goal under water, obstacles on both sides of
# the shore (x = 6). The bottom falls from the shoreline at slope 0.5 down to 3 m.
name: amphibious_demo
start: {position: [0.0, 0.0, 0.0], yaw: 0.0}
goal:  {position: [12.0, 4.0, -1.5], tolerance: 0.2}
robot: {radius: 0.3}
obstacles:
  - {type: cylinder, center: [2.2, 0.2], radius: 0.3}
  - {type: sphere,   center: [3.6, 1.6, 0.0], radius: 0.45}
  - {type: cylinder, center: [4.6, -0.3], radius: 0.25}
  - {type: sphere,   center: [5.3, 2.6, 0.0], radius: 0.35}
  - {type: sphere,   center: [8.0, 2.4, -0.6], radius: 0.5}
  - {type: sphere,   center: [9.6, 3.0, -1.2], radius: 0.45}
  - {type: points,   points: [[10.6, 4.9, -1.4], [10.6, 5.0, -1.4], [10.6, 5.1, -1.4],
                              [10.6, 5.2, -1.4], [10.6, 5.3, -1.4]]}
  - {type: sphere,   center: [11.0, 2.6, -1.8], radius: 0.4}
water:
  polygon: [[6.0, -10.0], [30.0, -10.0], [30.0, 10.0], [6.0, 10.0]]
  surface_z: 0.0
  depth: 3.0
  shore_slope: 0.5
