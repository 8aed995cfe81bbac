"""
Offline closed loop without ROS: world -> perception -> planner -> fish model -> world.

Four methods (``simulate --method``):

* ``traditional_apf`` / ``improved_apf``: the robot is a point moved ``apf.step`` along
  the resultant force each iteration (paper section 5.1, Table 2: 200 iterations).  The
  traditional field has no escape, so a stall (no progress over the progress window) ends
  the run: the paper's "halts and vibrates".
* ``dwa``: the plain dynamic window toward the goal under the fish dynamics.
* ``hybrid``: the paper's method (Figure 6) under the fish dynamics: pressure ->
  :class:`MediumDetector` -> :class:`LimitBlender` -> :class:`HybridPlanner` ->
  :class:`FishModel`.

Perception is the same :class:`SimulatedSensor` for every method, and the planner code is
the code the ``planner`` node runs.
"""

from dataclasses import dataclass, field, replace
import math
import time
from typing import Any, Dict, List, Mapping, Optional

import numpy as np

from .perception import SimulatedSensor
from .profiles import make_rig, PROFILES
from .world import World
from ..core.config import detector_params, medium_limits, planner_config, PlannerConfig
from ..core.dynamics import LimitBlender
from ..core.hybrid import GOAL_REACHED, HybridPlanner, UNREACHABLE
from ..core.improved_field import improved_forces, ProgressMonitor, VirtualGoalManager
from ..core.medium_detector import MediumDetector, UNKNOWN
from ..core.potentials import traditional_forces

METHODS = ('traditional_apf', 'improved_apf', 'dwa', 'hybrid')
POINT_METHODS = ('traditional_apf', 'improved_apf')


@dataclass(frozen=True)
class SimulationSettings:
    """Run settings that are not planner parameters."""

    max_time_s: Optional[float] = None    # None: derived from the straight-line distance
    sensor_range: float = 3.0
    sensor_resolution: float = 0.05
    sensor_noise_std: float = 0.0
    pressure_noise_std: float = 0.0
    seed: int = 0
    transition_steps: Optional[int] = None   # override dynamics.transition_steps
    stuck_time_s: Optional[float] = None     # end as 'stuck' after this long without progress
    profile: str = 'ideal'                   # 'ideal' or 'robot' (sim/profiles.py)


@dataclass
class SimulationResult:
    """Metrics (the ``simulate --json`` keys) and the recorded trajectory."""

    world: str
    method: str
    reached: bool
    collided: bool
    status: str
    steps: int
    sim_time_s: float
    wall_time_s: float
    mean_step_ms: float
    max_step_ms: float
    path_length_m: float
    min_clearance_m: float
    medium_switches: int
    final_goal_distance_m: float
    virtual_goals: int
    profile: str = 'ideal'
    plant: str = 'kinematic'
    contacts: int = 0
    max_penetration_m: float = 0.0
    odometry_error_m: float = 0.0
    positions: np.ndarray = field(repr=False, default=None)
    commands: np.ndarray = field(repr=False, default=None)
    media: List[str] = field(repr=False, default_factory=list)
    true_media: List[str] = field(repr=False, default_factory=list)
    statuses: List[str] = field(repr=False, default_factory=list)
    limits: List[Any] = field(repr=False, default_factory=list)
    obstacle_distances: np.ndarray = field(repr=False, default=None)
    virtual_goal_points: List[np.ndarray] = field(repr=False, default_factory=list)

    def summary(self) -> Dict[str, Any]:
        """Return the JSON object of ``simulate --json`` (the README's keys first)."""
        def num(x, nd=4):
            return None if x is None or not math.isfinite(x) else round(float(x), nd)
        return {
            'reached': bool(self.reached),
            'collided': bool(self.collided),
            'min_clearance_m': num(self.min_clearance_m),
            'path_length_m': num(self.path_length_m),
            'steps': int(self.steps),
            'sim_time_s': num(self.sim_time_s, 3),
            'wall_time_s': num(self.wall_time_s, 3),
            'mean_step_ms': num(self.mean_step_ms, 3),
            'medium_switches': int(self.medium_switches),
            'status': self.status,
            'world': self.world,
            'method': self.method,
            'max_step_ms': num(self.max_step_ms, 3),
            'final_goal_distance_m': num(self.final_goal_distance_m),
            'virtual_goals': int(self.virtual_goals),
            'profile': self.profile,
            'plant': self.plant,
            'contacts': int(self.contacts),
            'max_penetration_m': num(self.max_penetration_m, 5),
            'odometry_error_m': num(self.odometry_error_m),
        }


