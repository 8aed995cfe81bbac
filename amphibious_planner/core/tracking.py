"""
Moving obstacles: objects tracked over cycles, their velocity estimated, their path predicted.

Each cycle the current cloud (before the memory adds to it) is grouped into objects as
the obstacle set groups it (voxel means, cells of ``apf.obstacle_merge_distance``), each
placed by a circle or sphere fitted to what is seen of it (:func:`round_fit`); an
object no wider than ``tracking.max_object_size`` is a candidate (a wall, a shore or a
forest is structure).  Candidates are matched to tracks by their centroids, nearest first
within a gate (``tracking.max_speed`` over the time since the track was seen, plus the
object's size), and each track runs a constant-velocity Kalman filter per axis.  A track
is *moving* once it has been followed for ``tracking.confirm_s`` without its size changing
much, its speed is at least ``tracking.min_speed`` and twice its standard deviation, and
its points, not only its centroid, have moved: an object coming into view or seen from
another side has a centroid that wanders while its surface stays where it was
(:meth:`ObjectTracker._shape_moved`).  A track unseen for ``tracking.forget_s`` is
dropped.

A moving object is taken out of the static cloud (the obstacle set, the memory and the
wavefront see only what stands still) and given to the dynamic window as a disc (on land)
or a ball (under water) of its size around the predicted centre, c + v t, which
:class:`~amphibious_planner.core.critics.PredictedClearanceCritic` tests each rollout
point against at that point's own time.
"""

from dataclasses import dataclass, field
import math
from typing import List, Optional, Tuple

import numpy as np
from scipy.spatial import cKDTree

from .obstacles import group_obstacles, voxel_reduce
from .parameters import spec_defaults, TRACKING_SPECS

#: Standard deviation of an object's centroid as measured, m (voxel means, partial views).
MEASUREMENT_STD = 0.03
#: Spectral density of the acceleration the constant-velocity model allows, m^2/s^3: the
#: speed of a walker or a drifting log wanders by about 0.01 m/s in a second.
ACCELERATION_NOISE = 1e-4
#: An object whose radius changed more than this share within ``confirm_s`` is not moving.
SIZE_CHANGE = 0.25
#: The shape test (:meth:`ObjectTracker._shape_moved`) of a track is done again this often, s.
SHAPE_CHECK_S = 0.5
#: How much better, m, an object's old points moved by its track must fit its points now
#: than unmoved for it to count as moving (a lidar's beams falling elsewhere on a static
#: surface move voxel means by about a centimetre).
MIN_GAIN = 0.005


@dataclass(frozen=True)
@spec_defaults(TRACKING_SPECS, 'tracking.')
class TrackingParams:
    """See :data:`parameters.TRACKING_SPECS`."""

    enabled: bool
    max_object_size: float
    min_speed: float
    max_speed: float
    confirm_s: float
    forget_s: float
    hold_s: float


@dataclass
class Track:
    """One followed object: a Kalman filter per axis over (position, velocity)."""

    ident: int
    x: np.ndarray               # (D, 2): position and velocity per axis
    p: np.ndarray               # (D, 2, 2): their covariance per axis
    radius: float
    born: float
    seen: float
    radii: List[Tuple[float, float]] = field(default_factory=list)    # (t, radius)
    shapes: List[Tuple[float, np.ndarray]] = field(default_factory=list)   # (t, voxel means)
    shape_checked: Optional[Tuple[float, bool]] = None     # (t, its points moved)

    @property
    def position(self) -> np.ndarray:
        return self.x[:, 0]

    @property
    def velocity(self) -> np.ndarray:
        return self.x[:, 1]

    @property
    def speed_std(self) -> float:
        """Return the standard deviation of the speed estimate, m/s."""
        return float(math.sqrt(max(float(self.p[:, 1, 1].max()), 0.0)))

    def predict(self, t: float) -> None:
        dt = t - self.seen
        if dt <= 0.0:
            return
        f = np.array([[1.0, dt], [0.0, 1.0]])
        q = ACCELERATION_NOISE * np.array([[dt ** 3 / 3.0, dt ** 2 / 2.0],
                                           [dt ** 2 / 2.0, dt]])
        self.x = self.x @ f.T
        self.p = f[None] @ self.p @ f.T[None] + q[None]

    def correct(self, z: np.ndarray, radius: float, t: float) -> None:
        r = MEASUREMENT_STD ** 2
        s = self.p[:, 0, 0] + r                                  # (D,)
        k = self.p[:, :, 0] / s[:, None]                          # (D, 2)
        innovation = z - self.x[:, 0]
        self.x = self.x + k * innovation[:, None]
        self.p = self.p - k[:, :, None] * self.p[:, 0:1, :]
        self.radius = radius
        self.seen = t
        self.radii.append((t, radius))


