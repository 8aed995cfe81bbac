# Paper case 3 (Figure 9): goal between two obstacles ("goal unreachable").
name: paper_case3
start: {position: [0.0, 0.0, 0.0]}
goal:  {position: [6.0, 7.0, 0.0], tolerance: 0.1}
robot: {radius: 0.1}
obstacles:
  - {type: sphere, center: [6.55, 6.55, 0.0], radius: 0.2}
  - {type: sphere, center: [5.45, 7.45, 0.0], radius: 0.2}
  - {type: sphere, center: [2.0, 3.5, 0.0], radius: 0.4}
  - {type: sphere, center: [4.2, 4.0, 0.0], radius: 0.3}
