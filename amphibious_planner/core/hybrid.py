"""
The hybrid planner (paper Figure 6): improved APF for direction, dynamic window for motion.

One :meth:`HybridPlanner.plan` call is one control cycle, the same in ``simulate`` and in
the ``planner`` node:

1. stop while there is no goal or the medium is unknown (Figure 6: "before the
   environment is confirmed, the robot is in a static state");
2. on land, plan in the horizontal plane through the robot: obstacle points within
   ``land_height_band`` of it are flattened onto that plane and the goal's height is
   ignored; under water, plan in 3-D;
3. build this cycle's :class:`ObstacleSet` around the robot, unless one was built for
   this cloud ahead of the cycle (:meth:`HybridPlanner.prepare_obstacles`, which the
   node calls when a cloud arrives) and still covers the crop radius around the robot;
4. improved APF: resultant force toward the current target (real or virtual goal); a
   counteraction adds a virtual goal (eq. 18), inside d0 virtual goals are removed;
5. heading target = ``lookahead`` metres along the resultant force (``dwa`` method: the
   goal itself);
6. dynamic window under the *active* limits picks the command; it is clamped once more
   to the limits and checked finite before it leaves.

The wavefront path (on land, and under water in the slice at the robot's depth; see
:mod:`navigation_field`) is replanned every ``guide.replan_period``.  While the stored
path can still be followed, that periodic replan is not done inside the cycle but put off
until :meth:`HybridPlanner.finish_cycle`, which the node calls once the command is out
(odometry -> ``cmd_vel`` latency then never contains a wavefront); a caller that does not
call it gets the replan at the start of the next :meth:`~HybridPlanner.plan`.  Either way
the path is built from the same cloud, pose and time, so the decisions do not depend on
who calls it.  A new target, a robot off the path or a counteraction still replans at once.
"""

from dataclasses import dataclass, field, replace
import math
from typing import Optional, Tuple

import numpy as np

from .drift import DriftEstimator
from .dynamic_window import DwaParams, plan_window, RobotState, WindowResult
from .dynamics import DynamicLimits
from .improved_field import ApfParams, improved_forces, VirtualGoalManager
from .navigation_field import (carrot, cell_keys, cell_means, GuideParams, GuidePath,
                               NavigationField, ObstacleMemory)
from .obstacles import ObstacleSet
from .parameters import PLANNER_SPECS, spec_default, spec_defaults
from .potentials import FieldForces
from .terrain import floor_points, FloorMap, ground_level, ground_mask, TerrainParams

# Status words (also published on planner/status).
NO_GOAL = 'no_goal'
MEDIUM_UNKNOWN = 'medium_unknown'
GOAL_REACHED = 'goal_reached'
TRACKING = 'tracking'
ESCAPING = 'escaping_local_minimum'
BRAKING = 'no_admissible_trajectory'
UNREACHABLE = 'goal_unreachable'
#: Of a longer gap between two planning cycles, only this much counts as planning time, s.
PLANNING_GAP_S = 1.0

#: Extra crop radius of an obstacle set built ahead of its cycle, m: the robot may move
#: this far (and the crop radius grow this much with the limits) before the set no longer
#: covers the crop radius around it (0.23 m/s: 0.65 s).
PREPARED_SLACK_M = 0.15