@dataclass(frozen=True)
class Movers:
    """
    The moving objects of one cycle, for the dynamic window.

    :param centres: (N, 3) where they are now (the planning frame), m.
    :param velocities: (N, 3) m/s (z 0 on land).
    :param radii: (N,) their size: the largest distance of a point from the centre, m.
    """

    centres: np.ndarray
    velocities: np.ndarray
    radii: np.ndarray
    stamp: float = 0.0          # when they were where ``centres`` says, s

    def __len__(self) -> int:
        return len(self.radii)

    def at(self, t: float) -> 'Movers':
        """Return them moved on to time ``t`` (a cycle after the cloud's)."""
        if not len(self) or t == self.stamp:
            return self
        return Movers(self.centres + (t - self.stamp) * self.velocities, self.velocities,
                      self.radii, t)


NO_MOVERS = Movers(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0))
#: Clouds the tracker remembers its answer for (a node plans on the last set built while
#: the newest cloud waits for its own).
RECENT_CLOUDS = 3


def round_fit(points: np.ndarray, largest: float) -> Tuple[np.ndarray, float]:
    """
    Return the centre and radius of an object seen from one side: (centre (D,), radius).

    A lidar sees the near arc of a post or a person, a sonar the near cap of a rock or a
    swimmer: the mean of those points lies well in front of the centre (two thirds of the
    radius for a half circle), and moves round the object as the robot does.  A circle
    (on land) or a sphere fitted to the points (least squares, Kasa's algebraic fit) gives
    the centre behind the surface; where the points do not bend enough for a fit (a flat
    face, a few points, or a radius above ``largest`` / 2 or below their own spread) the
    centre is their mean and the radius their largest distance from it.
    """
    centre = points.mean(axis=0)
    spread = float(np.sqrt(((points - centre) ** 2).sum(axis=1)).max())
    if len(points) < 2 * points.shape[1] + 1:
        return centre, spread
    rel = points - centre
    a = np.hstack([2.0 * rel, np.ones((len(rel), 1))])
    b = (rel * rel).sum(axis=1)
    sol, _, rank, _ = np.linalg.lstsq(a, b, rcond=None)
    if rank < a.shape[1]:
        return centre, spread
    c = sol[:-1]
    r2 = float(sol[-1] + c @ c)
    if r2 <= 0.0:
        return centre, spread
    radius = math.sqrt(r2)
    if radius > 0.5 * largest or radius < 0.5 * spread:
        return centre, spread
    return centre + c, radius


