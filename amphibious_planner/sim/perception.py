"""
Simulated perception: obstacle surface points within a sensor range.

The simulator (offline ``simulate`` and the ``fish_sim`` node) samples every obstacle's
surface once at ``resolution`` and, each cycle, returns the samples within ``range`` of
the robot (a moving obstacle's where it is then), optionally with Gaussian noise from a
seeded generator.  There is no occlusion: a range-limited omnidirectional sensor (sonar
ring / lidar without shadows), which is what the planner is tested against; the planner
itself never assumes it.
"""

import math
from typing import Optional

import numpy as np
from scipy.spatial import cKDTree

from .world import World


def sample_sphere(center: np.ndarray, radius: float, resolution: float) -> np.ndarray:
    """Fibonacci-lattice samples on a sphere, spacing about ``resolution``; (n, 3)."""
    n = max(8, int(math.ceil(4.0 * math.pi * radius * radius / (resolution * resolution))))
    i = np.arange(n) + 0.5
    phi = np.arccos(1.0 - 2.0 * i / n)
    theta = math.pi * (1.0 + 5.0 ** 0.5) * i
    return center + radius * np.stack([np.cos(theta) * np.sin(phi),
                                       np.sin(theta) * np.sin(phi), np.cos(phi)], axis=1)


def sample_cylinder(center_xy: np.ndarray, radius: float, z_lo: float, z_hi: float,
                    resolution: float) -> np.ndarray:
    """Sample a vertical cylinder's side between two heights; (n, 3)."""
    n_t = max(8, int(math.ceil(2.0 * math.pi * radius / resolution)))
    ang = 2.0 * math.pi * np.arange(n_t) / n_t
    if z_hi - z_lo < 1e-9:
        zs = np.array([z_lo])
    else:
        zs = np.linspace(z_lo, z_hi, max(2, int(math.ceil((z_hi - z_lo) / resolution)) + 1))
    ring = np.stack([center_xy[0] + radius * np.cos(ang),
                     center_xy[1] + radius * np.sin(ang)], axis=1)
    return np.concatenate([np.hstack([ring, np.full((n_t, 1), z)]) for z in zs])


def world_surface_points(world: World, resolution: float) -> np.ndarray:
    """Every obstacle surface of ``world`` sampled at ``resolution``; (N, 3) metres."""
    return np.concatenate(_surfaces(world, resolution))


def _surfaces(world: World, resolution: float):
    """Each obstacle's surface samples, in ``obstacle_labels`` order; a list of (n, 3)."""
    parts = [sample_sphere(s[:3], s[3], resolution) for s in world.spheres]
    z_lo, z_hi = (0.0, 0.0) if world.is_planar else (world.bounds[0, 2], world.bounds[1, 2])
    parts += [sample_cylinder(c[:2], c[2], z_lo, z_hi, resolution) for c in world.cylinders]
    if len(world.points):
        parts += [world.points[world.point_groups == g]
                  for g in range(int(world.point_groups.max()) + 1)]
    return parts or [np.zeros((0, 3))]


class SimulatedSensor:
    """
    Range-limited obstacle sensing against a world's sampled surfaces.

    A moving obstacle's samples move with it (:meth:`World.at`): ``sense`` at time ``t``
    returns them where the obstacle is then.
    """

    def __init__(self, world: World, sensor_range: float = 3.0, resolution: float = 0.05,
                 noise_std: float = 0.0, seed: Optional[int] = 0):
        self.world = world
        self.sensor_range = float(sensor_range)
        self.noise_std = float(noise_std)
        parts = _surfaces(world, resolution)
        motions = world.motions or (None,) * len(parts)
        still = [p for p, m in zip(parts, motions) if m is None]
        self.surface = np.concatenate(still) if still else np.zeros((0, 3))
        self._tree = cKDTree(self.surface) if len(self.surface) else None
        self._moving = [(m, p) for p, m in zip(parts, motions) if m is not None]
        self._rng = np.random.default_rng(seed)

    def sense(self, position: np.ndarray, t: float = 0.0) -> np.ndarray:
        """Return (M, 3) obstacle points within range of ``position`` at ``t`` (world frame)."""
        q = np.asarray(position, float)
        pts = np.zeros((0, 3))
        if self._tree is not None:
            idx = self._tree.query_ball_point(q, self.sensor_range)
            pts = self.surface[np.sort(np.asarray(idx, dtype=np.int64))]
        if self._moving:
            moved = [samples + motion.displacement(float(t))
                     for motion, samples in self._moving]
            moved = np.concatenate(moved)
            near = np.einsum('ij,ij->i', moved - q, moved - q) <= self.sensor_range ** 2
            pts = np.concatenate([pts, moved[near]])
        if self.noise_std > 0.0 and len(pts):
            pts = pts + self._rng.normal(0.0, self.noise_std, pts.shape)
        return pts
