"""
How an obstacle of a world file moves: a constant velocity that bounces, or a route.

A world file may give any obstacle entry a ``motion``; the whole entry (a sphere, a
cylinder, a group of points) moves rigidly, and its *reference* point (a sphere's centre,
a cylinder's axis at z = 0, the centroid of a group of points) follows the motion:

* ``motion: {velocity: [vx, vy, vz]}`` (optionally ``box: {min: [...], max: [...]}``, else
  the world's bounds): the obstacle moves at that velocity and bounces off the box's walls
  like a billiard ball, staying wholly inside (its extent is taken off the box on each
  side); a cylinder moves in the horizontal only (``vz`` must be 0).
* ``motion: {waypoints: [[x, y, z], ...], speed: s, loop: true}``: the reference point goes
  from where the entry is through the waypoints in order at ``speed`` (m/s); with ``loop``
  (the default) it then returns to its start and goes round again, without it it stays at
  the last waypoint.

Positions are closed-form functions of time (no state), so every consumer (the plants,
the sensors, the ground-truth clearance) evaluates them at its own instants and they all
agree.  Times before 0 give the start.
"""

from dataclasses import dataclass
from typing import Optional

import numpy as np


@dataclass(frozen=True)
class Motion:
    """
    One obstacle's motion (see the module docstring).

    :param start: (3,) the reference point at t = 0, m.
    :param velocity: (3,) m/s for a bouncing motion, None for a route.
    :param low: (3,) the lowest the reference point may go (the box less the extent).
    :param high: (3,) the highest.
    :param route: (W, 3) for a route: the start, the waypoints and, with ``loop``, the
        start again; None for a bouncing motion.
    :param speed: m/s along the route.
    :param loop: go round the route again (else stop at its end).
    """

    start: np.ndarray
    velocity: Optional[np.ndarray] = None
    low: Optional[np.ndarray] = None
    high: Optional[np.ndarray] = None
    route: Optional[np.ndarray] = None
    speed: float = 0.0
    loop: bool = True

    @property
    def top_speed(self) -> float:
        """Return the largest speed the obstacle ever has, m/s."""
        if self.velocity is not None:
            return float(np.linalg.norm(self.velocity))
        return self.speed

    def position(self, t) -> np.ndarray:
        """Return the reference point at time(s) ``t``: (3,) for a scalar, (N, 3) for (N,)."""
        ts = np.maximum(np.asarray(t, dtype=float), 0.0)
        flat = ts.reshape(-1)
        out = self._bounce(flat) if self.velocity is not None else self._along(flat)
        return out.reshape(ts.shape + (3,))

    def displacement(self, t) -> np.ndarray:
        """Return how far the obstacle has moved from its start at time(s) ``t``."""
        return self.position(t) - self.start

    def _bounce(self, t: np.ndarray) -> np.ndarray:
        # per axis a triangle wave: the free path unfolded into period 2 L, folded back
        span = self.high - self.low
        free = self.start[None, :] + t[:, None] * self.velocity[None, :] - self.low[None, :]
        out = np.repeat(self.start[None, :], len(t), axis=0)
        moving = (span > 0.0) & (self.velocity != 0.0)
        if moving.any():
            period = 2.0 * span[moving]
            u = np.mod(free[:, moving], period)
            out[:, moving] = self.low[moving] + np.where(u <= span[moving], u, period - u)
        return out

    def _along(self, t: np.ndarray) -> np.ndarray:
        pts = self.route
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        total = float(cum[-1])
        if total <= 0.0 or self.speed <= 0.0:
            return np.repeat(self.start[None, :], len(t), axis=0)
        s = self.speed * t
        s = np.mod(s, total) if self.loop else np.minimum(s, total)
        k = np.clip(np.searchsorted(cum, s, side='right') - 1, 0, len(seg) - 1)
        frac = np.where(seg[k] > 0.0, (s - cum[k]) / np.where(seg[k] > 0.0, seg[k], 1.0),
                        0.0)
        return pts[k] + np.clip(frac, 0.0, 1.0)[:, None] * (pts[k + 1] - pts[k])
