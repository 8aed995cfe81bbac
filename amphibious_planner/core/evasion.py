"""
Leave a moving object's way before it arrives (on land).

The dynamic window looks ``dwa.horizon_s`` ahead with one command held.  From a stop on
land (0.0845 m/s^2, 0.12 rad/s) its rollouts move a few centimetres, so when a post comes
at a fish standing in its way no rollout shows a way out, and the window turns the fish
on the spot until the post touches it; a fish that cannot back up needs a quarter turn
(13 s) and a body width of crawling (5 s) to leave a way.  :class:`Evader` looks further
ahead: when a mover's constant-velocity path (:mod:`tracking`) comes within reach of
where the robot is now within ``tracking.evade_s``, it tries a ring of manoeuvres (turn
on the spot at the yaw-rate limit to one of :data:`BEARINGS` bearings, then crawl at the
acceleration and speed limits for one of :data:`STEPS` and stay there), each against every
mover's predicted place over ``evade_s`` (the place's doubt growing at :data:`SPREAD`)
and against the static obstacles along its step, and picks the quickest one that keeps
clear, the bearing toward the heading target a little preferred and the bearing of the
cycle before kept while it stays clear (a fish that swaps sides goes nowhere).  The
window then heads :data:`AIM` along that bearing, and :class:`AwayCritic` rewards the
distance a rollout gets along it, so the fish speeds up instead of creeping.
"""

import math
from typing import Dict, Optional

import numpy as np

from .critics import Critic, segment_distances
from .dynamics import DynamicLimits
from .frames import wrap_angle
from .obstacles import ObstacleSet
from .tracking import Movers

#: Clearance beyond the robot's and the object's size and the safety margin that counts
#: as out of the way, m.
PAD = 0.10
#: Bearings of the manoeuvres tried, evenly round the robot from its heading.
BEARINGS = 24
#: Lengths of the manoeuvres' crawl, m.
STEPS = (0.5, 1.0, 1.5)
#: m/s: a predicted place's doubt grows this fast (a track's velocity is good to about a
#: centimetre a second, docs/benchmarks.md, "The moving family").
SPREAD = 0.01
#: Where along its crawl a manoeuvre is checked against the static obstacles.
QUARTERS = (0.25, 0.5, 0.75, 1.0)
#: Time step the manoeuvres are checked at, s.
CHECK_DT = 0.5
#: A bearing's cost for facing away from the heading target: this share of a half turn's
#: time per unit of (1 - cos) of the angle between them (a bearing straight away costs
#: one more half turn).
TOWARD_TARGET = 0.5
#: Seconds a manoeuvre along the bearing of the cycle before is credited.
KEEP = 2.0
#: How far along the bearing chosen the window's heading target lies, m.
AIM = 2.0


def closest_approach(p: np.ndarray, movers: Movers, lead_s: float) -> np.ndarray:
    """
    Return how near each mover's path comes to a place: (N,) m.

    :param p: (2,) the place, m.
    :param lead_s: the path is the mover's constant-velocity way over this long, s.
    """
    return segment_distances(p[None, :], movers.centres[:, :2],
                             lead_s * movers.velocities[:, :2])[0]


