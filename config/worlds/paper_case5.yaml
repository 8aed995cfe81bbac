# Paper case 5 (Figure 11, Figure 3b): local minimum in front of a symmetric pair of
# obstacles whose pushes cancel sideways and add up against the attraction.
name: paper_case5
start: {position: [0.0, 0.0, 0.0]}
goal:  {position: [9.0, 0.0, 0.0], tolerance: 0.1}
robot: {radius: 0.1}
obstacles:
  - {type: sphere, center: [4.0, 0.48, 0.0], radius: 0.3}
  - {type: sphere, center: [4.0, -0.48, 0.0], radius: 0.3}
