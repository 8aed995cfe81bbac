# Land to water in about a minute simulated (the demo world takes two): for closed-loop
# tests about the ROS graph (names, clocks, faults, long runs), not about planning.
name: short_crossing
start: {position: [0.0, 0.0, 0.0], yaw: 0.0}
goal:  {position: [5.0, 0.5, -0.6], tolerance: 0.2}
robot: {radius: 0.3}
obstacles:
  - {type: cylinder, center: [1.6, 0.1], radius: 0.25}
water:
  polygon: [[2.5, -10.0], [30.0, -10.0], [30.0, 10.0], [2.5, 10.0]]
  depth: 3.0
  shore_slope: 0.5