@dataclass(frozen=True)
@spec_defaults(PLANNER_SPECS)
class PlannerConfig:
    """Everything the planner needs besides the limits; built from the planner YAML."""

    apf: ApfParams = field(default_factory=ApfParams)
    dwa: DwaParams = field(default_factory=DwaParams)
    guide: GuideParams = field(default_factory=GuideParams)
    terrain: TerrainParams = field(default_factory=TerrainParams)
    robot_radius: float
    goal_tolerance: float
    voxel_size: float
    land_height_band: float
    unreachable_after_s: float
    no_progress_timeout_s: float
    control_period: float = 1.0 / spec_default('control_rate', PLANNER_SPECS)

    def crop_radius(self, limits: DynamicLimits) -> float:
        """Obstacles beyond this distance cannot affect the APF or any rollout, m."""
        reach = math.hypot(limits.max_speed, limits.max_heave_speed) * self.dwa.horizon_s
        return (max(self.apf.rho0, reach + self.dwa.clearance_cap) + self.robot_radius
                + 2.0 * self.voxel_size)

    def obstacle_set(self, cloud: np.ndarray, centre: np.ndarray, radius: float,
                     planar: bool) -> ObstacleSet:
        """
        Return the planner's view of ``cloud`` within ``radius`` of ``centre``.

        Voxelised at ``voxel_size``, grouped at ``apf.obstacle_merge_distance``; on land
        (``planar``) the points within ``land_height_band`` of the centre's height,
        flattened onto it.
        """
        return ObstacleSet(cloud, self.voxel_size, self.apf.obstacle_merge_distance,
                           center=centre, crop_radius=radius,
                           plane_band=self.land_height_band if planar else None)


@dataclass
class PreparedObstacles:
    """An obstacle set built ahead of its cycle (:meth:`HybridPlanner.prepare_obstacles`)."""

    cloud: np.ndarray               # the points it was built from (identity is checked)
    config: 'PlannerConfig'
    planar: bool
    centre: np.ndarray              # the pose it was cropped around
    radius: float                   # its crop radius, m
    obstacles: ObstacleSet
    memory_version: int             # the obstacle memory it took remembered cells from
    seen: Optional[np.ndarray]      # memory-lattice cells the cloud shows
    remembered: np.ndarray          # the memory cells it added, (K, 3)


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


