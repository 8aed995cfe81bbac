"""
The hybrid planner's wavefront guide: its path, followed between replans, and the carrot.

The dynamic window heads for the carrot on the path toward the target.

The wavefront path (on land, and under water in the slice at the robot's depth; see
:mod:`navigation_field`) is replanned every ``guide.replan_period``.  While the stored
path can still be followed, that periodic replan is not done inside the cycle but put off
(:attr:`GuideFollower.pending`) until :meth:`GuideFollower.finish`, which runs once the
command is out.  A new target, a robot off the path, a change of medium or a counteraction
replans at once.
"""

from dataclasses import dataclass
import math
from typing import Optional

import numpy as np

from .navigation_field import (carrot, cell_means, GuidePath, NavigationField,
                               ObstacleMemory)
from .terrain import FloorMap


@dataclass
class StoredPath:
    """The last wavefront path and what it was planned for."""

    path: GuidePath
    t: float                # clock time it was planned at, s
    aim: np.ndarray         # (2,) the target it leads to
    planar: bool


@dataclass
class PendingReplan:
    """A periodic replan put off until the command is out: the inputs it will use."""

    cloud: np.ndarray
    q: np.ndarray
    t: float
    target: np.ndarray
    planar: bool


class GuideFollower:
    """
    Plans, stores and follows the wavefront path.

    :param memory: the obstacle memory the wavefront plans over (updated by each replan).
    :param floor: the floor map (under water, remembered points it explains as the bottom
        are no obstacles).
    :ivar learned: memory cells the replan behind this cycle's path learned, read once:
        the cycle after a replan sees its count, later cycles on the same path see 0.
    """

    def __init__(self, memory: ObstacleMemory, floor: FloorMap):
        self.field = NavigationField()
        self.memory = memory
        self.floor = floor
        self.stored: Optional[StoredPath] = None
        self.pending: Optional[PendingReplan] = None
        self.learned = 0
        self._unread = 0            # cells the last replan learned, not yet read

    def new_goal(self) -> None:
        """Start afresh for a new goal: no previous route to stick to, no stored path."""
        self.field.forget()
        self.forget()

    def forget(self) -> None:
        """Drop the stored path and any put-off replan."""
        self.stored = None
        self.pending = None
        self._unread = 0

    def finish(self, cfg) -> None:
        """Run the put-off replan, if one is due (after the cycle's command)."""
        due, self.pending = self.pending, None
        if due is not None:
            self.replan(cfg, due.cloud, due.q, due.t, due.target, due.planar)

    def follow(self, cfg, cloud: np.ndarray, q: np.ndarray, t: float, target: np.ndarray,
               planar: bool, replan: bool = False) -> Optional[GuidePath]:
        """
        Return the wavefront path toward ``target``, replanned every ``guide.replan_period``.

        In between, the stored path is followed from the robot's nearest point on it; a
        new target, a clock jump or a robot more than two cells off the path replans at
        once, and so does a change of medium (and ``replan``).  When the period is over but
        the stored path can still be followed, it is followed this cycle and the replan is
        put off until :meth:`finish`.
        """
        g = cfg.guide
        last = self.stored
        if not replan and last is not None and last.t <= t and last.planar == planar and \
                np.linalg.norm(last.aim - target[:2]) <= g.resolution:
            follow = remaining(last.path, q[:2], target[:2], 2.0 * g.resolution,
                               cfg.dwa.safety_margin)
            if follow is not None:
                self._read_news()
                if t >= last.t + g.replan_period:
                    self.pending = PendingReplan(cloud, q.copy(), t, target.copy(), planar)
                return follow
        self.pending = None
        path = self.replan(cfg, cloud, q, t, target, planar)
        self._read_news()
        return path

    def _read_news(self) -> None:
        self.learned, self._unread = self._unread, 0

    def replan(self, cfg, cloud: np.ndarray, q: np.ndarray, t: float,
               target: np.ndarray, planar: bool) -> Optional[GuidePath]:
        """Build and store the wavefront path from ``q`` toward ``target`` (time ``t``)."""
        points = self.points(cfg, cloud, q, t, planar)
        self._unread = self.memory.learned
        path = self.field.path(points, q[:2], target[:2], cfg.robot_radius, cfg.apf.rho0,
                               cfg.guide, cfg.dwa.safety_margin)
        self.stored = None if path is None else StoredPath(path, t, target[:2].copy(), planar)
        return path

    def points(self, cfg, cloud: np.ndarray, q: np.ndarray, t: float,
               planar: bool) -> np.ndarray:
        """
        Return the wavefront's view, (K, 2): voxel means of the cloud and memory in the slice.

        On land the slice (``land_height_band``) is taken before the memory, which then
        holds the flattened points; under water the memory holds 3-D means and the slice
        (``guide.water_slice``) is taken at the robot's depth now, so obstacles seen above
        or below while it dived do not close a passage at its present depth.
        """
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

    @staticmethod
    def heading_target(cfg, path: GuidePath, q: np.ndarray, target: np.ndarray,
                       planar: bool) -> np.ndarray:
        """Return the carrot on ``path`` the window heads for (``target`` if it is there)."""
        aim = carrot(path, target[:2], cfg.dwa.lookahead, cfg.robot_radius)
        # np.allclose's test (rtol 1e-5, atol 1e-8) on two numbers, without its overhead
        if all(a == b or abs(a - b) <= 1e-8 + 1e-5 * abs(b)
               for a, b in zip(aim.tolist(), target[:2].tolist())):
            return target
        z = aim_height(q, target, aim, path, planar, cfg.guide.max_glide_slope)
        return np.array([aim[0], aim[1], z])


def remaining(path: GuidePath, q_xy: np.ndarray, target_xy: np.ndarray, max_offset: float,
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


def aim_height(q: np.ndarray, target: np.ndarray, aim_xy: np.ndarray, path: GuidePath,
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