def default_max_time(world: World, slowest_speed: float = 0.13) -> float:
    """Return a generous time budget: 4x the straight line at the slowest speed + 60 s."""
    return 4.0 * float(np.linalg.norm(world.goal - world.start)) / slowest_speed + 60.0


def simulate(world: World, method: str, planner_values: Mapping[str, Any],
             dynamics_values: Mapping[str, Any], detector_values: Mapping[str, Any],
             settings: SimulationSettings = SimulationSettings()) -> SimulationResult:
    """
    Run one closed loop.

    :param planner_values: resolved planner parameters (see ``config/planner.yaml``).
    :param dynamics_values: resolved dynamics parameters (``config/dynamics.yaml``).
    :param detector_values: resolved detector parameters
        (``config/environment_detector.yaml``).
    """
    if method not in METHODS:
        raise ValueError(f'unknown method {method!r} (choose from {", ".join(METHODS)})')
    if settings.profile not in PROFILES:
        raise ValueError(f'unknown profile {settings.profile!r} '
                         f'(choose from {", ".join(PROFILES)})')
    cfg = planner_config(planner_values)
    # The world says how big this robot is and how close counts as arrived.  With a
    # drifting odometry the planner is asked for half the world's tolerance; the other half
    # is left to the odometry error (success is judged on the true position).
    tolerance = world.goal_tolerance * (0.5 if settings.profile == 'robot' else 1.0)
    cfg = replace(cfg, robot_radius=world.robot_radius, goal_tolerance=tolerance)
    if method in POINT_METHODS:
        if settings.profile != 'ideal':
            raise ValueError(f'{method} moves a point robot: it runs in the ideal profile '
                             'only')
        sensor = SimulatedSensor(world, settings.sensor_range, settings.sensor_resolution,
                                 settings.sensor_noise_std, settings.seed)
        return _point_apf(world, method, cfg, sensor)
    steps = dynamics_values['transition_steps'] if settings.transition_steps is None \
        else settings.transition_steps
    limits = medium_limits(dynamics_values)
    rig = make_rig(settings.profile, world, limits, settings.sensor_range,
                   settings.sensor_resolution, settings.sensor_noise_std, settings.seed)
    return _fish_loop(world, method, cfg, limits, int(steps),
                      detector_params(detector_values), rig, settings)


