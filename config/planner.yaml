# Planner parameters (ros2 run amphibious_planner planner --ros-args --params-file ...).
# The offline tools (simulate, paper) load this same file. Ranges are enforced.
# Defaults follow the paper (Table 2) where it gives a value; docs/paper.md and the descriptions explain the rest.
# Generated from amphibious_planner/core/parameters.py: python -m amphibious_planner.core.parameters --write config
/**:
  ros__parameters:
    apf:
      # Attraction gain k_att (paper Table 2), N/m. [0 .. 10000]
      k_att: 15.0
      # Repulsion gain k_rep (paper Table 2), N m^2. [0 .. 10000]
      k_rep: 5.0
      # Obstacle influence distance rho0, m: no repulsion beyond this clearance. [0.05 .. 20]
      rho0: 1.0
      # Goal influence range d0, m: inside it the attraction has constant magnitude k_att*d0 and virtual goals are dropped. [0 .. 50]
      d0: 3.0
      # n in the near-goal repulsion fade (rho_g/d0)^n (Ge & Cui 2000); 0 disables it. [0 .. 8]
      repulsion_fade_exponent: 2.0
      # Counteraction when |F| < ratio * |F_att| (resultant force vanishes). [0 .. 1]
      counteraction_force_ratio: 0.05
      # Hybrid planner: counteraction when the distance to the current goal has not improved by progress_epsilon within this time (a robot that stopped), s. [0.1 .. 3600]
      progress_window_s: 60.0
      # Hybrid planner: counteraction when the distance to the current goal has not improved by progress_epsilon over this much travel (oscillation, circling), m. [0.05 .. 100]
      progress_distance: 3.0
      # Minimum improvement of the goal distance within the progress window, m. [0 .. 10]
      progress_epsilon: 0.05
      # Half side of the square of virtual goals centred on the goal, m. [0.1 .. 100]
      virtual_goal_offset: 3.0
      # A virtual goal is released once the robot is this close to it, m. [0.01 .. 10]
      virtual_goal_tolerance: 0.5
      # Most virtual goals used before the goal is declared unreachable. [0 .. 10000]
      max_virtual_goals: 12
      # Obstacle points in the same or neighbouring cells of this size form one obstacle, which repels from its nearest point (density-independent repulsion), m. [0.01 .. 5]
      obstacle_merge_distance: 0.15
      # Point-robot APF methods: step per iteration, m (paper Table 2: dt = 0.1). [0.001 .. 5] (offline tools only: the planner node does not declare it)
      step: 0.1
      # Point-robot APF methods: iteration budget (paper Table 2). [1 .. 1e+06] (offline tools only: the planner node does not declare it)
      max_iterations: 200
      # Point-robot APF methods: a counteraction (improved) or a stall (traditional) when the goal distance has not improved by apf.progress_epsilon over this many iterations. [1 .. 100000] (offline tools only: the planner node does not declare it)
      stall_iterations: 20
    dwa:
      # On land: surge speed samples across the window (with w_samples within the compute budget, see config.ROLLOUT_STEPS_PER_S). [1 .. 200]
      v_samples: 20
      # On land: yaw rate samples across the window. [1 .. 200]
      w_samples: 21
      # Under water: surge speed samples. [1 .. 100]
      v_samples_3d: 10
      # Under water: yaw rate samples. [1 .. 100]
      w_samples_3d: 11
      # Under water: heave speed samples. [1 .. 50]
      vz_samples: 5
      # Rollout horizon, s. [0.1 .. 30]
      horizon_s: 3.0
      # Rollout integration step (eq. 19), s. [0.01 .. 1]
      rollout_dt: 0.1
      # a: heading term weight (paper Table 2). [0 .. 100]
      heading_weight: 0.2
      # b: clearance term weight (paper Table 2). [0 .. 100]
      distance_weight: 0.1
      # c: velocity term weight (paper Table 2). [0 .. 100]
      velocity_weight: 0.1
      # Clearances above this count as free in the distance term, m. [0.01 .. 20]
      clearance_cap: 1.0
      # Distance along the APF resultant force to the heading target, m. [0.05 .. 20]
      lookahead: 1.0
      # Cell size of the local distance field on land, m. [0.005 .. 0.5]
      grid_resolution_2d: 0.025
      # Cell size of the local distance field under water, m. [0.005 .. 0.5]
      grid_resolution_3d: 0.05
      # Extra clearance, m, below which a rollout point counts as a collision; it must cover the obstacle sampling and voxel error (about voxel_size). [0 .. 2]
      safety_margin: 0.05
      # The window also checks the obstacle cells the wavefront remembers (guide.memory_s) that the current data do not show: what went out of the sensor's field of view or behind another obstacle still counts.
      remember_obstacles: true
      # The dynamic window also spans what the last command reaches in one period, not only what the measured velocity does: a robot whose low-level controller lags its setpoint (fins that stick at a slow turn on the ground) is not held at the slow rates it measures; false = the window around the measured velocity alone (the paper).
      window_from_command: true
      # Under water the current is estimated from the sway odometry reports (a fish cannot swim sideways) over about this long, and every rollout is carried along by it; 0 turns the estimate off, s. [0 .. 600]
      drift_time_constant: 10.0
      # Largest current the estimate may report, m/s (bounds what bad odometry can do). [0 .. 5]
      drift_max_speed: 0.3
      # Score with exact clearances of every rollout point instead of cell-accurate ones (collision decisions are exact either way); slower (bench step). (offline tools only: the planner node does not declare it)
      exact_clearance: false
    guide:
      # Hybrid planner: follow the shortest path of a local wavefront over the obstacle cost instead of the bare resultant force (docs/design.md, "Wavefront guidance"); false = the paper's force only.
      enabled: true
      # Half side of the wavefront grid centred on the robot, m (about the sensor range). [0.5 .. 20]
      radius: 4.0
      # Cell size of the wavefront grid, m. [0.01 .. 1]
      resolution: 0.1
      # Extra cost w of cells near obstacles: 1 + w (1 - c/rho0)^2 at clearance c < rho0. [0 .. 1000]
      cost_weight: 2.0
      # The wavefront plans over obstacles seen within this time (0: only the current cloud); with dwa.remember_obstacles the window checks them too, s. [0 .. 3600]
      memory_s: 60.0
      # Forget remembered obstacle points that a newer scan or sonar ping sees through (a beam that passes them and returns from beyond, or not at all, as costmaps clear by ray tracing), so the track of a moving obstacle does not stay a wall; what no beam passes is kept for guide.memory_s.  Raw sensor data only (clouds with a sensor_transforms or tf2 mount).
      clear_free_space: true
      # With guide.clear_free_space, a scan's beams without a return (+inf) clear too, up to the scan's range_max (costmaps' inf_is_valid).  Off by default: a lidar gets no return from water (the fish at the shore: its beams end in the surface over a rock its sonar saw), glass or a dark surface.
      clear_with_no_return: false
      # A beam sees a remembered point through only when it ends this much farther than the point (noise, the memory cell), m. [0 .. 2]
      clearing_margin: 0.15
      # Cells along the previous path cost this fraction less, so that near-equal routes around an obstacle do not flip from cycle to cycle. [0 .. 0.9]
      hysteresis: 0.25
      # The wavefront is recomputed this often (0: every cycle); in between the robot follows the stored path.  A new target or straying from the path replans at once, s. [0 .. 10]
      replan_period: 0.5
      # Under water the wavefront plans in the horizontal plane over the obstacle points within this height of the robot (it keeps its depth control to the field); 0 = the paper's 3-D force alone under water, m. [0 .. 10]
      water_slice: 0.4
      # Under water the depth along the wavefront path changes at most this much per metre ahead (rise over run) until the goal is the aim: a forward sonar that sees 15 deg below the horizon sees where a fish gliding at 11 deg dives to before it gets there (a steeper dive runs into what it has not seen). [0 .. 100]
      max_glide_slope: 0.2
    terrain:
      # Height of base_link above the ground when the robot stands on it (its half height), m: the ground plane on land lies this far below it along the body z axis, and rollouts under water stay this far above the seen bottom. [0 .. 2]
      base_height: 0.064
      # On land, sensor returns lower than this above the ground plane under the robot are ground, not obstacles, m. [0 .. 2]
      min_obstacle_height: 0.05
      # Under water, sonar returns are binned into columns this wide to find the bottom, m. [0.05 .. 2]
      floor_cell: 0.25
      # Steepest bottom (rise over run) taken for floor; steeper surfaces are obstacles. [0 .. 10]
      floor_max_slope: 0.7
      # Height noise allowed between neighbouring floor columns on top of the slope, m. [0 .. 1]
      floor_noise: 0.05
      # Returns up to this high above a floor column's lowest are the floor, m. [0 .. 2]
      floor_band: 0.15
      # Smallest gentle patch taken for the bottom, m^2 (the top or the front of an obstacle is smaller; a sonar ping sees tens of square metres of bottom). [0 .. 100]
      floor_min_area: 2.0
      # Floor heights are remembered this long, s. [0 .. 3600]
      floor_memory_s: 60.0
    tracking:
      # Follow the small objects of the clouds over cycles, estimate their velocity, and keep every rollout clear of where each moving one will be at that rollout point's time (core/tracking.py), under water (and on land with tracking.on_land); false = a static world, as the paper.
      enabled: true
      # Track and predict on land too (with tracking.enabled); false: on land the moving objects are kept clear of only where they are seen (docs/benchmarks.md, "The moving family").
      on_land: true
      # Objects wider than this are structure (walls, shores, forests), never tracked, m. [0.05 .. 20]
      max_object_size: 1.5
      # A tracked object moves when its estimated speed is at least this (and twice its uncertainty), m/s. [0 .. 10]
      min_speed: 0.02
      # Fastest object the tracker follows: an object farther than this times the time since a track was seen (plus its size) is another one, m/s. [0.01 .. 20]
      max_speed: 0.5
      # A track must be followed this long, its size steady, before it counts as moving, s. [0 .. 60]
      confirm_s: 1.0
      # A track not seen for this long is dropped, s. [0 .. 60]
      forget_s: 1.0
      # A track that was moving when last seen, and for tracking.confirm_s by then, is kept this long unseen, its motion predicted (an object that left the sensor's view, or is hidden, is still there), s. [0 .. 60]
      coast_s: 5.0
      # Under water, a coasting track (tracking.coast_s) whose predicted place is within reach of the robot (the crop radius and tracking.max_speed over the horizon) is kept up to this long unseen: what left the sonar's fan beside the robot is still near; not above tracking.coast_s: off, s. [0 .. 60]
      coast_near_s: 12.0
      # Each rollout's end, where the robot could stop, is kept clear of where the moving objects will be for this long after the rollout: it waits out of their way, not in it, s. [0 .. 60]
      hold_s: 5.0
      # A moving object's hold (tracking.hold_s) lasts at least as long as it needs to cover this much of its way (a slow one takes long to pass): the robot does not wait where a slow object will come through, m. [0 .. 20]
      hold_distance: 1.0
      # On land, when a moving object's predicted path comes within reach of where the robot is (their sizes, dwa.safety_margin and 0.1 m) within this long, the robot heads out of its way before it comes (core/evasion.py): a robot that cannot back up and turns slowly needs that long to leave a way; 0: off, s. [0 .. 300]
      evade_s: 25.0
      # While the robot heads out of a moving object's way, weight of the critic that scores how far each rollout gets along the way out (with eq. 23 and the predicted clearance). [0 .. 100]
      evade_weight: 0.3
    # Control loop rate, Hz. [0.5 .. 200] (read only: set at start-up)
    control_rate: 10.0
    # Robot radius for clearance, m. [0.01 .. 5]
    robot_radius: 0.3
    # Goal reached within this distance, m. [0.01 .. 10]
    goal_tolerance: 0.2
    # Obstacle clouds are reduced to one point per voxel of this size, m. [0.005 .. 1]
    voxel_size: 0.05
    # On land, obstacle points within this height of the robot are obstacles, m. [0 .. 10]
    land_height_band: 0.5
    # A goal inside an obstacle (or, on land, enclosed) for this long is reported goal_unreachable and the robot stops until a new goal, s. [0.1 .. 600]
    unreachable_after_s: 5.0
    # No 0.1 m gain toward the goal for this long: goal_unreachable, s. [1 .. 86400]
    no_progress_timeout_s: 300.0
    # Odometry frame: the planning frame. (read only: set at start-up)
    odom_frame: 'odom'
    # Body frame; body-frame clouds and scans are transformed with the latest odometry pose. (read only: set at start-up)
    base_frame: 'base_link'
    # Sensor mounts for data in a sensor's own frame: "<frame_id> x y z roll pitch yaw" (m, rad, parent base_link).  Such data are raw: the ground (land) and the bottom (water) are taken out of them.  With tf2 (an apt-installed ROS) other frames are looked up as well.
    # sensor_transforms: ['<entry>', ...]  (empty by default)
    # Name of the dynamics server node (relative names resolve in this node's namespace). (read only: set at start-up)
    dynamics_server: 'dynamics_server'
    # Odometry older than this stops the robot at the next control period (0.25 s = 2.5 periods at 10 Hz: one late message is tolerated, two are not), s. [0.01 .. 60]
    odom_timeout: 0.25
    # Obstacle data older than this stops the robot when expect_obstacles, s. [0.01 .. 60]
    obstacle_timeout: 1.0
    # True: no fresh obstacle cloud or scan means stop (never drive blind).
    expect_obstacles: true
    # Publish planner/markers every cycle.
    publish_markers: true
    # True: each odometry message runs one cycle at once (odometry-to-command latency = compute time; odometry faster than control_rate is thinned to that rate, and a late message followed by an on-time one runs both), the timer only stops the robot when odometry is stale.  False: cycles run on the control_rate timer. (read only: set at start-up)
    cycle_on_odometry: true
    # False: the safety-critical parameters (expect_obstacles, odom_timeout, obstacle_timeout, robot_radius, dwa.safety_margin) are fixed at start-up, since any node on the graph can set parameters.  True: they may be changed at run time as well. (read only: set at start-up)
    allow_unsafe_runtime_changes: false
