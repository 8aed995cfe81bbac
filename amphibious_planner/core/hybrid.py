"""
The hybrid planner (paper Figure 6): improved APF for direction, dynamic window for motion.

One :meth:`HybridPlanner.plan` call is one control cycle, the same in ``simulate`` and in
the ``planner`` node:

1. stop while there is no goal or the medium is unknown (Figure 6: "before the
   environment is confirmed, the robot is in a static state"), and once the goal is
   reached or given up (:mod:`goal_monitor`);
2. on land, plan in the horizontal plane through the robot: obstacle points within
   ``land_height_band`` of it are flattened onto that plane and the goal's height is
   ignored; under water, plan in 3-D;
3. this cycle's :class:`ObstacleSet` around the robot (:mod:`obstacle_views`: built ahead
   of the cycle when the cloud arrived, or now);
4. improved APF: resultant force toward the current target (real or virtual goal); a
   counteraction adds a virtual goal (eq. 18), inside d0 virtual goals are removed;
5. heading target: the carrot on the wavefront path toward that target
   (:mod:`guide_follower`), or ``lookahead`` metres along the resultant force without a
   path (``dwa`` method: the goal itself);
6. dynamic window under the *active* limits picks the command; it is clamped once more
   to the limits and checked finite before it leaves.

The periodic wavefront replan is put off until :meth:`HybridPlanner.finish_cycle`, which
the node calls once the command is out (odometry -> ``cmd_vel`` latency then never contains
a wavefront); a caller that does not call it gets the replan at the start of the next
:meth:`~HybridPlanner.plan`.  Either way the path is built from the same cloud, pose and
time, so the decisions do not depend on who calls it.
"""

from dataclasses import dataclass, replace
import math
from typing import Optional, Tuple

import numpy as np

from .config import PlannerConfig
from .critics import PredictedClearanceCritic
from .drift import DriftEstimator
from .dynamic_window import plan_window, RobotState, WindowResult
from .dynamics import DynamicLimits
from .evasion import AwayCritic, Evader
from .free_space import seen_through
from .goal_monitor import GoalMonitor
from .guide_follower import GuideFollower
from .improved_field import improved_forces, VirtualGoalManager
from .jit import compile_kernels
from .navigation_field import GuidePath, ObstacleMemory
from .obstacle_views import ObstacleViews
from .obstacles import ObstacleSet
from .potentials import FieldForces
from .terrain import floor_points, FloorMap, ground_level, ground_mask
from .tracking import Movers, NO_MOVERS, ObjectTracker

# Status words (also published on planner/status).
NO_GOAL = 'no_goal'
MEDIUM_UNKNOWN = 'medium_unknown'
GOAL_REACHED = 'goal_reached'
TRACKING = 'tracking'
ESCAPING = 'escaping_local_minimum'
EVADING = 'evading_moving_object'
BRAKING = 'no_admissible_trajectory'
UNREACHABLE = 'goal_unreachable'
#: The statuses of a cycle that drives toward the goal.
DRIVING = (TRACKING, ESCAPING, EVADING)
#: Of a longer gap between two planning cycles, only this much counts as planning time, s.
PLANNING_GAP_S = 1.0


@dataclass
class PlanResult:
    """One cycle's decision with everything needed for debugging and markers."""

    command: np.ndarray
    status: str
    medium: str
    target: Optional[np.ndarray] = None
    heading_target: Optional[np.ndarray] = None
    virtual_goal: Optional[np.ndarray] = None
    forces: Optional[FieldForces] = None
    window: Optional[WindowResult] = None
    obstacle_points: int = 0
    obstacle_count: int = 0
    goal_distance: float = float('nan')
    escapes: int = 0
    guide_path: Optional[GuidePath] = None
    movers: Movers = NO_MOVERS          # the moving objects the window kept clear of


@dataclass
class Aim:
    """Where a cycle heads: the APF's decision and the heading target the window scores."""

    status: str                             # TRACKING, ESCAPING, EVADING or UNREACHABLE
    target: np.ndarray                      # the goal or the virtual goal in force
    heading_target: Optional[np.ndarray]    # None when the goal was given up
    virtual: Optional[np.ndarray] = None    # the virtual goal, if one is the target
    forces: Optional[FieldForces] = None
    path: Optional[GuidePath] = None


