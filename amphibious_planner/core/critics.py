"""
The dynamic window's evaluation G (paper eq. 23) as named critics with weights.

G(v, omega) = a * heading + b * dist + c * velocity, each term normalised over the
admissible candidates (Fox, Burgard & Thrun 1997).  Every term is a :class:`Critic`: it
scores all candidates of one window at once from their :class:`Trajectories`, and may
reject some (:meth:`Critic.admit`, as a Nav2 DWB critic declares a trajectory illegal).  A
:class:`CriticSet` is a list of (weight, critic) pairs; it sums the weighted scores in
that order, normalising the critics that ask for it, and is itself a critic, so a set can
weight another set.  Adding a term (a moving-obstacle cost, a current-aware cost) is a new
critic in a set, nothing else.

The planner has two sets (:func:`standard_critics`, :func:`escape_critics`):

* tracking: eq. 23, :class:`HeadingCritic`, :class:`ClearanceCritic` and
  :class:`VelocityCritic` weighted by ``dwa.heading_weight``, ``dwa.distance_weight`` and
  ``dwa.velocity_weight``;
* escape mode (the robot is inside the safety margin already): :class:`EscapeCritic`
  first, which admits only candidates that end farther from the obstacles than now (or turn
  on the spot) and scores the clearance at the rollout's end, with eq. 23 a thousand times
  lighter to break its ties.
"""

from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from . import mover_distances
from .dynamics import DynamicLimits
from .frames import wrap_angle
from .jit import COMPILED

#: Least forward speed the 3-D heading critic credits a candidate with, m/s (see there).
HEADING_SURGE_FLOOR = 0.05
#: Weight of eq. 23 under the escape critic: it only breaks the escape critic's ties.
ESCAPE_TIE_BREAK = 1e-3
#: How much farther out than now an escaping candidate must end, and how little a turn on
#: the spot may move, m.
ESCAPE_STEP = 1e-3
#: Bytes of one pass's (n, T, K) float32 array in PredictedClearanceCritic._least: as
#: many movers a pass as fit, at least one.
PASS_BYTES = 1 << 18


@dataclass(frozen=True)
class Trajectories:
    """
    Every candidate of one window and its rollout: what the critics score.

    :param commands: (K, 3) [v, omega, v_z].
    :param positions: (K, T, 3) rollout points at t = dt .. T dt, m.
    :param yaws: (K, T) yaw after each step, rad.
    :param clearance: (K, T) clearance of each rollout point, m (capped; see
        :func:`clearance.rollout_clearance`).
    :param start: the robot's state the rollouts start from.
    :param target: (3,) the heading target.
    :param limits: the active limit set.
    :param planar: True on land.
    :param reach: m, no rollout point lies farther than this from the start.
    :param drift: under water, the estimated current (3,) m/s carried by every rollout, or
        None.
    """

    commands: np.ndarray
    positions: np.ndarray
    yaws: np.ndarray
    clearance: np.ndarray
    start: object
    target: np.ndarray
    limits: DynamicLimits
    planar: bool
    reach: float = np.inf
    drift: Optional[np.ndarray] = None


class Critic:
    """
    One term of the evaluation.

    ``name`` keys its scores in :class:`WindowResult` terms; with ``normalised`` the set
    divides its scores by their sum over the admissible candidates.
    """

    name = 'critic'
    normalised = True

    def admit(self, traj: Trajectories) -> Optional[np.ndarray]:
        """Return (K,) bool, the candidates this critic allows, or None for all."""
        return None

    def score(self, traj: Trajectories, admissible: np.ndarray,
              terms: Dict[str, np.ndarray]) -> np.ndarray:
        """Return (K,) scores, higher better; may add named scores to ``terms``."""
        raise NotImplementedError


