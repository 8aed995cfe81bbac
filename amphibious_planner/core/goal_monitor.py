"""
The goal of the hybrid planner and whether it is reached or given up.

Reached is final until a new goal (a robot that drifts out of the tolerance while it comes
to rest must not restart the approach); so is given up, with its reason.  The give-up
rules are :meth:`GoalMonitor.give_up`'s.
"""

from dataclasses import dataclass
from typing import Optional

import numpy as np


@dataclass
class GoalMonitor:
    """
    The goal, its latch and the give-up timers.

    :ivar goal: (3,) the goal, odometry frame, or None.
    :ivar done: the goal was reached (until a new goal).
    :ivar unreachable: why the goal was given up, or None.
    :ivar blocked_since: planning time since when the goal has been seen blocked, s.
    :ivar best_distance: the least goal distance so far, m.
    :ivar best_t: planning time of the last 0.1 m gain toward the goal, s.
    """

    goal: Optional[np.ndarray] = None
    done: bool = False
    unreachable: Optional[str] = None
    blocked_since: Optional[float] = None
    best_distance: float = np.inf
    best_t: Optional[float] = None

    def new_goal(self, goal: Optional[np.ndarray]) -> bool:
        """
        Set (or clear, with None) the goal; return whether there is a new one.

        :raises ValueError: a goal that is not finite.
        """
        self.done = False
        if goal is None:
            self.goal = None
            return False
        goal = np.asarray(goal, dtype=float).reshape(3)
        if not np.isfinite(goal).all():
            raise ValueError(f'goal must be finite, got {goal.tolist()}')
        self.goal = goal
        self.unreachable = None
        self.blocked_since = None
        self.best_distance = np.inf
        self.best_t = None
        return True

    def reached(self, goal_distance: float, tolerance: float) -> bool:
        """Tell whether the goal is reached: latched the first time it is within tolerance."""
        if self.done or goal_distance <= tolerance:
            self.done = True
        return self.done

    def reset_clock(self) -> None:
        """Forget the timers (the clock jumped back)."""
        self.blocked_since = None
        self.best_t = None

    def give_up(self, cfg, goal: np.ndarray, goal_dist: float, cloud: np.ndarray,
                planar: bool, path, to_goal: bool, t: float) -> bool:
        """
        Decide that the goal is unreachable (latched until a new goal); sets the reason.

        * the goal is within the robot radius of an obstacle point (the robot cannot stand
          there), or on land the wavefront toward the real goal can reach it only through
          cells where the robot would touch (enclosed), continuously for
          ``unreachable_after_s``;
        * or the distance to the goal has not improved by 0.1 m for
          ``no_progress_timeout_s`` (any trap the above cannot see).

        :param cfg: the :class:`~amphibious_planner.core.config.PlannerConfig`.
        :param goal: (3,) the goal as planned toward (on land at the robot's height).
        :param path: this cycle's wavefront path, or None.
        :param to_goal: the path leads to the goal itself (no virtual goal is the target).
        :param t: planning time, s.
        """
        if self.best_t is None or t < self.best_t or goal_dist < self.best_distance - 0.1:
            self.best_distance, self.best_t = min(goal_dist, self.best_distance), t
        elif t - self.best_t >= cfg.no_progress_timeout_s:
            self.unreachable = (f'no progress toward the goal for '
                                f'{cfg.no_progress_timeout_s:.0f} s')
            return True
        if not self._blocked(cfg, goal, goal_dist, cloud, planar, path, to_goal):
            self.blocked_since = None
            return False
        if self.blocked_since is None or t < self.blocked_since:
            self.blocked_since = t
        if t - self.blocked_since >= cfg.unreachable_after_s:
            self.unreachable = ('the goal is inside an obstacle or enclosed (seen for '
                                f'{cfg.unreachable_after_s:.1f} s)')
            return True
        return False

    @staticmethod
    def _blocked(cfg, goal, goal_dist, cloud, planar, path, to_goal) -> bool:
        """Tell whether the goal is seen occupied, or on land enclosed by the wavefront."""
        # Only a goal near the robot can be seen occupied (a 100 000-point cloud costs
        # ~1.5 ms to test; sensors see a few metres).
        blocked = goal_dist <= cfg.guide.radius + cfg.robot_radius and goal_occupied(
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
        return blocked


def goal_occupied(cloud: np.ndarray, goal: np.ndarray, radius: float,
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