class HybridPlanner:
    """
    Stateful planner: holds the goal and the virtual-goal memory between cycles.

    :param config: gains, sampling and geometry.
    :param use_apf: True for the paper's hybrid method, False for the plain dynamic window
        toward the goal (the ``dwa`` method).
    """

    def __init__(self, config: PlannerConfig, use_apf: bool = True):
        self.config = config
        self.use_apf = use_apf
        self.goal: Optional[np.ndarray] = None
        self.goal_done = False
        self.unreachable: Optional[str] = None      # why the goal was given up
        self._blocked_since: Optional[float] = None
        self._best_goal_dist = np.inf
        self._best_t: Optional[float] = None
        self._planned_t: Optional[float] = None     # clock time of the last planning cycle
        self._last_command: Optional[Tuple[float, np.ndarray]] = None   # (t, command)
        self._paused = 0.0                          # clock time not spent planning, s
        self.vgm = VirtualGoalManager(config.apf)
        self._travelled = 0.0
        self._last_q: Optional[np.ndarray] = None
        self._guide = NavigationField()
        self.memory = ObstacleMemory()
        self._last_to_go: Optional[float] = None
        self._guide_last = None
        self._replan_due = None     # (cloud, q, t, target): the put-off periodic replan
        self._fresh_memory = False  # the stored path's memory news is not read yet
        self._prepared: Optional[PreparedObstacles] = None
        self.floor = FloorMap()
        self.drift = DriftEstimator(config.dwa.drift_time_constant, config.dwa.drift_max_speed)

    def set_config(self, config: PlannerConfig) -> None:
        """Swap in a new configuration as a whole (takes effect next cycle)."""
        self.config = config
        self.vgm.set_params(config.apf)
        if (config.dwa.drift_time_constant, config.dwa.drift_max_speed) != \
                (self.drift.time_constant, self.drift.max_speed):
            self.drift = DriftEstimator(config.dwa.drift_time_constant,
                                        config.dwa.drift_max_speed)

    def reset_clock(self) -> None:
        """Forget time-based history (the clock jumped back)."""
        self.vgm.reset_progress()
        self.memory.clear()
        self.floor.clear()
        self.drift.reset()
        self._blocked_since = None
        self._best_t = None
        self._planned_t = None
        self._paused = 0.0
        self._forget_path()

    def _planning_time(self, t: float) -> float:
        """
        Return the clock time ``t`` less the time the planner was not planning.

        A gap between two planning cycles counts up to ``PLANNING_GAP_S``: a forward jump of
        the clock, or a robot held stopped (stale data, no goal), does not run down the
        give-up timers (``unreachable_after_s``, ``no_progress_timeout_s``) or the virtual
        goals' progress window.  Without gaps it is ``t`` itself.
        """
        last = self._planned_t
        if last is not None and t - last > PLANNING_GAP_S:
            self._paused += t - last - PLANNING_GAP_S
        self._planned_t = t
        return t - self._paused

    def _forget_path(self) -> None:
        self._guide_last = None
        self._replan_due = None
        self._fresh_memory = False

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

    def prepare_obstacles(self, cloud: np.ndarray, position: np.ndarray, medium: str,
                          limits: DynamicLimits) -> bool:
        """
        Build the obstacle set of the coming cycles now, when ``cloud`` arrives.

        It is cropped :data:`PREPARED_SLACK_M` wider than the crop radius around
        ``position`` (the latest pose).  :meth:`plan` uses it when it is given this same
        array (``is``), the medium and configuration are the same, and the crop radius
        around the robot then still lies inside (on land, at the same height); otherwise
        it builds its own.  The only difference to a set built in the cycle is beyond the
        crop radius, where no point changes a distance that matters: obstacles whose
        points join out there are grouped as one.

        :return: whether a set was built (not for an unknown medium or a non-finite pose).
        """
        self._prepared = None
        if medium not in ('land', 'water'):
            return False
        cfg = self.config
        planar = medium == 'land'
        centre = np.asarray(position, dtype=float).reshape(3).copy()
        if not np.isfinite(centre).all():
            return False
        radius = cfg.crop_radius(limits) + PREPARED_SLACK_M
        points = np.asarray(cloud, dtype=float).reshape(-1, 3)
        seen = self._seen_cells(points, centre, planar)
        remembered = self._remembered(seen, centre, radius, planar)
        self._prepared = PreparedObstacles(
            cloud, cfg, planar, centre, radius,
            self._obstacle_set(points, centre, radius, planar, remembered),
            self.memory.version, seen, remembered)
        return True

    def _obstacle_set(self, cloud: np.ndarray, centre: np.ndarray, radius: float,
                      planar: bool, remembered: Optional[np.ndarray] = None) -> ObstacleSet:
        """
        Build an obstacle set of ``cloud`` within ``radius`` of ``centre``.

        With ``dwa.remember_obstacles`` the cells the obstacle memory holds there that
        the cloud does not show join it (:meth:`_remembered`; a sensor with a field of view
        and shadows would otherwise forget a wall it turned away from); cells the cloud
        shows are the cloud's alone, so with a sensor that sees everything in range nothing
        changes.
        """
        cfg = self.config
        if remembered is None:
            remembered = self._remembered(self._seen_cells(cloud, centre, planar), centre,
                                          radius, planar)
        if len(remembered):
            cloud = np.concatenate([cloud, remembered])
        return cfg.obstacle_set(cloud, centre, radius, planar)

    def _seen_cells(self, cloud: np.ndarray, centre: np.ndarray,
                    planar: bool) -> Optional[np.ndarray]:
        """Sorted memory-lattice keys of the cells the cloud shows (None: nothing to add)."""
        mem = self.memory
        if not self.config.dwa.remember_obstacles or not len(mem) or \
                mem.points.shape[1] != (2 if planar else 3):
            return None
        sub = np.asarray(cloud, float).reshape(-1, 3)
        if planar:
            sub = sub[np.abs(sub[:, 2] - centre[2]) <= self.config.land_height_band]
            return np.unique(cell_keys(sub[:, :2], self.config.voxel_size))
        return np.unique(cell_keys(sub, self.config.voxel_size))

    def _remembered(self, seen: Optional[np.ndarray], centre: np.ndarray, radius: float,
                    planar: bool) -> np.ndarray:
        """Memory cells within ``radius`` of ``centre`` not among ``seen``, (K, 3)."""
        mem = self.memory
        dim = 2 if planar else 3
        if seen is None or not len(mem) or mem.points.shape[1] != dim:
            return np.zeros((0, 3))
        d = mem.points - centre[None, :dim]
        near = np.einsum('ij,ij->i', d, d) <= radius * radius
        keys = mem.keys[near]
        pos = np.minimum(np.searchsorted(seen, keys), max(len(seen) - 1, 0))
        unseen = (seen[pos] != keys) if len(seen) else np.ones(len(keys), dtype=bool)
        pts = mem.points[near][unseen]
        if planar:
            return np.hstack([pts, np.full((len(pts), 1), centre[2])])
        if len(pts):
            pts = np.compress(~self.floor.lies_on(pts, centre, radius, self.config.terrain),
                              pts, axis=0)
        return pts

    def _prepared_set(self, cloud, q: np.ndarray, planar: bool,
                      limits: DynamicLimits) -> Optional[ObstacleSet]:
        """Return the set :meth:`prepare_obstacles` built if it serves this cycle, else None."""
        p = self._prepared
        if p is None or p.cloud is not cloud or p.config is not self.config or \
                p.planar != planar:
            return None
        d = q - p.centre
        if planar:
            if abs(float(d[2])) > 1e-9:      # flattened onto its own height
                return None
            off = math.hypot(float(d[0]), float(d[1]))
        else:
            off = float(np.linalg.norm(d))
        if off + self.config.crop_radius(limits) > p.radius:
            return None
        if p.memory_version != self.memory.version:
            # the memory changed since: the set serves if what it adds is still the same
            now = self._remembered(p.seen, p.centre, p.radius, planar)
            if now.shape != p.remembered.shape or not np.array_equal(now, p.remembered):
                return None
            p.memory_version = self.memory.version
        return p.obstacles

    def finish_cycle(self) -> None:
        """
        Do the work the last cycle put off until after its command: the periodic replan.

        Cheap when nothing is due; :meth:`plan` calls it first in case the caller did not.
        """
        due, self._replan_due = self._replan_due, None
        if due is not None:
            self._replan(*due)
            self._fresh_memory = True

    def set_goal(self, goal: Optional[np.ndarray]) -> None:
        """Set (or clear, with None) the goal; a new goal resets the virtual goals."""
        self.goal_done = False
        if goal is None:
            self.goal = None
            return
        goal = np.asarray(goal, dtype=float).reshape(3)
        if not np.isfinite(goal).all():
            raise ValueError(f'goal must be finite, got {goal.tolist()}')
        self.goal = goal
        self.vgm.set_goal(goal)
        self._guide.forget()
        self._forget_path()
        self.unreachable = None
        self._blocked_since = None
        self._best_goal_dist = np.inf
        self._best_t = None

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
        """Plan one cycle (see plan); the drift estimator is told the command by plan."""
        self.finish_cycle()
        cfg = self.config
        zero = np.zeros(3)
        if self.goal is None:
            return PlanResult(zero, NO_GOAL, medium)
        if medium not in ('land', 'water'):
            return PlanResult(zero, MEDIUM_UNKNOWN, medium)
        drift = None
        if medium == 'water':
            if self.drift.update(state.yaw, state.v, state.sway, t).any():
                drift = self.drift.velocity
                # the window and the rollouts work in the fins' speed through the water
                state = replace(state, v=self.drift.through_water(state.yaw, state.v))
        else:
            self.drift.reset()          # the ground holds the body: no current on land
        q = np.asarray(state.position, dtype=float)
        goal_dist = float(np.linalg.norm(q - self.goal))
        if self.goal_done or goal_dist <= cfg.goal_tolerance:
            # Reached is final until a new goal: drifting out of the tolerance while the
            # robot comes to rest must not restart the approach.
            self.goal_done = True
            return PlanResult(zero, GOAL_REACHED, medium, goal_distance=goal_dist)
        if self.unreachable is not None:
            return PlanResult(zero, UNREACHABLE, medium, goal_distance=goal_dist)

        if self._last_q is not None:
            self._travelled += float(np.linalg.norm(q - self._last_q))
        self._last_q = q.copy()
        planar = medium == 'land'
        obstacles = self._prepared_set(cloud, q, planar, limits)
        cloud = np.asarray(cloud, dtype=float).reshape(-1, 3)
        goal = self.goal.copy()
        if planar:
            goal[2] = q[2]
        if obstacles is None:
            obstacles = self._obstacle_set(cloud, q, cfg.crop_radius(limits), planar)

        status = TRACKING
        forces = None
        virtual = None
        target = goal
        path = None
        tp = self._planning_time(t)
        if self.use_apf:
            guide_on = cfg.guide.enabled and (planar or cfg.guide.water_slice > 0.0)
            if guide_on:
                path = self._guide_follow(cloud, q, t, self.vgm.target_for(q, planar),
                                          planar)
            forces, decision = self._field(q, goal, obstacles, tp, planar, path)
            target = decision.target
            virtual = target.copy() if decision.virtual else None
            if decision.exhausted:
                self.unreachable = 'every virtual goal used'
            if decision.exhausted or self._give_up(q, goal, goal_dist, cloud, planar, path,
                                                   virtual is None, tp):
                return PlanResult(zero, UNREACHABLE, medium, target=target, forces=forces,
                                  obstacle_points=len(obstacles),
                                  obstacle_count=obstacles.obstacle_count,
                                  goal_distance=goal_dist, escapes=self.vgm.escapes)
            if decision.virtual:
                status = ESCAPING
            if guide_on and decision.counteracted:
                path = self._guide_follow(cloud, q, t, target, planar, replan=True)
            if path is not None:
                aim = carrot(path, target[:2], cfg.dwa.lookahead, cfg.robot_radius)
                if np.allclose(aim, target[:2]):
                    heading_target = target
                else:
                    z = _aim_height(q, target, aim, path, planar, cfg.guide.max_glide_slope)
                    heading_target = np.array([aim[0], aim[1], z])
            else:
                heading_target = _along(q, forces.total, target, cfg.dwa.lookahead)
        else:
            heading_target = goal

        # A rollout that passes through the target itself needs no bearing score.
        if heading_target is not target:
            arrive = 0.0
        elif virtual is None:
            arrive = 0.5 * cfg.goal_tolerance
        else:
            arrive = cfg.apf.virtual_goal_tolerance
        floor = None if planar else self.floor.local(q, cfg.crop_radius(limits))
        result = plan_window(state, limits, obstacles, heading_target, cfg.dwa,
                             cfg.control_period, cfg.robot_radius, planar,
                             arrive_radius=arrive, floor=floor,
                             floor_offset=cfg.terrain.base_height, drift=drift,
                             last_command=self._setpoint(t))
        command = clamp_command(result.command, limits, planar)
        if result.index < 0:
            status = BRAKING
        return PlanResult(command, status, medium, target=target,
                          heading_target=heading_target, virtual_goal=virtual,
                          forces=forces, window=result, obstacle_points=len(obstacles),
                          obstacle_count=obstacles.obstacle_count, goal_distance=goal_dist,
                          escapes=self.vgm.escapes, guide_path=path)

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

    def _give_up(self, q: np.ndarray, goal: np.ndarray, goal_dist: float, cloud: np.ndarray,
                 planar: bool, path: Optional[GuidePath], to_goal: bool, t: float) -> bool:
        """
        Decide that the goal is unreachable (latched until a new goal); sets the reason.

        * the goal is within the robot radius of an obstacle point (the robot cannot stand
          there), or on land the wavefront toward the real goal can reach it only through
          cells where the robot would touch (enclosed), continuously for
          ``unreachable_after_s``;
        * or the distance to the goal has not improved by 0.1 m for
          ``no_progress_timeout_s`` (any trap the above cannot see).
        """
        cfg = self.config
        if self._best_t is None or t < self._best_t or goal_dist < self._best_goal_dist - 0.1:
            self._best_goal_dist, self._best_t = min(goal_dist, self._best_goal_dist), t
        elif t - self._best_t >= cfg.no_progress_timeout_s:
            self.unreachable = (f'no progress toward the goal for '
                                f'{cfg.no_progress_timeout_s:.0f} s')
            return True
        # Only a goal near the robot can be seen occupied (a 100 000-point cloud costs
        # ~1.5 ms to test; sensors see a few metres).
        blocked = goal_dist <= cfg.guide.radius + cfg.robot_radius and _goal_occupied(
            cloud, goal, cfg.robot_radius, cfg.land_height_band if planar else None)
        if not blocked and planar and path is not None and to_goal and \
                np.linalg.norm(path.points[-1] - goal[:2]) < path.resolution:
            # Cells next to the goal are the exact test's business (grid quantisation
            # must not turn a goal beside an obstacle into an unreachable one).
            pts = path.points[np.linalg.norm(path.points - goal[None, :2], axis=1)
                              > cfg.goal_tolerance + 2.0 * path.resolution]
            c = path.clearance_at(pts) < cfg.dwa.safety_margin
            first_free = int(np.argmin(c)) if (~c).any() else len(c)
            blocked = bool(c[first_free:].any())
        if not blocked:
            self._blocked_since = None
            return False
        if self._blocked_since is None or t < self._blocked_since:
            self._blocked_since = t
        if t - self._blocked_since >= cfg.unreachable_after_s:
            self.unreachable = ('the goal is inside an obstacle or enclosed (seen for '
                                f'{cfg.unreachable_after_s:.1f} s)')
            return True
        return False

    def _guide_points(self, cloud: np.ndarray, q: np.ndarray, t: float,
                      planar: bool) -> np.ndarray:
        """
        Return the wavefront's view, (K, 2): voxel means of the cloud and memory in the slice.

        On land the slice (``land_height_band``) is taken before the memory, which then
        holds the flattened points; under water the memory holds 3-D means and the slice
        (``guide.water_slice``) is taken at the robot's depth now, so obstacles seen above
        or below while it dived do not close a passage at its present depth.
        """
        cfg = self.config
        g = cfg.guide
        reach = g.radius + g.resolution
        # cell_means crops to 2 * reach around the robot, non-finite points included
        if planar:
            band = np.abs(cloud[:, 2] - q[2]) <= cfg.land_height_band
            pts = np.compress(band, cloud, axis=0)[:, :2]    # (see obstacles._crop)
            centre = q[:2]
        else:
            pts, centre = cloud, q
        if g.memory_s <= 0.0:
            pts = cell_means(pts, cfg.voxel_size, centre, 2.0 * reach)[1]
        else:
            pts = self.memory.update(pts, t, centre, cfg.voxel_size, g.memory_s, reach,
                                     height=float(q[2]), band=cfg.land_height_band)
        if planar:
            return pts
        pts = np.compress(np.abs(pts[:, 2] - q[2]) <= g.water_slice, pts, axis=0)
        # what the floor seen since (from other sides, closer) shows to be the bottom
        if len(pts):
            pts = np.compress(~self.floor.lies_on(pts, q, 2.0 * reach, cfg.terrain), pts,
                              axis=0)
        return pts[:, :2]

    def _guide_follow(self, cloud: np.ndarray, q: np.ndarray, t: float, target: np.ndarray,
                      planar: bool, replan: bool = False) -> Optional[GuidePath]:
        """
        Return the wavefront path toward ``target``, replanned every ``guide.replan_period``.

        In between, the stored path is followed from the robot's nearest point on it; a
        new target, a clock jump or a robot more than two cells off the path replans at
        once, and so does a change of medium.  When the period is over but the stored path
        can still be followed, it is followed this cycle and the replan is left to
        :meth:`finish_cycle`.
        """
        cfg = self.config
        g = cfg.guide
        last = self._guide_last
        if not replan and last is not None:
            path, t_plan, aim, last_planar = last
            if t_plan <= t and last_planar == planar and \
                    np.linalg.norm(aim - target[:2]) <= g.resolution:
                follow = _remaining(path, q[:2], target[:2], 2.0 * g.resolution,
                                    cfg.dwa.safety_margin)
                if follow is not None:
                    if self._fresh_memory:
                        self._fresh_memory = False  # news of the put-off replan: read now
                    else:
                        self.memory.learned = 0
                    if t >= t_plan + g.replan_period:
                        self._replan_due = (cloud, q.copy(), t, target.copy(), planar)
                    return follow
        self._replan_due = None
        self._fresh_memory = False
        return self._replan(cloud, q, t, target, planar)

    def _replan(self, cloud: np.ndarray, q: np.ndarray, t: float,
                target: np.ndarray, planar: bool) -> Optional[GuidePath]:
        """Build and store the wavefront path from ``q`` toward ``target`` (time ``t``)."""
        cfg = self.config
        points = self._guide_points(cloud, q, t, planar)
        path = self._guide.path(points, q[:2], target[:2], cfg.robot_radius, cfg.apf.rho0,
                                cfg.guide, cfg.dwa.safety_margin)
        self._guide_last = None if path is None else (path, t, target[:2].copy(), planar)
        return path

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
            rebase = grew and (self.memory.learned > 0 or cfg.guide.memory_s <= 0.0
                               and to_go > last + 0.5)
        self._last_to_go = to_go
        decision = self.vgm.decide(q, t, forces, clearance_of, planar, self._travelled, to_go,
                                   bool(rebase))
        if decision.counteracted and decision.virtual:
            forces = improved_forces(q, decision.target, goal, nearest, p, r)
        return forces, decision