def normalise(term: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Divide a term by its sum over the admissible candidates (Fox 1997)."""
    total = float(term[mask].sum()) if mask.any() else 0.0
    return term / total if total > 1e-12 else np.zeros_like(term)


class CriticSet(Critic):
    """
    Weighted critics, summed in order: sum_i w_i * s_i, s_i normalised where asked.

    Itself a critic (not normalised): a set may weight another set.
    """

    normalised = False

    def __init__(self, name: str, weighted: Sequence[Tuple[float, Critic]]):
        self.name = name
        self.weighted = tuple((float(w), c) for w, c in weighted)

    def admit(self, traj: Trajectories) -> Optional[np.ndarray]:
        allowed = None
        for _, critic in self.weighted:
            mask = critic.admit(traj)
            if mask is not None:
                allowed = mask if allowed is None else allowed & mask
        return allowed

    def score(self, traj: Trajectories, admissible: np.ndarray,
              terms: Dict[str, np.ndarray]) -> np.ndarray:
        total = None
        for weight, critic in self.weighted:
            s = critic.score(traj, admissible, terms)
            if not isinstance(critic, CriticSet):
                terms[critic.name] = s
            if critic.normalised:
                s = normalise(s, admissible)
            total = weight * s if total is None else total + weight * s
        return np.zeros(len(traj.commands)) if total is None else total


class HeadingCritic(Critic):
    """
    Eq. 23's heading(v, omega): 1 - angle/pi between the motion and the target, (K,).

    The angle is between the final direction of motion and the bearing from the
    rollout's end to the heading target.  Under water with a drift (the estimated current)
    the direction of motion is over the ground: the candidate's own velocity plus the
    drift, so that a fish crabbing into a cross-current is credited with where it goes,
    not where it points.  A rollout that passes within ``arrive_radius`` of the target
    scores 1 (it arrives; no bearing is needed); with 0 none does.
    """

    name = 'heading'

    def __init__(self, arrive_radius: float = 0.0):
        self.arrive_radius = float(arrive_radius)

    def score(self, traj, admissible, terms):
        arrive = self.arrive_radius
        if arrive > 0.0 and _beyond_reach(traj, arrive):
            arrive = 0.0        # no rollout can come that close: skip the (K, T) test
        return heading_term(traj.positions, traj.yaws, traj.commands, traj.target,
                            traj.planar, arrive, traj.drift)


def _beyond_reach(traj: Trajectories, radius: float) -> bool:
    """Tell whether every rollout stays farther than ``radius`` from the target."""
    d = np.asarray(traj.target, float) - traj.start.position
    gap = float(np.hypot(d[0], d[1]) if traj.planar else np.linalg.norm(d))
    return gap > radius + traj.reach + 1e-9


def heading_term(positions: np.ndarray, yaws: np.ndarray, commands: np.ndarray,
                 target: np.ndarray, planar: bool, arrive_radius: float,
                 drift: Optional[np.ndarray] = None) -> np.ndarray:
    """Score the heading of every rollout as :class:`HeadingCritic` does; (K,) in [0, 1]."""
    end = positions[:, -1, :]
    to_t = target[None, :] - end
    cy, sy = np.cos(yaws[:, -1]), np.sin(yaws[:, -1])
    if planar:
        to_t = to_t[:, :2]
        d = np.stack([cy, sy], axis=1)
    else:
        # a fish that barely surges (turning on the spot while it rises or sinks) heads
        # where its nose points: the horizontal part takes at least HEADING_SURGE_FLOOR,
        # or a turn on the spot with a trace of heave would score by the heave alone
        v = np.maximum(commands[:, 0], HEADING_SURGE_FLOOR)
        vz = commands[:, 2]
        d = np.stack([cy * v, sy * v, vz], axis=1)
        if drift is not None:
            d += drift[None, :]
    n_t = np.linalg.norm(to_t, axis=1)
    n_d = np.linalg.norm(d, axis=1)
    cos = np.einsum('ij,ij->i', d, to_t) / np.maximum(n_t * n_d, 1e-12)
    score = 1.0 - np.arccos(np.clip(cos, -1.0, 1.0)) / np.pi
    arrived = n_t < 1e-9
    if arrive_radius > 0.0:
        diff = positions - target[None, None, :]
        if planar:
            diff = diff[:, :, :2]
        arrived |= np.min(np.einsum('ktj,ktj->kt', diff, diff), axis=1) <= arrive_radius ** 2
    return np.where(arrived, 1.0, score)


class ClearanceCritic(Critic):
    """Eq. 23's dist(v, omega): the smallest clearance along each rollout, >= 0, m."""

    name = 'clearance'

    def score(self, traj, admissible, terms):
        return np.maximum(traj.clearance.min(axis=1), 0.0)


class VelocityCritic(Critic):
    """
    Eq. 23's velocity(v, omega): closeness of the surge to the reference speed, [0, 1].

    The reference is :func:`reference_speed`; where that is max_speed this is Fox's
    v / v_max.
    """

    name = 'velocity'

    def score(self, traj, admissible, terms):
        limits = traj.limits
        v_ref = reference_speed(traj.start, traj.target, limits, traj.planar)
        top = max(limits.max_speed, 1e-9)
        return np.clip(1.0 - np.abs(traj.commands[:, 0] - v_ref) / top, 0.0, 1.0)


def segment_distances(points: np.ndarray, starts: np.ndarray, spans: np.ndarray,
                      compiled: bool = COMPILED) -> np.ndarray:
    """
    Return each point's distance from each segment: (K, N), m.

    :param points: (K, D).
    :param starts: (N, D) where the segments start (a mover's centre, say).
    :param spans: (N, D) start to end (its velocity times a time).
    :param compiled: with :func:`mover_distances.segment_distances` (else numpy).
    """
    if compiled:
        return mover_distances.segment_distances(
            np.ascontiguousarray(points, dtype=float), np.ascontiguousarray(starts, dtype=float),
            np.ascontiguousarray(spans, dtype=float))
    dims = points.shape[1]
    ss = (spans * spans).sum(axis=1)
    # per coordinate, so that every array is (K, N), not (K, N, D): the same sums in the
    # same order as over a (K, N, D) array's last axis
    rel = [points[:, k, None] - starts[None, :, k] for k in range(dims)]  # (K, N) each
    dot = rel[0] * spans[None, :, 0]
    for k in range(1, dims):
        dot += rel[k] * spans[None, :, k]
    along = np.clip(dot / np.maximum(ss, 1e-12)[None, :], 0.0, 1.0)
    gap2 = None
    for k in range(dims):
        g = rel[k] - along * spans[None, :, k]
        g *= g
        gap2 = g if gap2 is None else np.add(gap2, g, out=gap2)
    return np.sqrt(gap2)


class PredictedClearanceCritic(Critic):
    """
    Clearance from the moving objects where each will be when the rollout gets there.

    Each mover (:class:`tracking.Movers`) is a disc on land, a ball under water, of its
    radius around c + v t; a rollout point at t = k dt is tested against every mover at
    that same t, and the rollout's end, where the robot could stop, against where they
    will be over their hold (``hold_s``, longer for a slow one: :meth:`_held`): a
    rollout that ends in a mover's way is no way to wait for it.

    :meth:`admit` rejects a rollout that comes within ``margin`` of a mover during the
    rollout (or, inside the margin of one already, closer than the robot is now: it may
    back away), and one whose end does so within the hold, unless that would reject
    every rollout clear of the static obstacles too (then the window takes the one whose
    end stays clearest, by :meth:`score`).  When no rollout keeps clear of a mover at all
    (one that comes at the robot), it admits the ones that stay farthest from it: a dodge,
    not a stop in its way.  :meth:`score` is the smallest predicted clearance along the
    rollout and its hold, capped at ``cap``.

    :param dt: the rollouts' step, s.
    :param radius: the robot's radius, m.
    """

    name = 'predicted_clearance'
    #: Test with the compiled kernels (:mod:`mover_distances`), else in numpy.
    compiled = COMPILED

    def __init__(self, movers, radius: float, margin: float, cap: float, dt: float,
                 hold_s: float = 0.0, hold_distance: float = 0.0):
        self.movers = movers
        self.radius = float(radius)
        self.margin = float(margin)
        self.cap = float(cap)
        self.dt = float(dt)
        self.hold_s = float(hold_s)
        self.hold_distance = float(hold_distance)
        self._cache: Optional[Tuple[int, np.ndarray, np.ndarray]] = None

    def clearance(self, traj: Trajectories) -> Tuple[np.ndarray, np.ndarray]:
        """
        Return the least clearance from the movers, m: along the rollouts, and held at their end.

        :return: ((K,) the least over the rollout's points, each at its own time, (K,) the
            least at the rollout's end over the hold after it).
        """
        if self._cache is not None and self._cache[0] == id(traj):
            return self._cache[1], self._cache[2]
        pos = traj.positions
        dims = 2 if traj.planar else 3
        horizon = pos.shape[1] * self.dt
        m = self.movers
        if self.compiled:
            # (3, K, T): the window's own storage, no copy (rollout_axes)
            along = mover_distances.least_clearance(
                np.ascontiguousarray(pos.transpose(2, 0, 1), dtype=float), dims,
                np.ascontiguousarray(m.centres, dtype=float),
                np.ascontiguousarray(m.velocities, dtype=float),
                np.asarray(m.radii + self.radius, dtype=float), self.dt)
        else:
            along = self._least_numpy(pos, dims, traj.start.position)
        if self.hold_s > 0.0 or self.hold_distance > 0.0:
            held = self._held(pos[:, -1, :dims], horizon)
        else:
            held = np.full(len(pos), np.inf)
        self._cache = (id(traj), along, held)
        return along, held

    def _least_numpy(self, pos: np.ndarray, dims: int, start: np.ndarray) -> np.ndarray:
        """:func:`mover_distances.least_clearance` in numpy (:meth:`_least`), from ``start``."""
        origin = np.asarray(start, dtype=float)[:dims]
        # float32 relative to the robot's start (0.1 um at 1 m, twice as fast as float64),
        # a (T, K) array per coordinate: the least over the steps is then an elementwise
        # minimum of whole rows, not a reduction along 30-element rows (twice as fast)
        cols = [np.ascontiguousarray((pos[:, :, k] - origin[k]).T, dtype=np.float32)
                for k in range(dims)]
        return self._least(cols, self.movers.centres[:, :dims] - origin)

    def _least(self, cols: List[np.ndarray], centres: np.ndarray) -> np.ndarray:
        """
        Return the least clearance, (K,), of the rollouts' points from the movers.

        :param cols: the points, a (T, K) array per coordinate; point k of step i is at
            t_i = (i + 1) dt and tested against each mover j at c_j + v_j t_i.
        :param centres: (N, D) the c_j, in the frame of ``cols``.
        The squared distances of every point at its time, their least per rollout, and
        only then a square root: a mover costs 3 D passes over (T, K).  Movers are taken
        as many at a time as make a (n, T, K) array of :data:`PASS_BYTES`: fewer calls,
        and small enough for the pass's two arrays to stay in a 512 KiB L2 cache (four
        movers' 264 KiB under water took 0.75 ms against three movers' 0.29).
        """
        m = self.movers
        dims = len(cols)
        t = self.dt * np.arange(1, cols[0].shape[0] + 1, dtype=float)
        # (N, D, T): each mover's centre at each step
        at = (centres[:, :, None] + m.velocities[:, :dims, None] * t[None, None, :]
              ).astype(np.float32)
        reach = m.radii + self.radius
        out = None
        per_pass = max(1, PASS_BYTES // (4 * cols[0].size))
        for lo in range(0, len(centres), per_pass):
            hi = lo + per_pass
            sq = None
            for k, col in enumerate(cols):      # per coordinate: no (n, T, K, D) temporaries
                g = col[None, :, :] - at[lo:hi, k, :, None]
                g *= g
                sq = g if sq is None else np.add(sq, g, out=sq)
            d = np.sqrt(sq.min(axis=1).astype(float))
            d -= reach[lo:hi, None]
            d = d.min(axis=0)
            out = d if out is None else np.minimum(out, d, out=out)
        return out

    def _held(self, ends: np.ndarray, horizon: float) -> np.ndarray:
        """
        Return the least clearance, (K,), of the rollouts' ``ends`` (K, D) after ``horizon``.

        Over its hold after the horizon a mover's centre runs along a segment, from
        c + v horizon to c + v (horizon + hold): the least distance of a resting point
        from it is the point's distance from that segment (exact, where sampling the hold
        could step over a small mover).  The hold is ``hold_s``, or longer for a slow
        mover: the time it needs to cover ``hold_distance`` (at most :data:`MAX_HOLD_S`).
        """
        m = self.movers
        dims = ends.shape[1]
        if self.compiled:
            return mover_distances.held_clearance(
                np.ascontiguousarray(ends, dtype=float), np.asarray(m.centres, dtype=float),
                np.asarray(m.velocities, dtype=float),
                np.asarray(m.radii + self.radius, dtype=float), float(horizon), self.hold_s,
                self.hold_distance, MAX_HOLD_S)
        v = m.velocities[:, :dims]
        a = m.centres[:, :dims] + horizon * v                               # (N, D)
        speed = np.sqrt((v ** 2).sum(axis=1))
        hold = np.minimum(np.maximum(self.hold_s, self.hold_distance /
                                     np.maximum(speed, 1e-9)), MAX_HOLD_S)
        d = segment_distances(ends, a, hold[:, None] * v, compiled=False) - \
            (m.radii + self.radius)[None, :]
        return d.min(axis=1)

    def now(self, traj: Trajectories) -> float:
        """Return the robot's clearance from the movers at the start, m."""
        m = self.movers
        dims = 2 if traj.planar else 3
        d = np.linalg.norm(m.centres[:, :dims] - traj.start.position[None, :dims], axis=1)
        return float((d - m.radii - self.radius).min())

    def admit(self, traj: Trajectories) -> Optional[np.ndarray]:
        if not len(self.movers):
            return None
        least, held = self.clearance(traj)
        floor = min(self.margin, self.now(traj) - ESCAPE_STEP)
        during = least >= floor
        waits = during & (held >= self.margin)
        static = traj.clearance.min(axis=1) >= self.margin
        if (waits & static).any():
            return waits
        if (during & static).any():
            return during
        # nothing keeps clear of it (it comes at the robot faster than the robot can get
        # out of its way): the rollouts that stay farthest from it, not a stop in its way
        best = float(least[static].max()) if static.any() else float(least.max())
        return least >= best - DODGE_TOLERANCE

    def score(self, traj, admissible, terms):
        if not len(self.movers):
            return np.full(len(traj.commands), self.cap)
        least, held = self.clearance(traj)
        return np.clip(np.minimum(least, held), 0.0, self.cap)


#: The longest hold of :class:`PredictedClearanceCritic`, s.
MAX_HOLD_S = 60.0
#: When no rollout keeps clear of a mover, those within this of the clearest are admitted, m.
DODGE_TOLERANCE = 0.01


def reference_speed(state, target: np.ndarray, limits: DynamicLimits,
                    planar: bool) -> float:
    """
    Return the fastest surge from which the robot can still make it onto the target.

    Two geometric limits (without them a DWA that rewards top speed orbits the goal):
    turning, a circle of radius v/omega_max must fit the turn, R <= d / (2 sin phi), phi
    the bearing error; and, under water, the glide slope, the horizontal distance must
    not run out before the depth error is closed at the maximum heave speed.

    :return: m/s, in [0, max_speed].
    """
    to_t = target - state.position
    d_h = float(np.hypot(to_t[0], to_t[1]))
    bearing = np.arctan2(to_t[1], to_t[0])
    phi = abs(wrap_angle(bearing - state.yaw))
    v_ref = limits.max_speed
    sin_phi = np.sin(min(phi, 0.5 * np.pi))
    if sin_phi > 1e-6:
        v_ref = min(v_ref, limits.max_yaw_rate * d_h / (2.0 * sin_phi))
    if not planar and limits.max_heave_speed > 0.0 and abs(to_t[2]) > 1e-6:
        v_ref = min(v_ref, limits.max_heave_speed * d_h / abs(to_t[2]))
    return float(max(0.0, v_ref))


class EscapeCritic(Critic):
    """
    Escape mode's critic: get out of the safety margin first.

    Admits a candidate only if its rollout ends more than :data:`ESCAPE_STEP` farther
    from the obstacles than the robot is now (``here``) or it is a turn on the spot
    (otherwise the threshold would ratchet down with every millimetre the real robot drifts
    from its rollout); scores the clearance at the rollout's end, m, not normalised.
    """

    name = 'escape_clearance'
    normalised = False

    def __init__(self, here: float):
        self.here = float(here)

    def admit(self, traj):
        return (traj.clearance[:, -1] > self.here + ESCAPE_STEP) | \
            (moved_distance(traj) < ESCAPE_STEP)

    def score(self, traj, admissible, terms):
        return traj.clearance[:, -1]


def moved_distance(traj: Trajectories) -> np.ndarray:
    """Distance from the start to each rollout's end, (K,) m."""
    return np.linalg.norm(traj.positions[:, -1, :] - traj.start.position[None, :], axis=1)


def standard_critics(params, arrive_radius: float = 0.0,
                     extra: Sequence[Tuple[float, Critic]] = ()) -> CriticSet:
    """
    Eq. 23 with the ``dwa`` weights (``params``: :class:`dynamic_window.DwaParams`).

    :param extra: (weight, critic) pairs scored after eq. 23's terms.
    """
    return CriticSet('eq23', ((params.heading_weight, HeadingCritic(arrive_radius)),
                              (params.distance_weight, ClearanceCritic()),
                              (params.velocity_weight, VelocityCritic())) + tuple(extra))


def escape_critics(params, here: float, arrive_radius: float = 0.0,
                   extra: Sequence[Tuple[float, Critic]] = ()) -> CriticSet:
    """Escape mode: :class:`EscapeCritic`, then eq. 23 (and ``extra``) to break its ties."""
    return CriticSet('escape', ((1.0, EscapeCritic(here)),
                                (ESCAPE_TIE_BREAK,
                                 standard_critics(params, arrive_radius, extra))))