def _point_apf(world: World, method: str, cfg: PlannerConfig,
               sensor: SimulatedSensor) -> SimulationResult:
    """Point robot along the resultant force (section 5.1)."""
    p = cfg.apf
    r = cfg.robot_radius
    planar = world.is_planar
    goal = world.goal.astype(float)
    q = world.start.astype(float).copy()
    dt = cfg.control_period
    # Iterations are the point methods' clock: one iteration = one control period.
    window_s = p.stall_iterations * dt
    vgm = VirtualGoalManager(p, window_s=window_s, use_distance=False)
    vgm.set_goal(goal)
    monitor = ProgressMonitor(window_s, p.progress_epsilon)
    path = [q.copy()]
    length = 0.0
    status = 'iteration_limit'
    reached = collided = False
    step_times = []
    crop = p.rho0 + r + 2.0 * cfg.voxel_size
    t_start = time.perf_counter()
    iterations = 0
    for i in range(p.max_iterations):
        iterations = i + 1
        t0 = time.perf_counter()
        to_goal = float(np.linalg.norm(goal - q))
        if to_goal <= p.step:
            length += to_goal
            q = goal.copy()
            path.append(q.copy())
            reached, status = True, 'reached'
            step_times.append(time.perf_counter() - t0)
            break
        # On land the point moves in the horizontal plane, as the hybrid planner does.
        on_land = planar or world.medium_at(q[None])[0] == 'land'
        goal_p = np.array([goal[0], goal[1], q[2]]) if planar else goal
        obstacles = cfg.obstacle_set(sensor.sense(q, i * dt), q, crop, on_land)
        nearest = obstacles.nearest_per_obstacle(q, p.rho0 + r)
        if method == 'traditional_apf':
            forces = traditional_forces(q, goal_p, nearest, p.k_att, p.k_rep, p.rho0, r)
            if monitor.stalled(to_goal, i * dt):
                status = 'stalled'
                step_times.append(time.perf_counter() - t0)
                break
        else:
            forces = improved_forces(q, vgm.target, goal, nearest, p, r)
            decision = vgm.decide(q, i * dt, forces, lambda c: obstacles.distance(c) - r)
            if decision.exhausted:
                status = UNREACHABLE
                step_times.append(time.perf_counter() - t0)
                break
            if decision.counteracted and decision.virtual:
                forces = improved_forces(q, decision.target, goal, nearest, p, r)
        f = forces.total
        if planar:
            f = np.array([f[0], f[1], 0.0])
        n = float(np.linalg.norm(f))
        if n < 1e-12:
            status = 'zero_force'
            step_times.append(time.perf_counter() - t0)
            break
        q_new = q + p.step * f / n
        if not planar:
            q_new = world.feasible_z(q_new)[0]
        length += float(np.linalg.norm(q_new - q))
        q = q_new
        path.append(q.copy())
        step_times.append(time.perf_counter() - t0)
        if world.clearance(q[None], (i + 1) * dt)[0] < 0.0:
            collided, status = True, 'collided'
            break
    wall = time.perf_counter() - t_start
    positions = np.array(path)
    times = dt * np.arange(len(positions))
    true_media = list(world.medium_at(positions))
    switches = sum(1 for a, b in zip(true_media, true_media[1:]) if a != b)
    clear = world.clearance(positions, times)
    return SimulationResult(
        world=world.name, method=method, reached=reached, collided=collided, status=status,
        steps=iterations, sim_time_s=iterations * dt, wall_time_s=wall,
        mean_step_ms=1e3 * float(np.mean(step_times)) if step_times else 0.0,
        max_step_ms=1e3 * float(np.max(step_times)) if step_times else 0.0,
        path_length_m=length, min_clearance_m=float(clear.min()) if len(clear) else math.inf,
        medium_switches=switches,
        final_goal_distance_m=float(np.linalg.norm(goal - q)),
        virtual_goals=vgm.escapes if method == 'improved_apf' else 0,
        positions=positions, commands=np.zeros((len(positions), 3)),
        media=true_media, true_media=true_media, statuses=[status] * len(positions),
        obstacle_distances=world.obstacle_distances(positions, times),
        virtual_goal_points=list(vgm.used))