@dataclass
class PlanningClock:
    """
    Clock time less the time the planner was not planning.

    A gap between two planning cycles counts up to :data:`PLANNING_GAP_S`: a forward jump
    of the clock, or a robot held stopped (stale data, no goal), does not run down the
    give-up timers (``unreachable_after_s``, ``no_progress_timeout_s``) or the virtual
    goals' progress window.  Without gaps it is the clock time itself.
    """

    last: Optional[float] = None        # clock time of the last planning cycle
    paused: float = 0.0                 # clock time not spent planning, s

    def time(self, t: float) -> float:
        """Return the planning time of a cycle at clock time ``t``."""
        if self.last is not None and t - self.last > PLANNING_GAP_S:
            self.paused += t - self.last - PLANNING_GAP_S
        self.last = t
        return t - self.paused


class HybridPlanner:
    """
    Stateful planner: the goal, the virtual goals, the obstacle memory and the guide.

    :param config: gains, sampling and geometry.
    :param use_apf: True for the paper's hybrid method, False for the plain dynamic window
        toward the goal (the ``dwa`` method).
    """

    def __init__(self, config: PlannerConfig, use_apf: bool = True):
        compile_kernels()               # now, not in the first cycle (once per process)
        self.config = config
        self.use_apf = use_apf
        self.monitor = GoalMonitor()
        self.clock = PlanningClock()
        self._last_command: Optional[Tuple[float, np.ndarray]] = None   # (t, command)
        self.vgm = VirtualGoalManager(config.apf)
        self._travelled = 0.0
        self._last_q: Optional[np.ndarray] = None
        self._last_to_go: Optional[float] = None
        self.memory = ObstacleMemory()
        self.cleared_cells = 0          # remembered cells a beam saw through (free_space)
        self.floor = FloorMap()
        self.guide = GuideFollower(self.memory, self.floor)
        self.views = ObstacleViews(self.memory, self.floor)
        self.drift = DriftEstimator(config.dwa.drift_time_constant, config.dwa.drift_max_speed)
        self.tracker = ObjectTracker(config.tracking)
        self.evader = Evader()

    @property
    def goal(self) -> Optional[np.ndarray]:
        """Return the goal, (3,) odometry frame, or None."""
        return self.monitor.goal

    @property
    def goal_done(self) -> bool:
        """Tell whether the goal was reached (until a new goal)."""
        return self.monitor.done

    @property
    def unreachable(self) -> Optional[str]:
        """Return why the goal was given up, or None."""
        return self.monitor.unreachable

    @unreachable.setter
    def unreachable(self, why: Optional[str]) -> None:
        self.monitor.unreachable = why

    def set_config(self, config: PlannerConfig) -> None:
        """Swap in a new configuration as a whole (takes effect next cycle)."""
        self.config = config
        self.vgm.set_params(config.apf)
        if (config.dwa.drift_time_constant, config.dwa.drift_max_speed) != \
                (self.drift.time_constant, self.drift.max_speed):
            self.drift = DriftEstimator(config.dwa.drift_time_constant,
                                        config.dwa.drift_max_speed)
        if config.tracking != self.tracker.params:
            self.tracker = ObjectTracker(config.tracking)

    def reset_clock(self) -> None:
        """Forget time-based history (the clock jumped back)."""
        self.vgm.reset_progress()
        self.memory.clear()
        self.floor.clear()
        self.drift.reset()
        self.tracker.reset()
        self.evader.reset()
        self.monitor.reset_clock()
        self.clock = PlanningClock()
        self.guide.forget()

    def terrain_filter(self, points: np.ndarray, sensor: np.ndarray, position: np.ndarray,
                       rotation: np.ndarray, medium: str, t: float,
                       planar_scan: bool = False) -> np.ndarray:
        """
        Drop the terrain from points that came through a sensor mount (:mod:`terrain`).

        On land the ground under the robot (pose at the data's moment); under water the
        bottom, whose heights go to the floor map the dynamic window keeps rollouts above.

        :param points: (N, 3) odom frame, m.
        :param sensor: (3,) the sensor's origin in odom.
        :param rotation: (3, 3) base_link -> odom (odometry's attitude).
        :param planar_scan: the points are one 2-D scan (a LaserScan).  Its returns lie in
            one plane through the sensor, so they show no surface to call a floor: on land
            only the ground tests apply (the floor test is for a sonar's ping at the shore,
            and would cost its neighbour search on every scan).
        :return: the obstacle points, (M, 3).
        """
        tp = self.config.terrain
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        if medium not in ('land', 'water'):
            return pts
        # level ground a tilted scan grazes (a bump on land, the beach seen from the
        # waterline); a sonar's ping is no scan: the level most of a ping shares near the
        # shore can be a boulder's top (the bottom is floor_points' to find)
        level = ground_level(pts, float(sensor[2]), tp) if planar_scan else None
        ground = np.abs(pts[:, 2] - level) <= tp.min_obstacle_height if level is not None \
            else np.zeros(len(pts), dtype=bool)
        if medium == 'land':
            ground |= ground_mask(pts, position, rotation, tp)
            if not planar_scan:
                # a sonar still under water at the shore sees the bottom rise to the waterline
                ground |= floor_points(pts, tp, sensor)[0]
            return np.compress(~ground, pts, axis=0)
        if medium == 'water':
            terrain, keys, heights = floor_points(pts, tp, sensor)
            self.floor.update(keys, heights, t, tp.floor_cell, tp.floor_memory_s)
            rest = np.compress(~(terrain | ground), pts, axis=0)
            if len(rest):
                # what the floor other pings saw explains (the waterline, an edge)
                span = float(np.abs(rest[:, :2] - sensor[None, :2]).max()) + tp.floor_cell
                rest = np.compress(~self.floor.lies_on(rest, sensor, span, tp), rest, axis=0)
            return rest
        return pts

    def clear_seen_through(self, returns: np.ndarray, sensor: np.ndarray,
                           position: np.ndarray, medium: str,
                           free: Optional[np.ndarray] = None) -> int:
        """
        Forget the remembered points that the beams of one scan or ping saw through.

        :mod:`free_space`, with ``guide.clear_free_space``.  Every beam runs from
        ``sensor`` to its end in ``odom``: ``returns`` (the raw returns, terrain included)
        and, with ``guide.clear_with_no_return`` and on land, ``free``: the range limit of
        a scan's beams with no return (under water a lidar's silence is no free space: it
        is blind there).
        :param position: the robot's, odom.
        :return: how many remembered cells went (also added to ``cleared_cells``).
        """
        cfg = self.config
        g = cfg.guide
        planar = medium == 'land'
        mem = self.memory
        if not g.clear_free_space or medium not in ('land', 'water') or not len(mem) or \
                mem.points.shape[1] != (2 if planar else 3):
            return 0
        ends = np.asarray(returns, dtype=float).reshape(-1, 3)
        if planar and g.clear_with_no_return and free is not None and len(free):
            ends = np.concatenate([ends, np.asarray(free, dtype=float).reshape(-1, 3)])
        gone = seen_through(mem.points, sensor, ends, cfg.voxel_size, g.clearing_margin,
                            cfg.land_height_band if planar else None,
                            float(position[2]) if planar else None)
        n = mem.forget(gone)
        self.cleared_cells += n
        return n

    def prepare_obstacles(self, cloud: np.ndarray, position: np.ndarray, medium: str,
                          limits: DynamicLimits, t: Optional[float] = None) -> bool:
        """
        Build the obstacle set of the coming cycles now, when ``cloud`` arrives (at ``t``).

        :meth:`plan` uses it when it is given this same array (``is``) and it still covers
        the crop radius around the robot (:meth:`ObstacleViews.for_cycle`).  Where
        objects are tracked (``TrackingParams.active``) and the cloud's time ``t`` is given,
        the tracks are updated with it too (the cycle that plans on it finds them done).

        :return: whether a set was built (not for an unknown medium or a non-finite pose).
        """
        if self.config.tracking.active(medium) and t is not None and \
                np.isfinite(np.asarray(position, float)).all():
            self._movers(cloud, position, medium == 'land', limits, t)
        return self.views.prepare(self.config, cloud, position, medium, limits)

    def _movers(self, cloud, position: np.ndarray, planar: bool, limits: DynamicLimits,
                t: float) -> Movers:
        """
        Update the tracks with ``cloud``; return the moving objects (:mod:`tracking`).

        Objects are followed within the crop radius plus the way the fastest one
        (``tracking.max_speed``) comes over the horizon: farther ones cannot reach a rollout.
        """
        cfg = self.config
        reach = cfg.crop_radius(limits) + cfg.tracking.max_speed * cfg.dwa.horizon_s
        return self.tracker.track(cloud, cfg.voxel_size, cfg.apf.obstacle_merge_distance,
                                  planar, np.asarray(position, dtype=float), t, reach)

    def finish_cycle(self) -> None:
        """
        Do the work the last cycle put off until after its command: the periodic replan.

        Cheap when nothing is due; :meth:`plan` calls it first in case the caller did not.
        """
        self.guide.finish(self.config)

    def set_goal(self, goal: Optional[np.ndarray]) -> None:
        """Set (or clear, with None) the goal; a new goal resets the virtual goals."""
        if self.monitor.new_goal(goal):
            self.vgm.set_goal(self.monitor.goal)
            self.guide.new_goal()

    def plan(self, state: RobotState, cloud: np.ndarray, medium: str,
             limits: DynamicLimits, t: float) -> PlanResult:
        """
        One control cycle.

        :param state: pose and velocity in the planning (odometry) frame.
        :param cloud: (N, 3) float64 obstacle points, metres, same frame.
        :param medium: 'land', 'water' or 'unknown'.
        :param limits: the active limit set.
        :param t: time, s (for the progress monitor).
        """
        result = self._cycle(state, cloud, medium, limits, t)
        self._last_command = (t, result.command.copy())
        if medium == 'water':
            # whatever the cycle sent, the stop of an early return included
            self.drift.commanded(float(result.command[0]), limits)
        return result

    def _cycle(self, state: RobotState, cloud: np.ndarray, medium: str,
               limits: DynamicLimits, t: float) -> PlanResult:
        """Plan one cycle (Figure 6; see plan); the drift estimator is told the command by plan."""
        self.finish_cycle()
        cfg = self.config
        zero = np.zeros(3)
        if self.goal is None:
            return PlanResult(zero, NO_GOAL, medium)
        if medium not in ('land', 'water'):
            return PlanResult(zero, MEDIUM_UNKNOWN, medium)
        state, drift = self._through_water(state, medium, t)
        q = np.asarray(state.position, dtype=float)
        goal_dist = float(np.linalg.norm(q - self.goal))
        if self.monitor.reached(goal_dist, cfg.goal_tolerance):
            return PlanResult(zero, GOAL_REACHED, medium, goal_distance=goal_dist)
        if self.unreachable is not None:
            return PlanResult(zero, UNREACHABLE, medium, goal_distance=goal_dist)
        if self._last_q is not None:
            self._travelled += float(np.linalg.norm(q - self._last_q))
        self._last_q = q.copy()
        planar = medium == 'land'
        movers = NO_MOVERS
        if cfg.tracking.active(medium):
            movers = self._movers(cloud, q, planar, limits, t).at(t)
        obstacles = self.views.for_cycle(cfg, cloud, q, planar, limits)
        cloud = np.asarray(cloud, dtype=float).reshape(-1, 3)
        goal = self.goal.copy()
        if planar:
            goal[2] = q[2]
        if obstacles is None:
            obstacles = self.views.build(cfg, cloud, q, cfg.crop_radius(limits), planar)
        tp = self.clock.time(t)
        if not self.use_apf:
            aim = Aim(TRACKING, goal, goal)
        else:
            aim = self._aim(q, goal, goal_dist, cloud, obstacles, planar, t, tp)
            if aim.status == UNREACHABLE:
                return PlanResult(zero, UNREACHABLE, medium, target=aim.target,
                                  forces=aim.forces, obstacle_points=len(obstacles),
                                  obstacle_count=obstacles.obstacle_count,
                                  goal_distance=goal_dist, escapes=self.vgm.escapes)
        away = None
        if len(movers) and planar and aim.heading_target is not None:
            away = self.evader.target(q, state.yaw, movers, cfg.robot_radius,
                                      cfg.dwa.safety_margin, limits, obstacles,
                                      aim.heading_target, cfg.tracking.evade_s)
            if away is not None:
                aim = replace(aim, status=EVADING, heading_target=away)
        else:
            self.evader.reset()
        window = self._window(state, limits, obstacles, aim, planar, drift, t, movers, away)
        return PlanResult(clamp_command(window.command, limits, planar),
                          BRAKING if window.index < 0 else aim.status, medium,
                          target=aim.target, heading_target=aim.heading_target,
                          virtual_goal=aim.virtual, forces=aim.forces, window=window,
                          obstacle_points=len(obstacles),
                          obstacle_count=obstacles.obstacle_count, goal_distance=goal_dist,
                          escapes=self.vgm.escapes, guide_path=aim.path, movers=movers)

    def _through_water(self, state: RobotState, medium: str, t: float):
        """Return (the state the window works in, the estimated current or None)."""
        if medium != 'water':
            self.drift.reset()          # the ground holds the body: no current on land
            return state, None
        if not self.drift.update(state.yaw, state.v, state.sway, t).any():
            return state, None
        # the window and the rollouts work in the fins' speed through the water
        return replace(state, v=self.drift.through_water(state.yaw, state.v)), \
            self.drift.velocity

    def _aim(self, q: np.ndarray, goal: np.ndarray, goal_dist: float, cloud: np.ndarray,
             obstacles: ObstacleSet, planar: bool, t: float, tp: float) -> Aim:
        """
        Return where the cycle heads (steps 4 and 5); status UNREACHABLE: the goal is given up.

        :param t: clock time (the guide's); :param tp: planning time (the APF's, the
            give-up timers').
        """
        cfg = self.config
        guide_on = cfg.guide.enabled and (planar or cfg.guide.water_slice > 0.0)
        path = None
        if guide_on:
            path = self.guide.follow(cfg, cloud, q, t, self.vgm.target_for(q, planar), planar)
        forces, decision = self._field(q, goal, obstacles, tp, planar, path)
        target = decision.target
        virtual = target.copy() if decision.virtual else None
        if decision.exhausted:
            self.unreachable = 'every virtual goal used'
        if decision.exhausted or self.monitor.give_up(cfg, goal, goal_dist, cloud, planar,
                                                      path, virtual is None, tp):
            return Aim(UNREACHABLE, target, None, forces=forces)
        if guide_on and decision.counteracted:
            path = self.guide.follow(cfg, cloud, q, t, target, planar, replan=True)
        if path is not None:
            heading_target = self.guide.heading_target(cfg, path, q, target, planar)
        else:
            heading_target = _along(q, forces.total, target, cfg.dwa.lookahead)
        return Aim(ESCAPING if decision.virtual else TRACKING, target, heading_target,
                   virtual, forces, path)

    def _window(self, state: RobotState, limits: DynamicLimits, obstacles: ObstacleSet,
                aim: Aim, planar: bool, drift: Optional[np.ndarray], t: float,
                movers: Movers = NO_MOVERS,
                away: Optional[np.ndarray] = None) -> WindowResult:
        """
        Run the dynamic window toward the aim's heading target (step 6).

        Moving objects are kept clear of where they will be (``PredictedClearanceCritic``,
        weighted as the static clearance); ``away``, the heading target out of a mover's
        way (:class:`evasion.Evader`), adds the critic of progress along it.
        """
        cfg = self.config
        extra = ()
        if len(movers):
            d = cfg.dwa
            extra = ((d.distance_weight,
                      PredictedClearanceCritic(movers, cfg.robot_radius, d.safety_margin,
                                               d.clearance_cap, d.rollout_dt,
                                               cfg.tracking.hold_s,
                                               cfg.tracking.hold_distance)),)
            if away is not None:
                extra += ((cfg.tracking.evade_weight, AwayCritic(state.position, away)),)
        # A rollout that passes through the target itself needs no bearing score.
        if aim.heading_target is not aim.target:
            arrive = 0.0
        elif aim.virtual is None:
            arrive = 0.5 * cfg.goal_tolerance
        else:
            arrive = cfg.apf.virtual_goal_tolerance
        q = np.asarray(state.position, dtype=float)
        floor = None if planar else self.floor.local(q, cfg.crop_radius(limits))
        return plan_window(state, limits, obstacles, aim.heading_target, cfg.dwa,
                           cfg.control_period, cfg.robot_radius, planar,
                           arrive_radius=arrive, floor=floor,
                           floor_offset=cfg.terrain.base_height, drift=drift,
                           last_command=self._setpoint(t), extra_critics=extra)

    def _setpoint(self, t: float) -> Optional[np.ndarray]:
        """
        Return the command of the cycle just before ``t``, or None.

        Only of the cycle just before (within 1.5 control periods): after a gap (stale
        data, a stop held by the node) the robot has come to rest meanwhile.
        """
        last = self._last_command
        if last is None or not 0.0 < t - last[0] <= 1.5 * self.config.control_period:
            return None
        return last[1]

    def _field(self, q: np.ndarray, goal: np.ndarray, obstacles: ObstacleSet, t: float,
               planar: bool, path: Optional[GuidePath] = None):
        """Compute the forces toward the current target and the virtual-goal decision."""
        cfg = self.config
        p = cfg.apf
        r = cfg.robot_radius
        nearest = obstacles.nearest_per_obstacle(q, p.rho0 + r)
        current = self.vgm.target_for(q, planar)
        forces = improved_forces(q, current, goal, nearest, p, r)

        def clearance_of(points):
            return obstacles.distance(points) - r

        to_go = rebase = None
        if path is not None:
            # The remaining path grew because the memory learned an obstacle (or, without
            # memory, jumped in one cycle): new knowledge, not lack of progress.
            to_go = path.length_to_go
            if not planar:
                to_go = math.hypot(to_go, float(current[2] - q[2]))
            last = self._last_to_go
            grew = last is not None and to_go > last + 1e-3
            rebase = grew and (self.guide.learned > 0 or cfg.guide.memory_s <= 0.0
                               and to_go > last + 0.5)
        self._last_to_go = to_go
        decision = self.vgm.decide(q, t, forces, clearance_of, planar, self._travelled, to_go,
                                   bool(rebase))
        if decision.counteracted and decision.virtual:
            forces = improved_forces(q, decision.target, goal, nearest, p, r)
        return forces, decision


