"""
Parameter schema: every tunable's name, default, range, unit and description, in one place.

The nodes declare their ROS parameters from these specs (with descriptors and ranges), the
offline tools load the same ``config/*.yaml`` files through :func:`load_params_file` and
check them against the same ranges, so ``simulate`` and a ROS run plan with identical
numbers.  Names are dotted (``apf.k_att``); in YAML they are nested mappings under
``ros__parameters``.
"""

from dataclasses import dataclass, fields
import math
from typing import Any, Dict, Iterable, Mapping, Optional, Tuple

import yaml


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: ``kind`` is 'float', 'int', 'bool', 'string' or 'strings' (a list)."""

    name: str
    default: Any
    description: str
    kind: str = 'float'
    low: Optional[float] = None
    high: Optional[float] = None
    read_only: bool = False

    def check(self, value: Any) -> Any:
        """Return ``value`` converted to this kind, or raise ValueError saying why."""
        if self.kind == 'bool':
            if not isinstance(value, bool):
                raise ValueError(f'{self.name}: expected true/false, got {value!r}')
            return value
        if self.kind == 'string':
            if not isinstance(value, str):
                raise ValueError(f'{self.name}: expected a string, got {value!r}')
            return value
        if self.kind == 'strings':
            if value is None:
                return []
            if not isinstance(value, (list, tuple)) or \
                    not all(isinstance(v, str) for v in value):
                raise ValueError(f'{self.name}: expected a list of strings, got {value!r}')
            return list(value)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f'{self.name}: expected a number, got {value!r}')
        if self.kind == 'int':
            if float(value) != int(value):
                raise ValueError(f'{self.name}: expected an integer, got {value!r}')
            value = int(value)
        else:
            value = float(value)
            if not math.isfinite(value):
                raise ValueError(f'{self.name}: expected a finite number, got {value!r}')
        if self.low is not None and value < self.low:
            raise ValueError(f'{self.name}: {value} is below the minimum {self.low}')
        if self.high is not None and value > self.high:
            raise ValueError(f'{self.name}: {value} is above the maximum {self.high}')
        return value


def float_spec(name, default, low, high, description, read_only=False) -> ParamSpec:
    """Return the spec of a float parameter with a range."""
    return ParamSpec(name, float(default), description, 'float', low, high, read_only)


def int_spec(name, default, low, high, description, read_only=False) -> ParamSpec:
    """Return the spec of an integer parameter with a range."""
    return ParamSpec(name, int(default), description, 'int', low, high, read_only)


def string_spec(name, default, description, read_only=False) -> ParamSpec:
    """Return the spec of a string parameter."""
    return ParamSpec(name, str(default), description, 'string', None, None, read_only)


def bool_spec(name, default, description, read_only=False) -> ParamSpec:
    """Return the spec of a boolean parameter."""
    return ParamSpec(name, bool(default), description, 'bool', None, None, read_only)


def strings_spec(name, default, description, read_only=False) -> ParamSpec:
    """Return the spec of a string-array parameter."""
    return ParamSpec(name, tuple(default), description, 'strings', None, None, read_only)


_f = float_spec
_i = int_spec


# ----------------------------------------------------------------------------- planner
APF_SPECS: Tuple[ParamSpec, ...] = (
    _f('apf.k_att', 15.0, 0.0, 1e4, 'Attraction gain k_att (paper Table 2), N/m.'),
    _f('apf.k_rep', 5.0, 0.0, 1e4, 'Repulsion gain k_rep (paper Table 2), N m^2.'),
    _f('apf.rho0', 1.0, 0.05, 20.0,
       'Obstacle influence distance rho0, m: no repulsion beyond this clearance.'),
    _f('apf.d0', 3.0, 0.0, 50.0,
       'Goal influence range d0, m: inside it the attraction has constant magnitude '
       'k_att*d0 and virtual goals are dropped.'),
    _f('apf.repulsion_fade_exponent', 2.0, 0.0, 8.0,
       'n in the near-goal repulsion fade (rho_g/d0)^n (Ge & Cui 2000); 0 disables it.'),
    _f('apf.counteraction_force_ratio', 0.05, 0.0, 1.0,
       'Counteraction when |F| < ratio * |F_att| (resultant force vanishes).'),
    _f('apf.progress_window_s', 60.0, 0.1, 3600.0,
       'Hybrid planner: counteraction when the distance to the current goal has not '
       'improved by progress_epsilon within this time (a robot that stopped), s.'),
    _f('apf.progress_distance', 3.0, 0.05, 100.0,
       'Hybrid planner: counteraction when the distance to the current goal has not '
       'improved by progress_epsilon over this much travel (oscillation, circling), m.'),
    _f('apf.progress_epsilon', 0.05, 0.0, 10.0,
       'Minimum improvement of the goal distance within the progress window, m.'),
    _f('apf.virtual_goal_offset', 3.0, 0.1, 100.0,
       'Half side of the square of virtual goals centred on the goal, m.'),
    _f('apf.virtual_goal_tolerance', 0.5, 0.01, 10.0,
       'A virtual goal is released once the robot is this close to it, m.'),
    _i('apf.max_virtual_goals', 12, 0, 10000,
       'Most virtual goals used before the goal is declared unreachable.'),
    _f('apf.obstacle_merge_distance', 0.15, 0.01, 5.0,
       'Obstacle points in the same or neighbouring cells of this size form one '
       'obstacle, which repels from its nearest point (density-independent repulsion), m.'),
)

DWA_SPECS: Tuple[ParamSpec, ...] = (
    _i('dwa.v_samples', 20, 1, 200, 'On land: surge speed samples across the window '
       '(with w_samples within the compute budget, see config.ROLLOUT_STEPS_PER_S).'),
    _i('dwa.w_samples', 21, 1, 200, 'On land: yaw rate samples across the window.'),
    _i('dwa.v_samples_3d', 10, 1, 100, 'Under water: surge speed samples.'),
    _i('dwa.w_samples_3d', 11, 1, 100, 'Under water: yaw rate samples.'),
    _i('dwa.vz_samples', 5, 1, 50, 'Under water: heave speed samples.'),
    _f('dwa.horizon_s', 3.0, 0.1, 30.0, 'Rollout horizon, s.'),
    _f('dwa.rollout_dt', 0.1, 0.01, 1.0, 'Rollout integration step (eq. 19), s.'),
    _f('dwa.heading_weight', 0.2, 0.0, 100.0, 'a: heading term weight (paper Table 2).'),
    _f('dwa.distance_weight', 0.1, 0.0, 100.0, 'b: clearance term weight (paper Table 2).'),
    _f('dwa.velocity_weight', 0.1, 0.0, 100.0, 'c: velocity term weight (paper Table 2).'),
    _f('dwa.clearance_cap', 1.0, 0.01, 20.0,
       'Clearances above this count as free in the distance term, m.'),
    _f('dwa.lookahead', 1.0, 0.05, 20.0,
       'Distance along the APF resultant force to the heading target, m.'),
    _f('dwa.grid_resolution_2d', 0.025, 0.005, 0.5,
       'Cell size of the local distance field on land, m.'),
    _f('dwa.grid_resolution_3d', 0.05, 0.005, 0.5,
       'Cell size of the local distance field under water, m.'),
    _f('dwa.safety_margin', 0.05, 0.0, 2.0,
       'Extra clearance, m, below which a rollout point counts as a collision; it must '
       'cover the obstacle sampling and voxel error (about voxel_size).'),
    ParamSpec('dwa.remember_obstacles', True,
              'The window also checks the obstacle cells the wavefront remembers '
              '(guide.memory_s) that the current data do not show: what went out of the '
              "sensor's field of view or behind another obstacle still counts.", 'bool'),
    ParamSpec('dwa.window_from_command', True,
              'The dynamic window also spans what the last command reaches in one period, '
              'not only what the measured velocity does: a robot whose low-level '
              'controller lags its setpoint (fins that stick at a slow turn on the ground) '
              'is not held at the slow rates it measures; false = the window around the '
              'measured velocity alone (the paper).', 'bool'),
    _f('dwa.drift_time_constant', 10.0, 0.0, 600.0,
       'Under water the current is estimated from the sway odometry reports (a fish '
       'cannot swim sideways) over about this long, and every rollout is carried along '
       'by it; 0 turns the estimate off, s.'),
    _f('dwa.drift_max_speed', 0.3, 0.0, 5.0,
       'Largest current the estimate may report, m/s (bounds what bad odometry can do).'),
)

GUIDE_SPECS: Tuple[ParamSpec, ...] = (
    ParamSpec('guide.enabled', True,
              'Hybrid planner: follow the shortest path of a local wavefront over '
              'the obstacle cost instead of the bare resultant force (docs/design.md, '
              '"Wavefront guidance"); false = the paper\'s force only.', 'bool'),
    _f('guide.radius', 4.0, 0.5, 20.0,
       'Half side of the wavefront grid centred on the robot, m (about the sensor range).'),
    _f('guide.resolution', 0.1, 0.01, 1.0, 'Cell size of the wavefront grid, m.'),
    _f('guide.cost_weight', 2.0, 0.0, 1000.0,
       'Extra cost w of cells near obstacles: 1 + w (1 - c/rho0)^2 at clearance c < rho0.'),
    _f('guide.memory_s', 60.0, 0.0, 3600.0,
       'The wavefront plans over obstacles seen within this time (0: only the current '
       'cloud); with dwa.remember_obstacles the window checks them too, s.'),
    ParamSpec('guide.clear_free_space', True,
              'Forget remembered obstacle points that a newer scan or sonar ping sees '
              'through (a beam that passes them and returns from beyond, or not at all, '
              'as costmaps clear by ray tracing), so the track of a moving obstacle does '
              'not stay a wall; what no beam passes is kept for guide.memory_s.  Raw '
              'sensor data only (clouds with a sensor_transforms or tf2 mount).', 'bool'),
    ParamSpec('guide.clear_with_no_return', False,
              "With guide.clear_free_space, a scan's beams without a return (+inf) clear "
              "too, up to the scan's range_max (costmaps' inf_is_valid).  Off by default: "
              'a lidar gets no return from water (the fish at the shore: its beams end in '
              'the surface over a rock its sonar saw), glass or a dark surface.', 'bool'),
    _f('guide.clearing_margin', 0.15, 0.0, 2.0,
       'A beam sees a remembered point through only when it ends this much farther than '
       'the point (noise, the memory cell), m.'),
    _f('guide.hysteresis', 0.25, 0.0, 0.9,
       'Cells along the previous path cost this fraction less, so that near-equal routes '
       'around an obstacle do not flip from cycle to cycle.'),
    _f('guide.replan_period', 0.5, 0.0, 10.0,
       'The wavefront is recomputed this often (0: every cycle); in between the robot '
       'follows the stored path.  A new target or straying from the path replans at '
       'once, s.'),
    _f('guide.water_slice', 0.4, 0.0, 10.0,
       'Under water the wavefront plans in the horizontal plane over the obstacle points '
       'within this height of the robot (it keeps its depth control to the field); 0 = '
       "the paper's 3-D force alone under water, m."),
    _f('guide.max_glide_slope', 0.2, 0.0, 100.0,
       'Under water the depth along the wavefront path changes at most this much per '
       'metre ahead (rise over run) until the goal is the aim: a forward sonar that sees '
       '15 deg below the horizon sees where a fish gliding at 11 deg dives to before it '
       'gets there (a steeper dive runs into what it has not seen).'),
)

TERRAIN_SPECS: Tuple[ParamSpec, ...] = (
    _f('terrain.base_height', 0.064, 0.0, 2.0,
       'Height of base_link above the ground when the robot stands on it (its half '
       'height), m: the ground plane on land lies this far below it along the body z '
       'axis, and rollouts under water stay this far above the seen bottom.'),
    _f('terrain.min_obstacle_height', 0.05, 0.0, 2.0,
       'On land, sensor returns lower than this above the ground plane under the robot '
       'are ground, not obstacles, m.'),
    _f('terrain.floor_cell', 0.25, 0.05, 2.0,
       'Under water, sonar returns are binned into columns this wide to find the bottom, '
       'm.'),
    _f('terrain.floor_max_slope', 0.7, 0.0, 10.0,
       'Steepest bottom (rise over run) taken for floor; steeper surfaces are obstacles.'),
    _f('terrain.floor_noise', 0.05, 0.0, 1.0,
       'Height noise allowed between neighbouring floor columns on top of the slope, m.'),
    _f('terrain.floor_band', 0.15, 0.0, 2.0,
       "Returns up to this high above a floor column's lowest are the floor, m."),
    _f('terrain.floor_min_area', 2.0, 0.0, 100.0,
       'Smallest gentle patch taken for the bottom, m^2 (the top or the front of an '
       'obstacle is smaller; a sonar ping sees tens of square metres of bottom).'),
    _f('terrain.floor_memory_s', 60.0, 0.0, 3600.0,
       'Floor heights are remembered this long, s.'),
)

TRACKING_SPECS: Tuple[ParamSpec, ...] = (
    ParamSpec('tracking.enabled', True,
              'Follow the small objects of the clouds over cycles, estimate their '
              'velocity, and keep every rollout clear of where each moving one will be at '
              "that rollout point's time (core/tracking.py), under water (and on land "
              'with tracking.on_land); false = a static world, as the paper.', 'bool'),
    ParamSpec('tracking.on_land', True,
              'Track and predict on land too (with tracking.enabled); false: on land the '
              'moving objects are kept clear of only where they are seen '
              '(docs/benchmarks.md, "The moving family").', 'bool'),
    _f('tracking.max_object_size', 1.5, 0.05, 20.0,
       'Objects wider than this are structure (walls, shores, forests), never tracked, m.'),
    _f('tracking.min_speed', 0.02, 0.0, 10.0,
       'A tracked object moves when its estimated speed is at least this (and twice its '
       'uncertainty), m/s.'),
    _f('tracking.max_speed', 0.5, 0.01, 20.0,
       'Fastest object the tracker follows: an object farther than this times the time '
       'since a track was seen (plus its size) is another one, m/s.'),
    _f('tracking.confirm_s', 1.0, 0.0, 60.0,
       'A track must be followed this long, its size steady, before it counts as '
       'moving, s.'),
    _f('tracking.forget_s', 1.0, 0.0, 60.0,
       'A track not seen for this long is dropped, s.'),
    _f('tracking.coast_s', 5.0, 0.0, 60.0,
       'A track that was moving when last seen, and for tracking.confirm_s by then, is '
       "kept this long unseen, its motion predicted (an object that left the sensor's "
       'view, or is hidden, is still there), s.'),
    _f('tracking.coast_near_s', 12.0, 0.0, 60.0,
       'Under water, a coasting track (tracking.coast_s) whose predicted place is within '
       'reach of the robot (the crop radius and tracking.max_speed over the horizon) is '
       "kept up to this long unseen: what left the sonar's fan beside the robot is still "
       'near; not above tracking.coast_s: off, s.'),
    _f('tracking.hold_s', 5.0, 0.0, 60.0,
       "Each rollout's end, where the robot could stop, is kept clear of where the moving "
       'objects will be for this long after the rollout: it waits out of their way, not '
       'in it, s.'),
    _f('tracking.hold_distance', 1.0, 0.0, 20.0,
       "A moving object's hold (tracking.hold_s) lasts at least as long as it needs to "
       'cover this much of its way (a slow one takes long to pass): the robot does not '
       'wait where a slow object will come through, m.'),
    _f('tracking.evade_s', 25.0, 0.0, 300.0,
       "On land, when a moving object's predicted path comes within reach of where the "
       'robot is (their sizes, dwa.safety_margin and 0.1 m) within this long, the robot '
       'heads out of its way before it comes (core/evasion.py): a robot that cannot back '
       'up and turns slowly needs that long to leave a way; 0: off, s.'),
    _f('tracking.evade_weight', 0.3, 0.0, 100.0,
       "While the robot heads out of a moving object's way, weight of the critic that "
       'scores how far each rollout gets along the way out (with eq. 23 and the predicted '
       'clearance).'),
)

#: Parameters only the offline tools use (``simulate``, ``paper``, ``bench``): the point-robot
#: APF methods and the benchmark's exact-clearance window.  A planner parameter file may set
#: them for the tools; the planner node does not declare them.
OFFLINE_SPECS: Tuple[ParamSpec, ...] = (
    _f('apf.step', 0.1, 0.001, 5.0,
       'Point-robot APF methods: step per iteration, m (paper Table 2: dt = 0.1).'),
    _i('apf.max_iterations', 200, 1, 1000000,
       'Point-robot APF methods: iteration budget (paper Table 2).'),
    _i('apf.stall_iterations', 20, 1, 100000,
       'Point-robot APF methods: a counteraction (improved) or a stall (traditional) when '
       'the goal distance has not improved by apf.progress_epsilon over this many '
       'iterations.'),
    ParamSpec('dwa.exact_clearance', False,
              'Score with exact clearances of every rollout point instead of cell-accurate '
              'ones (collision decisions are exact either way); slower (bench step).',
              'bool'),
)

PLANNER_SPECS: Tuple[ParamSpec, ...] = APF_SPECS + DWA_SPECS + GUIDE_SPECS + TERRAIN_SPECS + \
    TRACKING_SPECS + (
    _f('control_rate', 10.0, 0.5, 200.0, 'Control loop rate, Hz.', read_only=True),
    _f('robot_radius', 0.3, 0.01, 5.0, 'Robot radius for clearance, m.'),
    _f('goal_tolerance', 0.2, 0.01, 10.0, 'Goal reached within this distance, m.'),
    _f('voxel_size', 0.05, 0.005, 1.0,
       'Obstacle clouds are reduced to one point per voxel of this size, m.'),
    _f('land_height_band', 0.5, 0.0, 10.0,
       'On land, obstacle points within this height of the robot are obstacles, m.'),
    _f('unreachable_after_s', 5.0, 0.1, 600.0,
       'A goal inside an obstacle (or, on land, enclosed) for this long is reported '
       'goal_unreachable and the robot stops until a new goal, s.'),
    _f('no_progress_timeout_s', 300.0, 1.0, 86400.0,
       'No 0.1 m gain toward the goal for this long: goal_unreachable, s.'),
)

# ----------------------------------------------------------------------------- dynamics
LIMIT_FIELDS = ('max_speed', 'min_speed', 'max_yaw_rate', 'max_accel', 'max_decel',
                'max_yaw_accel', 'max_heave_speed', 'max_heave_accel')

#: Defaults per medium.  Speeds and yaw rates: paper Table 1.  Accelerations are not in the
#: paper; they follow from the fin's travelling wave (docs/paper.md, "Accelerations"): a new
#: gait takes one wave period T = lambda / v_max to build up, so a = v_max / T =
#: v_max^2 / lambda and alpha = w_max / T, with lambda = 0.20 m.  On land Coulomb friction
#: (mu = 0.85) stops the fin at twice the rate it speeds up; in water the robot glides,
#: braking = accelerating.
LIMIT_DEFAULTS = {
    'land': {'max_speed': 0.13, 'min_speed': 0.0, 'max_yaw_rate': 0.12,
             'max_accel': 0.0845, 'max_decel': 0.169, 'max_yaw_accel': 0.078,
             'max_heave_speed': 0.0, 'max_heave_accel': 0.0},
    'water': {'max_speed': 0.23, 'min_speed': 0.0, 'max_yaw_rate': 0.31,
              'max_accel': 0.2645, 'max_decel': 0.2645, 'max_yaw_accel': 0.3565,
              'max_heave_speed': 0.1, 'max_heave_accel': 0.1},
}

_LIMIT_TEXT = {
    'max_speed': ('Maximum surge speed, m/s.', 0.0, 10.0),
    'min_speed': ('Minimum surge speed (negative allows reversing), m/s.', -10.0, 10.0),
    'max_yaw_rate': ('Maximum yaw rate magnitude, rad/s.', 0.0, 10.0),
    'max_accel': ('Maximum surge acceleration, m/s^2.', 0.0, 50.0),
    'max_decel': ('Maximum surge deceleration (braking), m/s^2.', 0.0, 50.0),
    'max_yaw_accel': ('Maximum yaw acceleration, rad/s^2.', 0.0, 50.0),
    'max_heave_speed': ('Maximum heave speed magnitude (0 on land), m/s.', 0.0, 10.0),
    'max_heave_accel': ('Maximum heave acceleration, m/s^2.', 0.0, 50.0),
}


def limit_specs(prefix: str) -> Tuple[ParamSpec, ...]:
    """Specs of one limit set (``land``, ``water`` or ``active``)."""
    base = LIMIT_DEFAULTS['land' if prefix == 'active' else prefix]
    note = ' Set by the server (the blended set in force); writes are rejected.' \
        if prefix == 'active' else ''
    return tuple(_f(f'{prefix}.{k}', base[k], _LIMIT_TEXT[k][1], _LIMIT_TEXT[k][2],
                    f'{prefix}: {_LIMIT_TEXT[k][0]}{note}')
                 for k in LIMIT_FIELDS)


DYNAMICS_SPECS: Tuple[ParamSpec, ...] = limit_specs('land') + limit_specs('water') + (
    _i('transition_steps', 20, 0, 100000,
       'Control periods over which the active limits blend to the new medium '
       '(paper section 5.2 compares 0 and 20).'),
)

# ----------------------------------------------------------------------------- detector
DETECTOR_SPECS: Tuple[ParamSpec, ...] = (
    _f('atmospheric_pressure', 101325.0, 50000.0, 150000.0,
       'Pressure at the water surface, Pa: depth = (p - atmospheric_pressure) / (rho g).'),
    _f('water_density', 1000.0, 900.0, 1100.0, 'Water density, kg/m^3.'),
    _f('enter_water_depth', 0.20, 0.0, 10.0, 'Depth above which the medium is water, m.'),
    _f('exit_water_depth', 0.05, 0.0, 10.0,
       'Depth below which the medium is land again (hysteresis), m.'),
    _f('debounce_s', 0.5, 0.0, 60.0,
       'A new medium must hold this long before it is reported, s.'),
    _f('filter_tau_s', 0.2, 0.0, 60.0, 'Time constant of the depth low-pass filter, s.'),
    _i('median_window', 5, 1, 101,
       'Running median over this many readings before the low-pass: removes isolated '
       'spikes (1 = off). The first decision, and the first after a jump back of the '
       'clock, waits until this many readings have come.'),
)

# ------------------------------------------------------- node-only (ROS) parameters
#: The planner node's own parameters beside the planner's (frames, timeouts, switches).
PLANNER_NODE_SPECS: Tuple[ParamSpec, ...] = (
    string_spec('odom_frame', 'odom', 'Odometry frame: the planning frame.', read_only=True),
    string_spec('base_frame', 'base_link', 'Body frame; body-frame clouds and scans are '
                'transformed with the latest odometry pose.', read_only=True),
    strings_spec('sensor_transforms', [],
                 'Sensor mounts for data in a sensor\'s own frame: "<frame_id> x y z roll '
                 'pitch yaw" (m, rad, parent base_link).  Such data are raw: the ground '
                 '(land) and the bottom (water) are taken out of them.  With tf2 (an '
                 'apt-installed ROS) other frames are looked up as well.'),
    string_spec('dynamics_server', 'dynamics_server',
                'Name of the dynamics server node (relative names resolve in this '
                "node's namespace).", read_only=True),
    float_spec('odom_timeout', 0.25, 0.01, 60.0,
               'Odometry older than this stops the robot at the next control period (0.25 s '
               '= 2.5 periods at 10 Hz: one late message is tolerated, two are not), s.'),
    float_spec('obstacle_timeout', 1.0, 0.01, 60.0,
               'Obstacle data older than this stops the robot when expect_obstacles, s.'),
    bool_spec('expect_obstacles', True,
              'True: no fresh obstacle cloud or scan means stop (never drive blind).'),
    bool_spec('publish_markers', True, 'Publish planner/markers every cycle.'),
    bool_spec('cycle_on_odometry', True,
              'True: each odometry message runs one cycle at once (odometry-to-command '
              'latency = compute time; odometry faster than control_rate is thinned to '
              'that rate, and a late message followed by an on-time one runs both), '
              'the timer only stops the robot when odometry is stale.  False: cycles run '
              'on the control_rate timer.', read_only=True),
    bool_spec('allow_unsafe_runtime_changes', False,
              'False: the safety-critical parameters (expect_obstacles, odom_timeout, '
              'obstacle_timeout, robot_radius, dwa.safety_margin) are fixed at start-up, '
              'since any node on the graph can set parameters.  True: they may be changed '
              'at run time as well.', read_only=True),
)

#: Parameters that only ``allow_unsafe_runtime_changes`` lets change at run time.
SAFETY_CRITICAL = ('expect_obstacles', 'odom_timeout', 'obstacle_timeout', 'robot_radius',
                   'dwa.safety_margin')

#: The dynamics server's own parameter beside the limit sets.
DYNAMICS_NODE_SPECS: Tuple[ParamSpec, ...] = (
    float_spec('control_rate', 10.0, 0.5, 200.0,
               'Blend step rate, Hz: one transition step per control period.',
               read_only=True),
)

#: The set in force, written by the dynamics server only (not in a parameter file).
ACTIVE_SPECS: Tuple[ParamSpec, ...] = limit_specs('active') + (
    string_spec('active.medium', 'unknown',
                'Medium the active set belongs to or is blending to (set by the server).'),
    float_spec('active.blend_progress', 1.0, 0.0, 1.0,
               'Fraction of the current transition done, 1 when settled (set by the server).'),
)

#: The environment detector's own parameters beside the detector's.
DETECTOR_NODE_SPECS: Tuple[ParamSpec, ...] = (
    float_spec('stale_timeout', 1.0, 0.05, 60.0,
               'No pressure reading for this long raises a WARN (the medium is kept), s.'),
    float_spec('diagnostics_rate', 1.0, 0.1, 50.0, 'Diagnostics publishing rate, Hz.',
               read_only=True),
)

#: What the offline tools plan with, per parameter-file section.
SPECS_BY_SECTION = {
    'planner': PLANNER_SPECS + OFFLINE_SPECS,
    'dynamics_server': DYNAMICS_SPECS,
    'environment_detector': DETECTOR_SPECS,
}

#: Everything a parameter file may set, per section: the node's whole declared set but
#: what the node itself writes (``active.*``), and what only the offline tools read.
FILE_SPECS_BY_SECTION = {
    'planner': PLANNER_SPECS + OFFLINE_SPECS + PLANNER_NODE_SPECS,
    'dynamics_server': DYNAMICS_SPECS + DYNAMICS_NODE_SPECS,
    'environment_detector': DETECTOR_SPECS + DETECTOR_NODE_SPECS,
}

#: Each parameter file's name and opening comment.
PARAMETER_FILES = {
    'planner': ('planner.yaml', (
        'Planner parameters (ros2 run amphibious_planner planner --ros-args --params-file ...).',
        'The offline tools (simulate, paper) load this same file. Ranges are enforced.',
        'Defaults follow the paper (Table 2) where it gives a value; docs/paper.md and the '
        'descriptions explain the rest.')),
    'dynamics_server': ('dynamics.yaml', (
        'Per-medium dynamic limits for the dynamics_server (and the offline tools).',
        'Speeds and yaw rates: paper Table 1. Accelerations: docs/paper.md "Accelerations" '
        '(a = v_max^2 / lambda).',
        "active.* are the server's output (the blended set in force), not settable here.")),
    'environment_detector': ('environment_detector.yaml', (
        'Pressure-to-medium detection: hysteresis band in metres of water, debounce and '
        'filter.',)),
}


def spec_defaults(specs: Iterable[ParamSpec], prefix: str = ''):
    """
    Class decorator (below ``@dataclass``): each field's default is its parameter's.

    Every annotated field without a value of its own takes the default of the spec named
    ``prefix + field``, so the specs stay the only place a default is written.

    :raises TypeError: a field with neither a value nor a spec.
    """
    by_name = {s.name: s for s in specs}

    def apply(cls):
        for name in cls.__dict__.get('__annotations__', {}):
            if name in cls.__dict__:
                continue
            spec = by_name.get(prefix + name)
            if spec is None:
                raise TypeError(f'{cls.__name__}.{name}: no parameter {prefix + name!r}')
            setattr(cls, name, spec.default)
        return cls
    return apply


def defaults(specs: Iterable[ParamSpec]) -> Dict[str, Any]:
    """Return {name: default} for ``specs`` (string arrays as lists)."""
    return {s.name: list(s.default) if s.kind == 'strings' else s.default for s in specs}


def flatten(tree: Mapping[str, Any], prefix: str = '') -> Dict[str, Any]:
    """Turn nested mappings into dotted names, as ROS parameter files do."""
    out: Dict[str, Any] = {}
    for k, v in tree.items():
        name = f'{prefix}{k}'
        if isinstance(v, Mapping):
            out.update(flatten(v, name + '.'))
        else:
            out[name] = v
    return out


def ros_parameters(doc: Any, source: str) -> Dict[str, Any]:
    """
    Extract the flat parameters from a ROS 2 parameter file's parsed YAML.

    Accepts ``<node or /**>: {ros__parameters: {...}}`` with any number of node keys
    (later keys win) or a bare mapping of parameters.
    """
    if not isinstance(doc, Mapping):
        raise ValueError(f'{source}: expected a mapping at the top level')
    out: Dict[str, Any] = {}
    found = False
    for value in doc.values():
        if isinstance(value, Mapping) and 'ros__parameters' in value:
            params = value['ros__parameters'] or {}
            if not isinstance(params, Mapping):
                raise ValueError(f'{source}: ros__parameters must be a mapping of parameter '
                                 f'names to values, got {type(params).__name__}')
            out.update(flatten(params))
            found = True
    return out if found else flatten(doc)


def resolve(specs: Iterable[ParamSpec], values: Mapping[str, Any], source: str,
            strict: bool = True) -> Dict[str, Any]:
    """
    Return defaults overridden by ``values``, each checked against its spec.

    :raises ValueError: naming the source and the parameter, for an unknown name (when
        ``strict``) or a value of the wrong type or out of range.
    """
    specs = list(specs)
    by_name = {s.name: s for s in specs}
    out = defaults(specs)
    for name, value in values.items():
        spec = by_name.get(name)
        if spec is None:
            if strict:
                raise ValueError(f'{source}: unknown parameter {name!r}')
            continue
        try:
            out[name] = spec.check(value)
        except ValueError as e:
            raise ValueError(f'{source}: {e}') from None
    return out


def load_params_file(path: str) -> Dict[str, Any]:
    """Read a ROS 2 parameter YAML file into flat {dotted name: value}."""
    from .yaml_files import load_yaml_file
    return ros_parameters(load_yaml_file(path) or {}, path)


def build(cls, values: Mapping[str, Any], prefix: str = ''):
    """Construct the frozen dataclass ``cls`` from ``values[prefix + field]``."""
    return cls(**{f.name: values[prefix + f.name] for f in fields(cls)
                  if prefix + f.name in values})


def _yaml_scalar(spec: ParamSpec, value: Any) -> str:
    if spec.kind == 'bool':
        return 'true' if value else 'false'
    if spec.kind == 'float':
        return repr(float(value))
    if spec.kind == 'int':
        return str(int(value))
    if spec.kind == 'strings':
        return yaml.safe_dump(list(value), default_flow_style=True, width=10 ** 6).strip()
    return yaml.safe_dump(str(value), default_style="'").strip().splitlines()[0]


def _range_note(spec: ParamSpec) -> str:
    if spec.low is None:
        return ''
    return f' [{spec.low:g} .. {spec.high:g}]'


def render_parameter_file(section: str, values: Optional[Mapping[str, Any]] = None) -> str:
    """
    Write one section's ROS 2 parameter file: every parameter, its description and range.

    ``values`` (default: the specs' defaults) are checked against the specs first.
    """
    specs = FILE_SPECS_BY_SECTION[section]
    chosen = resolve(specs, values or {}, f'<{section}>')
    lines = [f'# {line}' for line in PARAMETER_FILES[section][1]]
    lines += ['# Generated from amphibious_planner/core/parameters.py: python -m '
              'amphibious_planner.core.parameters --write config', '/**:', '  ros__parameters:']
    group = None
    heads = list(dict.fromkeys(s.name.rpartition('.')[0] for s in specs))
    # one mapping per group (a YAML key given twice would hide the first one's values)
    for spec in sorted(specs, key=lambda s: heads.index(s.name.rpartition('.')[0])):
        head, _, leaf = spec.name.rpartition('.')
        if head != group:
            if head:
                lines.append(f'    {head}:')
            group = head
        indent = '      ' if head else '    '
        ro = ' (read only: set at start-up)' if spec.read_only else \
            ' (offline tools only: the planner node does not declare it)' \
            if spec in OFFLINE_SPECS else ''
        lines.append(f'{indent}# {spec.description}{_range_note(spec)}{ro}')
        value = chosen[spec.name]
        if spec.kind == 'strings' and not value:
            # ROS parameter files cannot hold an empty list (no type): left out, unset
            lines.append(f"{indent}# {leaf}: ['<entry>', ...]  (empty by default)")
            continue
        lines.append(f'{indent}{leaf}: {_yaml_scalar(spec, value)}')
    return '\n'.join(lines) + '\n'


def _main(argv=None) -> int:
    import argparse
    import os
    p = argparse.ArgumentParser(prog='python -m amphibious_planner.core.parameters',
                                description='Write config/*.yaml from the parameter specs.')
    p.add_argument('--write', metavar='DIR', required=True, help='folder of the files')
    args = p.parse_args(argv)
    for section, (name, _) in PARAMETER_FILES.items():
        with open(os.path.join(args.write, name), 'w', encoding='utf-8') as f:
            f.write(render_parameter_file(section))
    return 0


if __name__ == '__main__':
    raise SystemExit(_main())
