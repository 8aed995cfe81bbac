# Paper case 1 (Figure 7): the plain diagonal (0,0) -> (10,10). The obstacles come in
# pairs mirrored about the diagonal, so their pushes cancel on it: both fields reach the
# goal along the straight line, 14.1421 m.
name: paper_case1
start: {position: [0.0, 0.0, 0.0]}
goal:  {position: [10.0, 10.0, 0.0], tolerance: 0.1}
robot: {radius: 0.1}
obstacles:
  - {type: sphere, center: [2.5, 4.0, 0.0], radius: 0.4}
  - {type: sphere, center: [4.0, 2.5, 0.0], radius: 0.4}
  - {type: sphere, center: [5.5, 7.0, 0.0], radius: 0.4}
  - {type: sphere, center: [7.0, 5.5, 0.0], radius: 0.4}
  - {type: sphere, center: [7.5, 9.3, 0.0], radius: 0.3}
  - {type: sphere, center: [9.3, 7.5, 0.0], radius: 0.3}