def _goal_occupied(cloud: np.ndarray, goal: np.ndarray, radius: float,
                   band: Optional[float]) -> bool:
    """Tell whether an obstacle point lies within ``radius`` of the goal (planar on land)."""
    d = cloud - goal[None, :]
    near = (np.abs(d[:, 0]) < radius) & (np.abs(d[:, 1]) < radius)
    near &= (np.abs(d[:, 2]) <= band) if band is not None else (np.abs(d[:, 2]) < radius)
    if not near.any():
        return False
    d = d[near]
    if band is not None:
        d = d[:, :2]
    return bool((np.einsum('ij,ij->i', d, d) < radius * radius).any())


def _remaining(path: GuidePath, q_xy: np.ndarray, target_xy: np.ndarray, max_offset: float,
               margin: float) -> Optional[GuidePath]:
    """Return the rest of ``path`` from the robot's nearest point; None if it strayed."""
    d = np.linalg.norm(path.points - q_xy[None, :], axis=1)
    i = int(np.argmin(d))
    if d[i] > max_offset:
        return None
    pts = np.vstack([q_xy[None, :], path.points[i + 1:]])
    to_go = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()
                  + np.linalg.norm(pts[-1] - target_xy))
    blocked = bool(path.clearance_at(q_xy[None, :])[0] < margin)
    return GuidePath(pts, to_go, blocked, path.clearance, path.origin, path.resolution)


def _aim_height(q: np.ndarray, target: np.ndarray, aim_xy: np.ndarray, path: GuidePath,
                planar: bool, glide: float = math.inf) -> float:
    """
    Height of a heading target on the wavefront path.

    On land the robot's own; under water the target's depth is approached evenly along the
    remaining path (the slope of the straight line there), so the wavefront steers in the
    horizontal plane and the depth follows; no steeper than ``glide`` (rise over run,
    ``guide.max_glide_slope``), so that a forward sonar sees where the fish is diving to
    before it gets there.
    """
    if planar:
        return float(q[2])
    ahead = float(np.linalg.norm(np.asarray(aim_xy, float) - q[:2]))
    share = min(1.0, ahead / max(path.length_to_go, 1e-6))
    rise = share * (target[2] - q[2])
    return float(q[2] + min(max(rise, -glide * ahead), glide * ahead))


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
