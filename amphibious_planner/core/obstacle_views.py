"""
The obstacle set of each planning cycle, built in the cycle or ahead of it.

It holds the cloud and what the obstacle memory holds that the cloud does not show.

With ``dwa.remember_obstacles`` the cells of the obstacle memory near the robot that the
cloud does not show join it (a sensor with a field of view and shadows would otherwise
forget a wall it turned away from); cells the cloud shows are the cloud's alone, so with a
sensor that sees everything in range nothing changes.  A set may be built when a cloud
arrives (:meth:`ObstacleViews.prepare`, the node does it off the cycle) and then serves the
cycles while it covers their crop radius (:meth:`ObstacleViews.for_cycle`).
"""

from dataclasses import dataclass
import math
from typing import Optional

import numpy as np

from .dynamics import DynamicLimits
from .navigation_field import cell_keys, ObstacleMemory
from .obstacles import ObstacleSet
from .terrain import FloorMap

#: Extra crop radius of an obstacle set built ahead of its cycle, m: the robot may move
#: this far (and the crop radius grow this much with the limits) before the set no longer
#: covers the crop radius around it (0.23 m/s: 0.65 s).
PREPARED_SLACK_M = 0.15


@dataclass
class PreparedObstacles:
    """An obstacle set built ahead of its cycle (:meth:`ObstacleViews.prepare`)."""

    cloud: np.ndarray               # the points it was built from (identity is checked)
    config: object                  # the PlannerConfig it was built with (identity)
    planar: bool
    centre: np.ndarray              # the pose it was cropped around
    radius: float                   # its crop radius, m
    obstacles: ObstacleSet
    memory_version: int             # the obstacle memory it took remembered cells from
    seen: Optional[np.ndarray]      # memory-lattice cells the cloud shows
    remembered: np.ndarray          # the memory cells it added, (K, 3)


class ObstacleViews:
    """
    Builds the cycles' obstacle sets over the planner's obstacle memory and floor map.

    :param memory: the wavefront's obstacle memory (shared with the guide).
    :param floor: the floor map (remembered points it explains as the bottom are left out).
    """

    def __init__(self, memory: ObstacleMemory, floor: FloorMap):
        self.memory = memory
        self.floor = floor
        self.prepared: Optional[PreparedObstacles] = None

    def build(self, cfg, cloud: np.ndarray, centre: np.ndarray, radius: float,
              planar: bool, remembered: Optional[np.ndarray] = None) -> ObstacleSet:
        """Build the set of ``cloud`` (and the unseen remembered cells) within ``radius``."""
        if remembered is None:
            remembered = self._remembered(cfg, self._seen_cells(cfg, cloud, centre, planar),
                                          centre, radius, planar)
        if len(remembered):
            cloud = np.concatenate([cloud, remembered])
        return cfg.obstacle_set(cloud, centre, radius, planar)

    def prepare(self, cfg, cloud: np.ndarray, position: np.ndarray, medium: str,
                limits: DynamicLimits) -> bool:
        """
        Build the obstacle set of the coming cycles now, when ``cloud`` arrives.

        It is cropped :data:`PREPARED_SLACK_M` wider than the crop radius around
        ``position``; :meth:`for_cycle` tells when it serves.  The only difference to a set
        built in the cycle is beyond the crop radius, where no point changes a distance
        that matters: obstacles whose points join out there are grouped as one.

        :return: whether a set was built (not for an unknown medium or a non-finite pose).
        """
        self.prepared = None
        if medium not in ('land', 'water'):
            return False
        planar = medium == 'land'
        centre = np.asarray(position, dtype=float).reshape(3).copy()
        if not np.isfinite(centre).all():
            return False
        radius = cfg.crop_radius(limits) + PREPARED_SLACK_M
        points = np.asarray(cloud, dtype=float).reshape(-1, 3)
        seen = self._seen_cells(cfg, points, centre, planar)
        remembered = self._remembered(cfg, seen, centre, radius, planar)
        self.prepared = PreparedObstacles(
            cloud, cfg, planar, centre, radius,
            self.build(cfg, points, centre, radius, planar, remembered),
            self.memory.version, seen, remembered)
        return True

    def for_cycle(self, cfg, cloud, q: np.ndarray, planar: bool,
                  limits: DynamicLimits) -> Optional[ObstacleSet]:
        """
        Return the prepared set if it serves this cycle, else None.

        It serves when it was built from this same array (``is``) with this same
        configuration and medium, and the crop radius around ``q`` lies inside it (on land,
        at the same height), and what the memory adds is still what it added.
        """
        p = self.prepared
        if p is None or p.cloud is not cloud or p.config is not cfg or p.planar != planar:
            return None
        d = q - p.centre
        if planar:
            if abs(float(d[2])) > 1e-9:      # flattened onto its own height
                return None
            off = math.hypot(float(d[0]), float(d[1]))
        else:
            off = float(np.linalg.norm(d))
        if off + cfg.crop_radius(limits) > p.radius:
            return None
        if p.memory_version != self.memory.version:
            now = self._remembered(cfg, p.seen, p.centre, p.radius, planar)
            if now.shape != p.remembered.shape or not np.array_equal(now, p.remembered):
                return None
            p.memory_version = self.memory.version
        return p.obstacles

    def _seen_cells(self, cfg, cloud: np.ndarray, centre: np.ndarray,
                    planar: bool) -> Optional[np.ndarray]:
        """Sorted memory-lattice keys of the cells the cloud shows (None: nothing to add)."""
        mem = self.memory
        if not cfg.dwa.remember_obstacles or not len(mem) or \
                mem.points.shape[1] != (2 if planar else 3):
            return None
        sub = np.asarray(cloud, float).reshape(-1, 3)
        if planar:
            sub = sub[np.abs(sub[:, 2] - centre[2]) <= cfg.land_height_band]
            return np.unique(cell_keys(sub[:, :2], cfg.voxel_size))
        return np.unique(cell_keys(sub, cfg.voxel_size))

    def _remembered(self, cfg, seen: Optional[np.ndarray], centre: np.ndarray,
                    radius: float, planar: bool) -> np.ndarray:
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
            pts = np.compress(~self.floor.lies_on(pts, centre, radius, cfg.terrain), pts,
                              axis=0)
        return pts
