"""
The simulator, apart from the planner: worlds, plants, sensors, odometry, closed loops.

``core`` is the planner alone and never imports this package; this package drives the
planner from ``core`` exactly as the nodes do.  Two plants stand behind one interface
(:mod:`plant`): ``kinematic`` (the planner's own first-order model, for the paper
reproduction and fast tests) and ``mujoco`` (rigid-body physics, fluid forces, contacts).
"""
