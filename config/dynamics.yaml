# Per-medium dynamic limits for the dynamics_server (and the offline tools).
# Speeds and yaw rates: paper Table 1. Accelerations: docs/paper.md "Accelerations" (a = v_max^2 / lambda).
# active.* are the server's output (the blended set in force), not settable here.
# Generated from amphibious_planner/core/parameters.py: python -m amphibious_planner.core.parameters --write config
/**:
  ros__parameters:
    land:
      # land: Maximum surge speed, m/s. [0 .. 10]
      max_speed: 0.13
      # land: Minimum surge speed (negative allows reversing), m/s. [-10 .. 10]
      min_speed: 0.0
      # land: Maximum yaw rate magnitude, rad/s. [0 .. 10]
      max_yaw_rate: 0.12
      # land: Maximum surge acceleration, m/s^2. [0 .. 50]
      max_accel: 0.0845
      # land: Maximum surge deceleration (braking), m/s^2. [0 .. 50]
      max_decel: 0.169
      # land: Maximum yaw acceleration, rad/s^2. [0 .. 50]
      max_yaw_accel: 0.078
      # land: Maximum heave speed magnitude (0 on land), m/s. [0 .. 10]
      max_heave_speed: 0.0
      # land: Maximum heave acceleration, m/s^2. [0 .. 50]
      max_heave_accel: 0.0
    water:
      # water: Maximum surge speed, m/s. [0 .. 10]
      max_speed: 0.23
      # water: Minimum surge speed (negative allows reversing), m/s. [-10 .. 10]
      min_speed: 0.0
      # water: Maximum yaw rate magnitude, rad/s. [0 .. 10]
      max_yaw_rate: 0.31
      # water: Maximum surge acceleration, m/s^2. [0 .. 50]
      max_accel: 0.2645
      # water: Maximum surge deceleration (braking), m/s^2. [0 .. 50]
      max_decel: 0.2645
      # water: Maximum yaw acceleration, rad/s^2. [0 .. 50]
      max_yaw_accel: 0.3565
      # water: Maximum heave speed magnitude (0 on land), m/s. [0 .. 10]
      max_heave_speed: 0.1
      # water: Maximum heave acceleration, m/s^2. [0 .. 50]
      max_heave_accel: 0.1
    # Control periods over which the active limits blend to the new medium (paper section 5.2 compares 0 and 20). [0 .. 100000]
    transition_steps: 20
    # Blend step rate, Hz: one transition step per control period. [0.5 .. 200] (read only: set at start-up)
    control_rate: 10.0