def _along(q: np.ndarray, force: np.ndarray, target: np.ndarray,
           lookahead: float) -> np.ndarray:
    """Point ``lookahead`` along the force (not past the target); the target if F = 0."""
    n = float(np.linalg.norm(force))
    dist = float(np.linalg.norm(target - q))
    if n < 1e-9:
        return target
    if dist <= lookahead and float(force @ (target - q)) > 0.0:
        # Near the target and the field points at it: aim at the target itself.
        cos = float(force @ (target - q)) / (n * max(dist, 1e-12))
        if cos > math.cos(math.radians(20.0)):
            return target
    return q + min(lookahead, max(dist, 1e-6)) * force / n


def clamp_command(command: np.ndarray, limits: DynamicLimits, planar: bool) -> np.ndarray:
    """
    Force a command into the active limits; non-finite components become 0.

    This is the last line before a command leaves the planner: whatever happened above,
    the output is finite and inside the limits.
    """
    c = np.where(np.isfinite(command), command, 0.0).astype(float)
    lo_v = min(limits.min_speed, limits.max_speed)
    c[0] = float(np.clip(c[0], lo_v, limits.max_speed))
    c[1] = float(np.clip(c[1], -limits.max_yaw_rate, limits.max_yaw_rate))
    c[2] = 0.0 if planar else float(np.clip(c[2], -limits.max_heave_speed,
                                            limits.max_heave_speed))
    return c