class ObjectTracker:
    """Tracks the small objects of the clouds (see the module docstring)."""

    def __init__(self, params: TrackingParams):
        self.params = params
        self.tracks: List[Track] = []
        self._next = 0
        self._recent: List[Tuple[object, np.ndarray, Movers]] = []

    def reset(self) -> None:
        """Forget every track (a clock jump, a new medium)."""
        self.tracks = []
        self._recent = []

    def split(self, cloud: np.ndarray, voxel: float, merge: float, planar: bool,
              height: float, t: float) -> Tuple[np.ndarray, Movers]:
        """
        Update the tracks with ``cloud``; return (the cloud without the movers, the movers).

        On land (``planar``) objects are grouped and followed in the horizontal (at
        ``height``).  The same cloud object again (a cycle without new data) returns the
        same answer, without updating: a track is corrected once per measurement.
        """
        for seen, static, movers in self._recent:
            if seen is cloud:
                return static, movers
        pts = np.asarray(cloud, dtype=float).reshape(-1, 3)
        dims = 2 if planar else 3
        if self.tracks and (t < max(tr.seen for tr in self.tracks) or
                            len(self.tracks[0].position) != dims):
            self.reset()            # the clock went back, or the medium changed
        objects, members = self._objects(pts, voxel, merge, dims, height)
        matched = self._associate(objects, t, dims)
        movers, moving_rows = self._movers(objects, members, matched, dims, height, t)
        # without movers the cloud itself (a set prepared from it is known by identity)
        static = cloud if not len(moving_rows) else np.delete(pts, moving_rows, axis=0)
        self._recent = [(cloud, static, movers)] + self._recent[:RECENT_CLOUDS - 1]
        return static, movers

    # ---------------------------------------------------------------- steps
    def _objects(self, pts: np.ndarray, voxel: float, merge: float, dims: int,
                 height: float):
        """Group the cloud; return ([(centre (D,), radius, voxel means)], [rows of each])."""
        finite = np.flatnonzero(np.isfinite(pts).all(axis=1))
        if not len(finite):
            return [], []
        sub = pts[finite].copy()
        if dims == 2:
            sub[:, 2] = height
        labels = group_obstacles(sub, merge)
        objects, members = [], []
        order = np.argsort(labels, kind='stable')
        cuts = np.flatnonzero(np.diff(labels[order])) + 1
        largest = self.params.max_object_size
        lo = np.minimum.reduceat(sub[order], np.r_[0, cuts], axis=0)
        hi = np.maximum.reduceat(sub[order], np.r_[0, cuts], axis=0)
        small = (hi - lo).max(axis=1) <= largest        # the rest is structure
        for rows, keep in zip(np.split(order, cuts), small):
            if not keep:
                continue
            means = voxel_reduce(sub[rows], voxel)[:, :dims]
            centre, radius = round_fit(means, self.params.max_object_size)
            radius += 0.5 * voxel
            if 2.0 * radius <= self.params.max_object_size:
                objects.append((centre, radius, means))
                members.append(finite[rows])
        return objects, members

    def _associate(self, objects, t: float, dims: int) -> List[Optional[Track]]:
        """Match objects to tracks (nearest first, gated); start tracks for the rest."""
        p = self.params
        for tr in self.tracks:
            tr.predict(t)
        self.tracks = [tr for tr in self.tracks if t - tr.seen <= p.forget_s]
        matched: List[Optional[Track]] = [None] * len(objects)
        if objects and self.tracks:
            # every object against every track at once; nearest pairs first within the gate
            centres = np.array([o[0] for o in objects])                    # (O, D)
            radii = np.array([o[1] for o in objects])
            where = np.array([tr.position for tr in self.tracks])           # (N, D)
            ages = np.array([max(t - tr.seen, 0.1) for tr in self.tracks])
            sizes = np.array([tr.radius for tr in self.tracks])
            d = np.sqrt(((centres[:, None, :] - where[None, :, :]) ** 2).sum(axis=2))
            gate = p.max_speed * ages[None, :] + \
                0.5 * np.maximum(radii[:, None], sizes[None, :])
            ii, jj = np.nonzero(d <= gate)
            used = set()
            for k in np.argsort(d[ii, jj], kind='stable'):
                i, j = int(ii[k]), int(jj[k])
                if matched[i] is None and j not in used:
                    matched[i] = self.tracks[j]
                    used.add(j)
        for i, (centre, radius, means) in enumerate(objects):
            tr = matched[i]
            if tr is None:
                x = np.zeros((dims, 2))
                x[:, 0] = centre
                cov = np.zeros((dims, 2, 2))
                cov[:, 0, 0] = MEASUREMENT_STD ** 2
                cov[:, 1, 1] = p.max_speed ** 2
                self.tracks.append(Track(self._next, x, cov, radius, t, t, [(t, radius)],
                                         [(t, means)]))
                self._next += 1
            else:
                tr.correct(centre, radius, t)
                tr.radii = [(s, r) for s, r in tr.radii if s >= t - p.confirm_s]
                tr.shapes = [(s, m) for s, m in tr.shapes if s >= t - 2.0 * p.confirm_s]
                tr.shapes.append((t, means))
        return matched

    def _movers(self, objects, members, matched, dims: int, height: float, t: float):
        """Return the matched tracks that move: (Movers, the cloud rows that are theirs)."""
        centres, velocities, radii, rows = [], [], [], []
        for (centre, radius, _), idx, tr in zip(objects, members, matched):
            if tr is None or not self._is_moving(tr, t):
                continue
            c = np.full(3, float(height))
            v = np.zeros(3)
            c[:dims] = tr.position
            v[:dims] = tr.velocity
            centres.append(c)
            velocities.append(v)
            radii.append(radius)
            rows.append(idx)
        if not centres:
            return NO_MOVERS, np.zeros(0, dtype=np.int64)
        return (Movers(np.array(centres), np.array(velocities), np.array(radii), t),
                np.concatenate(rows))

    def _is_moving(self, tr: Track, t: float) -> bool:
        p = self.params
        if t - tr.born < p.confirm_s:
            return False
        sizes = np.array([r for _, r in tr.radii])
        if len(sizes) and (sizes.max() - sizes.min()) > SIZE_CHANGE * max(sizes.max(), 1e-6):
            return False
        speed = float(np.linalg.norm(tr.velocity))
        if speed < p.min_speed or speed < 2.0 * tr.speed_std:
            return False
        if tr.shape_checked is None or t - tr.shape_checked[0] >= SHAPE_CHECK_S:
            tr.shape_checked = (t, self._shape_moved(tr, speed))
        return tr.shape_checked[1]

    def _shape_moved(self, tr: Track, speed: float) -> bool:
        """
        Tell whether the object's points moved as its track says, not only its centroid.

        A static object coming into view, or seen from another side, has a centroid that
        wanders while its surface stays where it was.  The points now are compared with
        those of at least ``confirm_s`` ago, as they were and moved by the track's
        velocity over the time between: the object moves when the moved ones fit better,
        the median distance from each point now to its nearest old one and from each old
        one to its nearest now both smaller.  A static surface fits itself best unmoved
        (the part of it seen both times); a moving one fits where it went.
        """
        t_now, now = tr.shapes[-1]
        old = [(s, m) for s, m in tr.shapes if s <= t_now - self.params.confirm_s + 1e-9]
        if not old or not len(now):
            return False
        t_old, then = old[0]
        shifted = then + tr.velocity[None, :] * (t_now - t_old)
        # both ways: what came into view meanwhile has no old point near, what left it no
        # new one; a static object's remaining part fits either way unmoved
        if not _fits_better(cKDTree(then).query(now)[0], cKDTree(shifted).query(now)[0]):
            return False
        tree_now = cKDTree(now)
        return _fits_better(tree_now.query(then)[0], tree_now.query(shifted)[0])


def _fits_better(still: np.ndarray, moved: np.ndarray) -> bool:
    """Tell whether nearest-point distances ``moved`` beat ``still`` by ``MIN_GAIN``."""
    return float(np.median(moved)) + MIN_GAIN < float(np.median(still))