class Evader:
    """Each cycle's way out of the movers' way on land, or None when none comes."""

    def __init__(self):
        self.bearing: Optional[float] = None     # the one chosen the cycle before, rad

    def reset(self) -> None:
        """Forget the bearing chosen before."""
        self.bearing = None

    def target(self, position: np.ndarray, yaw: float, movers: Movers, radius: float,
               margin: float, limits: DynamicLimits, obstacles: ObstacleSet,
               heading_target: np.ndarray, lead_s: float) -> Optional[np.ndarray]:
        """
        Return the heading target out of the way, (3,) m, or None when no mover comes.

        :param position: (3,) the robot, planning frame.
        :param yaw: its heading, rad.
        :param movers: this cycle's moving objects (:class:`tracking.Movers`).
        :param radius: the robot's radius, m.
        :param margin: ``dwa.safety_margin``, m.
        :param obstacles: this cycle's obstacle set (the movers' own points in it too).
        :param heading_target: where the cycle would head otherwise.
        :param lead_s: ``tracking.evade_s``.
        """
        p = np.asarray(position, float)[:2]
        near = radius + movers.radii + margin
        closest = closest_approach(p, movers, lead_s) if len(movers) else np.zeros(0)
        if lead_s <= 0.0 or not (closest < near + PAD).any():
            self.bearing = None
            return None
        bearings = yaw + np.linspace(-np.pi, np.pi, BEARINGS, endpoint=False)
        if self.bearing is not None:
            bearings = np.append(bearings, self.bearing)
        nb = len(bearings)
        length = np.repeat(np.asarray(STEPS, float), nb)
        ang = np.tile(bearings, len(STEPS))
        w_max = max(limits.max_yaw_rate, 1e-6)
        v_max = max(limits.max_speed, 1e-6)
        acc = max(limits.max_accel, 1e-6)
        turn = np.abs(wrap_angle(ang - yaw)) / w_max
        times = np.arange(0.0, lead_s + 1e-9, CHECK_DT)              # within the lead
        tau = np.maximum(times[None, :] - turn[:, None], 0.0)
        ramp = v_max / acc
        s = np.where(tau < ramp, 0.5 * acc * tau * tau, v_max * tau - 0.5 * v_max * ramp)
        s = np.minimum(s, length[:, None])                              # (K, T)
        u = np.stack([np.cos(ang), np.sin(ang)], axis=1)                # (K, 2)
        x, y = p[0] + s * u[:, :1], p[1] + s * u[:, 1:]
        doubt = SPREAD * times[None, :]
        gap = np.full(len(ang), np.inf)
        # a mover whose way never comes within the longest crawl (and its doubt) of here
        # keeps every manoeuvre clear: it changes no choice
        within = near + max(STEPS) + SPREAD * times[-1]
        for n in np.flatnonzero(closest <= within):  # (K, T) a mover: stays in the cache
            dx = x - (movers.centres[n, 0] + movers.velocities[n, 0] * times)[None, :]
            dy = y - (movers.centres[n, 1] + movers.velocities[n, 1] * times)[None, :]
            gap = np.minimum(gap, (np.sqrt(dx * dx + dy * dy) - near[n] - doubt).min(axis=1))
        # the crawl past the static obstacles (the movers' own points count as well): the
        # distance from each bearing's points at the crawls' quarters, each point once
        along = np.outer(np.asarray(STEPS, float), QUARTERS)            # (steps, 4)
        radii, which = np.unique(along, return_inverse=True)
        probe = np.empty((nb, len(radii), 3))
        probe[:, :, 0] = p[0] + radii[None, :] * u[:nb, 0, None]
        probe[:, :, 1] = p[1] + radii[None, :] * u[:nb, 1, None]
        probe[:, :, 2] = float(position[2])
        free = obstacles.distance(probe.reshape(-1, 3)).reshape(nb, len(radii))
        static = free[:, which.reshape(along.shape)].min(axis=2).T.reshape(-1) - radius - margin
        to_t = np.asarray(heading_target, float)[:2] - p
        want = math.atan2(to_t[1], to_t[0])
        cost = turn + length / v_max + \
            TOWARD_TARGET * (1.0 - np.cos(ang - want)) * (math.pi / w_max)
        if self.bearing is not None:
            cost[BEARINGS::BEARINGS + 1] -= KEEP
        clear = (gap > 0.0) & (static > 0.0)
        k = int(np.argmin(np.where(clear, cost, np.inf))) if clear.any() else \
            int(np.argmax(np.minimum(gap, static)))
        self.bearing = float(ang[k])
        reach = max(AIM, float(length[k]))
        return np.array([p[0] + reach * u[k, 0], p[1] + reach * u[k, 1], float(position[2])])


class AwayCritic(Critic):
    """
    How far a rollout ends along the way out (:class:`Evader`), 0 for none or backwards.

    Normalised as eq. 23's terms are; a window from a stop spans a few mm/s of surge, and
    this is the term that tells the faster of them apart.
    """

    name = 'away'

    def __init__(self, start: np.ndarray, target: np.ndarray):
        u = np.asarray(target, float)[:2] - np.asarray(start, float)[:2]
        self.u = u / max(float(np.hypot(u[0], u[1])), 1e-9)

    def score(self, traj, admissible: np.ndarray, terms: Dict[str, np.ndarray]) -> np.ndarray:
        moved = traj.positions[:, -1, :2] - np.asarray(traj.start.position, float)[None, :2]
        return np.maximum(moved @ self.u, 0.0)
