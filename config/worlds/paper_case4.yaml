# Paper case 4 (Figure 10, Figure 3a): local minimum. A wall across the start-goal line:
# its push is perpendicular to it and exactly opposes the attraction at its middle, and
# the attraction's sideways part pulls the robot back to that middle from either side.
name: paper_case4
start: {position: [0.0, 0.0, 0.0]}
goal:  {position: [9.0, 0.0, 0.0], tolerance: 0.1}
robot: {radius: 0.1}
obstacles:
  - type: points
    points: [[4.0, -1.0, 0.0], [4.0, -0.9, 0.0], [4.0, -0.8, 0.0], [4.0, -0.7, 0.0],
             [4.0, -0.6, 0.0], [4.0, -0.5, 0.0], [4.0, -0.4, 0.0], [4.0, -0.3, 0.0],
             [4.0, -0.2, 0.0], [4.0, -0.1, 0.0], [4.0, 0.0, 0.0], [4.0, 0.1, 0.0],
             [4.0, 0.2, 0.0], [4.0, 0.3, 0.0], [4.0, 0.4, 0.0], [4.0, 0.5, 0.0],
             [4.0, 0.6, 0.0], [4.0, 0.7, 0.0], [4.0, 0.8, 0.0], [4.0, 0.9, 0.0],
             [4.0, 1.0, 0.0]]