def _fish_loop(world: World, method: str, cfg: PlannerConfig, limits, transition_steps,
               det_params, rig, settings: SimulationSettings) -> SimulationResult:
    """Run the robot fish under the dynamic window (``dwa``) or the hybrid planner."""
    dt = cfg.control_period
    detector = MediumDetector(det_params)
    blender: Optional[LimitBlender] = None
    planner = HybridPlanner(cfg, use_apf=(method == 'hybrid'))
    planner.set_goal(world.goal)
    rng = np.random.default_rng(settings.seed + 1)
    max_time = settings.max_time_s or default_max_time(world)
    max_steps = int(math.ceil(max_time / dt))
    truth = rig.truth()
    planar_goal = str(world.medium_at(world.goal[None])[0]) == 'land'

    positions = [truth.position.copy()]
    commands, media, true_media, statuses, limit_log = [], [], [], [], []
    vg_points: List[np.ndarray] = []
    step_times = []
    reached = collided = False
    status = 'timeout'
    length = 0.0
    t_start = time.perf_counter()
    best_goal = math.inf
    best_t = 0.0
    for k in range(max_steps):
        t = k * dt
        pressure = float(world.pressure_at(truth.position[None])[0])
        if settings.pressure_noise_std > 0.0:
            pressure += float(rng.normal(0.0, settings.pressure_noise_std))
        medium = detector.update(pressure, t)
        if medium != UNKNOWN:
            if blender is None:
                blender = LimitBlender(limits, transition_steps, initial_medium=medium)
            else:
                blender.set_medium(medium)
            active = blender.step()
        else:
            active = limits['land']
        cloud = rig.observe(planner, medium, t)
        t0 = time.perf_counter()
        res = planner.plan(rig.state(), cloud, medium, active, t)
        step_times.append(time.perf_counter() - t0)
        commands.append(res.command.copy())
        media.append(medium)
        true_media.append(truth.medium)
        statuses.append(res.status)
        limit_log.append(active)
        if res.virtual_goal is not None and (not vg_points or
                                             not np.allclose(vg_points[-1], res.virtual_goal)):
            vg_points.append(res.virtual_goal.copy())
        if res.status == GOAL_REACHED:
            reached = float(true_goal_distance(world, truth.position, planar_goal)) <= \
                world.goal_tolerance
            status = 'reached' if reached else 'reached_by_odometry_only'
            break
        if res.status == UNREACHABLE:
            status = UNREACHABLE
            break
        new = rig.advance(res.command, dt)
        length += float(np.linalg.norm(new.position - truth.position))
        truth = new
        positions.append(truth.position.copy())
        if truth.contacts:
            collided, status = True, 'collided'
            break
        d_goal = float(np.linalg.norm(world.goal - truth.position))
        if d_goal < best_goal - 0.05:
            best_goal, best_t = d_goal, t
        elif settings.stuck_time_s is not None and t - best_t > settings.stuck_time_s:
            status = 'stuck'
            break
    wall = time.perf_counter() - t_start
    pos = np.array(positions)
    times = dt * np.arange(len(pos))        # each position's moment (moving obstacles)
    clear = world.clearance(pos, times)
    return SimulationResult(
        world=world.name, method=method, reached=reached, collided=collided, status=status,
        steps=len(commands), sim_time_s=len(commands) * dt, wall_time_s=wall,
        mean_step_ms=1e3 * float(np.mean(step_times)) if step_times else 0.0,
        max_step_ms=1e3 * float(np.max(step_times)) if step_times else 0.0,
        path_length_m=length, min_clearance_m=float(clear.min()),
        medium_switches=detector.switches,
        final_goal_distance_m=float(np.linalg.norm(world.goal - truth.position)),
        virtual_goals=planner.vgm.escapes if method == 'hybrid' else 0,
        profile=rig.profile, plant=rig.plant.name, contacts=truth.contacts,
        max_penetration_m=truth.max_penetration_m,
        odometry_error_m=rig.odometry_error(),
        positions=pos, commands=np.array(commands).reshape(-1, 3), media=media,
        true_media=true_media, statuses=statuses, limits=limit_log,
        obstacle_distances=world.obstacle_distances(pos, times),
        virtual_goal_points=vg_points)


def true_goal_distance(world: World, positions: np.ndarray, planar: bool) -> np.ndarray:
    """Distance of true positions, (3,) or (N, 3), to the goal: horizontal on land."""
    d = world.goal - np.asarray(positions, float)
    return np.hypot(d[..., 0], d[..., 1]) if planar else np.linalg.norm(d, axis=-1)
