# Paper case 2 (Figure 8): goal beside an obstacle ("goal unreachable"). The obstacle sits
# just past the goal: near the goal the traditional attraction (proportional to the
# distance) is weaker than the obstacle's push, so the traditional field stops short.
name: paper_case2
start: {position: [0.0, 0.0, 0.0]}
goal:  {position: [8.0, 6.0, 0.0], tolerance: 0.1}
robot: {radius: 0.1}
obstacles:
  - {type: sphere, center: [8.44, 6.33, 0.0], radius: 0.15}
  - {type: sphere, center: [3.0, 3.2, 0.0], radius: 0.4}
  - {type: sphere, center: [5.5, 3.2, 0.0], radius: 0.4}
