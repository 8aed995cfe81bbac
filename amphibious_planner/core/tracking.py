"""
Moving obstacles: objects tracked over cycles, their velocity estimated, their path predicted.

Each cycle the current cloud (before the memory adds to it), within reach of the robot, is
reduced to voxel means and grouped into objects as the obstacle set groups (connected
cells of ``apf.obstacle_merge_distance``), each placed by a circle or sphere fitted to
what is seen of it (:func:`round_fit`).  A group whose points bend but fit no circle or
sphere (:data:`FIT_RESIDUAL`) is two objects side by side, cut in two and each fitted
again (:func:`_split_pairs`), or, fitting none still, structure.  An object no wider than
``tracking.max_object_size`` is a candidate (a wall, a shore or a forest is structure).
Candidates are matched to tracks by their centroids, nearest first
within a gate (``tracking.max_speed`` over the time since the track was seen, or three
standard deviations of the predicted position if less, plus the object's size: a track
coasting out of view on a velocity it knows is not taken over by a speck beside its way),
and each track runs a constant-velocity Kalman filter per axis, smooth enough for a
walker's wandering speed; on land a moving track whose innovations keep one sign (a post
bouncing back) opens its filter for the new velocity (:data:`MANOEUVRE_SIGMAS`), which it
then takes within about a second instead of two and a half.  A track
is *moving* once it has been followed for ``tracking.confirm_s`` without its size changing
much, its speed is at least ``tracking.min_speed`` and twice its standard deviation, and
its points, not only its centroid, have moved: an object coming into view or seen from
another side has a centroid that wanders while its surface stays where it was
(:meth:`ObjectTracker._shape_moved`).  Once it has been moving for ``confirm_s`` it stays
moving on its speed alone: seen in part as the edge of a sonar's fan sweeps over it, its
size changes while it moves on as before.  A track unseen for ``tracking.forget_s`` is
dropped; one that was moving when last seen, and for ``confirm_s`` by then, coasts on,
predicted, for ``tracking.coast_s`` (a forward-looking sonar loses a swimmer that passes
beside it).  Under water the sonar's fan is narrow (:func:`_narrow_view`), so three rules
more: a coasting track whose predicted place is within reach of the robot coasts up to
``tracking.coast_near_s`` (what left the fan beside the fish is still near it, and comes
at its side unseen); a coasting track is predicted as a ball wider than the object by
:data:`COAST_SIGMAS` standard deviations of its predicted position (a velocity a little
off puts it tens of centimetres off after seconds); and a confirmed mover seen at less
than :data:`PARTIAL_SIZE` of its size (the fan's edge sweeping over it) is seen but not
measured, so its velocity does not run off with the part still in view.

A moving object stays in the cloud (the obstacle set, the memory and the wavefront keep
it where it was seen, free-space clearing forgets where it has left) and is given to the
dynamic window as well, as a disc (on land) or a ball (under water) of its size around
the predicted centre, c + v t, which
:class:`~amphibious_planner.core.critics.PredictedClearanceCritic` tests each rollout
point against at that point's own time: the robot keeps clear of where it is and of where
it will be.  (Left to the prediction alone, a mover would be a hole in the wavefront, the
robot would wait beside it in reach of any change of its course, and a static object taken
for a mover for a moment would vanish.)
"""

from collections import deque
from dataclasses import dataclass
import math
from operator import itemgetter
from typing import Deque, List, Optional, Tuple

import numpy as np
from scipy.spatial import cKDTree

from .jit import COMPILED
from .obstacles import group_obstacles, voxel_means
from .parameters import spec_defaults, TRACKING_SPECS
from .tracking_kernels import candidates, correct_tracks, match_nearest, predict_tracks

#: Standard deviation of an object's centroid as measured, m (voxel means, partial views).
MEASUREMENT_STD = 0.03
#: Spectral density of the acceleration the constant-velocity model allows, m^2/s^3: the
#: speed of a walker or a drifting log wanders by about 0.01 m/s in a second.
ACCELERATION_NOISE = 1e-4
#: A moving track's innovations, in standard deviations, are averaged per axis with this
#: weight on the newest (an exponential mean): a turn or a reversal shows as a run of
#: innovations of one sign long before one alone leaves its spread.
MANOEUVRE_WEIGHT = 0.3
#: The mean detects a manoeuvre beyond this many of its own standard deviations
#: (sqrt(w / (2 - w)) of white innovations).
MANOEUVRE_SIGMAS = 3.0
#: On a manoeuvre the velocity's standard deviation is raised to at least this, m/s, so
#: the filter takes the new velocity within about a second instead of two and a half.
MANOEUVRE_SPEED_STD = 0.03
#: A track is matched only to objects within this many standard deviations of its
#: predicted position (and the fastest object's way since it was seen), plus their size.
GATE_SIGMAS = 3.0
#: An object whose radius changed more than this share within ``confirm_s`` is not moving.
SIZE_CHANGE = 0.25
#: A confirmed mover seen at less than this share of its size is seen in part (at the
#: edge of the view): its track is not corrected with it.
PARTIAL_SIZE = 0.8
#: A coasting track is predicted as a disc or ball this many standard deviations of its
#: predicted position wider than the object.
COAST_SIGMAS = 2.0
#: The shape test (:meth:`ObjectTracker._shape_moved`) of a track is done again this often, s.
SHAPE_CHECK_S = 0.5
#: A track keeps its object's points for the shape test this often, s.
SHAPE_KEEP_S = 0.2
#: An object is tracked only if it fills at least this many voxels: one or two voxels
#: are stray returns (sonar speckle, the rim of the bottom) that hop between cycles and,
#: matched to one another, look fast.
MIN_VOXELS = 3
#: An object whose points lie farther than this (RMS) from the circle or sphere fitted to
#: them is not one round object: two side by side (cut in two, each fitted again), or
#: structure.  The near side of a post seen by the lidar fits within 1 cm, a sonar's cap
#: of a ball within 2 cm; two posts 0.25 m apart in one group 2-14 cm.
FIT_RESIDUAL = 0.025
#: How much better, m, an object's old points moved by its track must fit its points now
#: than unmoved for it to count as moving (a lidar's beams falling elsewhere on a static
#: surface move voxel means by about a centimetre).
MIN_GAIN = 0.005


@dataclass(frozen=True)
@spec_defaults(TRACKING_SPECS, 'tracking.')
class TrackingParams:
    """See :data:`parameters.TRACKING_SPECS`."""

    enabled: bool
    on_land: bool
    max_object_size: float
    min_speed: float
    max_speed: float
    confirm_s: float
    forget_s: float
    coast_s: float
    coast_near_s: float
    hold_s: float
    hold_distance: float
    evade_s: float
    evade_weight: float

    def active(self, medium: str) -> bool:
        """Tell whether objects are tracked in ``medium`` ('land' or 'water')."""
        return self.enabled and (medium == 'water' or (medium == 'land' and self.on_land))


@dataclass(frozen=True)
class Track:
    """One followed object as it stands after the last update (read-only)."""

    ident: int
    position: np.ndarray        # (D,) m
    velocity: np.ndarray        # (D,) m/s
    radius: float
    born: float
    seen: float
    speed_std: float            # the standard deviation of the speed estimate, m/s


@dataclass
class _History:
    """What a track's moving test looks back on (:meth:`ObjectTracker._is_moving`)."""

    radii: Deque[Tuple[float, float]]                   # (t, radius)
    shapes: Deque[Tuple[float, np.ndarray]]             # (t, voxel means), oldest first
    shape_checked: Optional[Tuple[float, bool]] = None  # (t, its points moved)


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
    centres, radii, _ = round_fits(np.asarray(points, dtype=float), np.zeros(1, np.int64),
                                   largest)
    return centres[0], float(radii[0])


#: A fit's scatter matrix S with det(S) below this share of trace(S)^D is flat (collinear
#: or coplanar points; about its smallest over its largest eigenvalue): no circle or
#: sphere is fitted to it.
FLAT = 1e-9


def round_fits(points: np.ndarray, starts: np.ndarray,
               largest: float) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    :func:`round_fit` of many objects at once: (centres (G, D), radii (G,), bent (G,)).

    ``bent``: the points bend (neither flat nor too few): a circle or sphere was tried.

    :param points: (M, D), the objects' points one after the other.
    :param starts: (G,) where each object's points begin in ``points`` (increasing).
    Kasa's fit on the points p centred on their mean (so that they sum to 0) is
    S c = sum(p |p|^2) / 2 and r^2 = |c|^2 + sum(|p|^2) / n, with S the scatter matrix
    sum(p p^T): a D x D solve per object, all of them together.
    """
    dims = points.shape[1]
    n = np.diff(np.append(starts, len(points)))
    mean = np.add.reduceat(points, starts, axis=0) / n[:, None]
    rel = points - np.repeat(mean, n, axis=0)
    q = (rel * rel).sum(axis=1)
    spread = np.sqrt(np.maximum.reduceat(q, starts))
    scatter = np.add.reduceat(rel[:, :, None] * rel[:, None, :], starts, axis=0)  # (G, D, D)
    trace = np.trace(scatter, axis1=1, axis2=2)
    if dims == 2:
        det = scatter[:, 0, 0] * scatter[:, 1, 1] - scatter[:, 0, 1] ** 2
    else:
        det = np.linalg.det(scatter)
    fit = (n >= 2 * dims + 1) & (det > FLAT * trace ** dims) & (trace > 0.0)
    centres, radii = mean.copy(), spread.copy()
    if fit.any():
        rhs = 0.5 * np.add.reduceat(rel * q[:, None], starts, axis=0)[fit]
        c = np.linalg.solve(scatter[fit], rhs[:, :, None])[:, :, 0]
        r2 = (c * c).sum(axis=1) + np.add.reduceat(q, starts)[fit] / n[fit]
        radius = np.sqrt(r2)
        ok = (radius <= 0.5 * largest) & (radius >= 0.5 * spread[fit])
        rows = np.flatnonzero(fit)[ok]
        centres[rows] += c[ok]
        radii[rows] = radius[ok]
    return centres, radii, fit


def fit_residuals(points: np.ndarray, starts: np.ndarray, centres: np.ndarray,
                  radii: np.ndarray) -> np.ndarray:
    """
    Return how far, RMS, each object's points lie from its circle or sphere, (G,) m.

    Arguments as :func:`round_fits` and what it returned.
    """
    n = np.diff(np.append(starts, len(points)))
    gap = points - np.repeat(centres, n, axis=0)
    d = np.sqrt((gap * gap).sum(axis=1)) - np.repeat(radii, n)
    return np.sqrt(np.add.reduceat(d * d, starts) / n)


def _fitted_groups(means: np.ndarray, labels: np.ndarray, dims: int, largest: float):
    """
    Sort the voxel means by group and fit each that may be tracked.

    :return: (order, starts, ends, centres, radii, extent, bad): ``means[order]`` has
        each group's means together, from ``starts`` to ``ends``; ``extent`` its largest
        side, m; ``bad`` it bends but fits no circle or sphere (:data:`FIT_RESIDUAL`).
        Only groups within ``largest`` and of :data:`MIN_VOXELS` are fitted (the walls
        and rock faces, most of the points, are structure anyway): the others' centre and
        radius are NaN, and they are not ``bad``.
    """
    order = np.argsort(labels, kind='stable')
    cuts = np.flatnonzero(np.diff(labels[order])) + 1
    starts, ends = np.append(0, cuts), np.append(cuts, len(order))
    ordered = means[order]
    extent = (np.maximum.reduceat(ordered, starts, axis=0) -
              np.minimum.reduceat(ordered, starts, axis=0)).max(axis=1)
    n = ends - starts
    fitted = (extent <= largest) & (n >= MIN_VOXELS)
    centres = np.full((len(starts), dims), np.nan)
    radii = np.full(len(starts), np.nan)
    bad = np.zeros(len(starts), dtype=bool)
    if fitted.any():
        flat = ordered[np.repeat(fitted, n), :dims]
        first = np.append(0, np.cumsum(n[fitted])[:-1])
        c, r, bent = round_fits(flat, first, largest)
        centres[fitted], radii[fitted] = c, r
        # what bends but is not round: two objects in one group, or structure
        bad[fitted] = bent & (fit_residuals(flat, first, c, r) > FIT_RESIDUAL)
    return order, starts, ends, centres, radii, extent, bad


#: Rounds of :func:`_split_pairs`'s two-means, at most (it stops once the halves hold).
SPLIT_ROUNDS = 5


def _split_pairs(p: np.ndarray, n: np.ndarray) -> np.ndarray:
    """
    Cut groups in two (two-means on each one's points); return each point's half, 0..2G-1.

    :param p: (M, D) the groups' points one group after the other.
    :param n: (G,) how many points each group has.
    The two seeds are the point farthest from the group's mean and the point farthest
    from that one: the near arcs of two posts, or two swimmers' caps, side by side.  All
    the groups at once (segment sums over their points).  Group g's halves are 2g, 2g + 1.
    """
    first = np.append(0, np.cumsum(n)[:-1])         # each group's start among the points
    gid = np.repeat(np.arange(len(n)), n)
    total = np.add.reduceat(p, first, axis=0)
    a = p[_farthest(p, total / n[:, None], gid, first)]
    b = p[_farthest(p, a, gid, first)]
    second = None
    for _ in range(SPLIT_ROUNDS):
        before = second
        second = ((p - b[gid]) ** 2).sum(axis=1) < ((p - a[gid]) ** 2).sum(axis=1)
        if before is not None and np.array_equal(before, second):
            break                                   # the halves hold: so would the seeds
        m = np.add.reduceat(second.astype(float), first)
        both = (m > 0) & (m < n)                    # else the seeds stay (no split)
        in_b = np.add.reduceat(p * second[:, None], first, axis=0)
        b = np.where(both[:, None], in_b / np.maximum(m, 1.0)[:, None], b)
        a = np.where(both[:, None], (total - in_b) / np.maximum(n - m, 1.0)[:, None], a)
    return 2 * gid + second


def _farthest(p: np.ndarray, centre: np.ndarray, gid: np.ndarray,
              first: np.ndarray) -> np.ndarray:
    """Return the row of each group's point farthest from its ``centre`` (G, D)."""
    d = ((p - centre[gid]) ** 2).sum(axis=1)
    return np.lexsort((-d, gid))[first]


def _candidates(sub: np.ndarray, voxel: float, merge: float, dims: int,
                largest: float) -> '_Objects':
    """
    Return the candidate objects of finite points, in numpy (:mod:`tracking_kernels`).

    The reference form of :func:`~amphibious_planner.core.tracking_kernels.candidates`,
    and what runs where numba does not import.
    """
    means, _ = voxel_means(sub, voxel)
    labels = group_obstacles(means, merge)
    order, starts, ends, centres, radii, extent, bad = _fitted_groups(means, labels, dims,
                                                                      largest)
    split = bad & (ends - starts >= 2 * MIN_VOXELS)
    if split.any():
        # two objects side by side (a post passing another) in one group: cut in two,
        # the halves fitted again, the other groups as they were
        n = ends - starts
        members = order[np.repeat(split, n)]
        halves = _split_pairs(means[members, :dims], n[split])
        o2, s2, e2, c2, r2, x2, b2 = _fitted_groups(means[members], halves, dims,
                                                    largest)
        kept = ~split
        order = np.concatenate([order[np.repeat(kept, n)], members[o2]])
        ends = np.cumsum(np.concatenate([n[kept], e2 - s2]))
        starts = np.append(0, ends[:-1])
        centres = np.concatenate([centres[kept], c2])
        radii = np.concatenate([radii[kept], r2])
        extent = np.concatenate([extent[kept], x2])
        bad = np.concatenate([bad[kept], b2])
    ordered = means[order]
    radii += 0.5 * voxel
    # the rest is structure, or too little to tell (a stray return, a speck of bottom)
    keep = np.flatnonzero((extent <= largest) & (2.0 * radii <= largest) &
                          (ends - starts >= MIN_VOXELS) & ~bad)
    return _Objects(centres[keep], radii[keep],
                    [ordered[starts[g]:ends[g], :dims] for g in keep])


def _match_nearest(centres: np.ndarray, radii: np.ndarray, tracks: np.ndarray,
                   reach: np.ndarray, track_radii: np.ndarray) -> np.ndarray:
    """:func:`~amphibious_planner.core.tracking_kernels.match_nearest` in numpy."""
    d = np.sqrt(((centres[:, None, :] - tracks[None, :, :]) ** 2).sum(axis=2))
    gate = reach[None, :] + 0.5 * np.maximum(radii[:, None], track_radii[None, :])
    ii, jj = np.nonzero(d <= gate)
    first = np.argsort(d[ii, jj], kind='stable')
    matched = np.full(len(centres), -1, dtype=np.int64)
    used = set()
    for i, j in zip(ii[first].tolist(), jj[first].tolist()):
        if matched[i] < 0 and j not in used:
            matched[i] = j
            used.add(j)
    return matched


@dataclass(frozen=True)
class _Objects:
    """The candidate objects of one cloud (:meth:`ObjectTracker._objects`)."""

    centres: np.ndarray         # (O, D)
    radii: np.ndarray           # (O,)
    means: List[np.ndarray]     # O x (n, D): each one's voxel means

    def __len__(self) -> int:
        return len(self.radii)


class ObjectTracker:
    """
    Tracks the small objects of the clouds (see the module docstring).

    The tracks are held as arrays (one row each, a Kalman filter per axis over position
    and velocity, its covariance as the three entries p00, p01, p11) so that a cycle costs
    a fixed number of numpy calls whatever the number of objects; only the moving test of
    the few tracks fast enough to be moving looks at their history one by one.
    """

    def __init__(self, params: TrackingParams):
        self.params = params
        #: Find the objects with the compiled kernels (:mod:`tracking_kernels`), or in
        #: numpy (:func:`_candidates`, where numba does not import).
        self.compiled = COMPILED
        self._next = 0
        self.reset()

    def reset(self, dims: int = 0) -> None:
        """Forget every track (a clock jump, a new medium); tracks to come have ``dims``."""
        self._recent: List[Tuple[object, Movers]] = []
        self._dims = dims
        self.ids = np.zeros(0, dtype=np.int64)
        self.x = np.zeros((0, dims))            # position
        self.v = np.zeros((0, dims))            # velocity
        self.p00 = np.zeros((0, dims))
        self.p01 = np.zeros((0, dims))
        self.p11 = np.zeros((0, dims))
        self.drift = np.zeros((0, dims))        # the innovations' mean (MANOEUVRE_WEIGHT)
        self.turned = np.zeros(0)               # when it last manoeuvred (-inf: never)
        self.radius = np.zeros(0)
        self.born = np.zeros(0)
        self.seen = np.zeros(0)
        self.stamp = np.zeros(0)                # the time x and v are for
        # since when it has moved (as last seen), NaN: it did not move when last seen
        self.moving_since = np.zeros(0)
        self.history: List[_History] = []

    @property
    def tracks(self) -> List[Track]:
        """Return the tracks as they stand (read-only copies)."""
        std = np.sqrt(np.maximum(self.p11.max(axis=1), 0.0)) if len(self.ids) else []
        return [Track(int(self.ids[i]), self.x[i].copy(), self.v[i].copy(),
                      float(self.radius[i]), float(self.born[i]), float(self.seen[i]),
                      float(std[i])) for i in range(len(self.ids))]

    def track(self, cloud: np.ndarray, voxel: float, merge: float, planar: bool,
              centre, t: float, reach: float = math.inf) -> Movers:
        """
        Update the tracks with ``cloud``; return the moving objects.

        :param centre: the robot's position (3,), or on land its height alone: objects are
            looked for within ``reach`` of it (in the horizontal on land).
        On land (``planar``) objects are grouped and followed in the horizontal, at the
        robot's height.  The same cloud object again (a cycle without new data) returns the
        same answer, without updating: a track is corrected once per measurement.
        """
        centre = np.atleast_1d(np.asarray(centre, dtype=float))
        height = float(centre[-1])
        for seen, movers in self._recent:
            if seen is cloud:
                return movers
        pts = np.asarray(cloud, dtype=float).reshape(-1, 3)
        dims = 2 if planar else 3
        if dims != self._dims or (len(self.ids) and t < float(self.seen.max())):
            self.reset(dims)            # the clock went back, or the medium changed
        where = centre if len(centre) == 3 else None
        objects = self._objects(pts, voxel, merge, dims, height, where, reach)
        matched = self._associate(objects, t, dims, where, reach)
        moving = self._moving(matched, objects.means, t)
        since = self.moving_since[matched]
        self.moving_since[matched] = np.where(moving, np.where(np.isnan(since), t, since),
                                              np.nan)
        # moving tracks not seen now (out of the sensor's view, hidden) coast on
        coasting = np.ones(len(self.ids), dtype=bool)
        coasting[matched] = False
        coasting = np.flatnonzero(coasting & self._coasts())
        j = np.concatenate([matched[moving], coasting]).astype(np.int64)
        movers = NO_MOVERS
        if len(j):
            centres = np.full((len(j), 3), float(height))
            velocities = np.zeros((len(j), 3))
            centres[:, :dims] = self.x[j]
            velocities[:, :dims] = self.v[j]
            # seen in part, an object is as large as it was; unseen, as large as where it
            # may be by now
            seen_radii = np.maximum(objects.radii[moving], self.radius[matched[moving]])
            spread = np.sqrt(np.maximum(self.p00[coasting].max(axis=1, initial=0.0), 0.0))
            sigmas = COAST_SIGMAS if _narrow_view(dims) else 0.0
            movers = Movers(centres, velocities, np.concatenate([
                seen_radii, self.radius[coasting] + sigmas * spread]), t)
        self._recent = [(cloud, movers)] + self._recent[:RECENT_CLOUDS - 1]
        return movers

    # ---------------------------------------------------------------- steps
    def _objects(self, pts: np.ndarray, voxel: float, merge: float, dims: int,
                 height: float, centre: Optional[np.ndarray], reach: float) -> _Objects:
        """
        Group the cloud's voxel means into objects; keep those small enough to track.

        The cloud (within ``reach`` of ``centre``, if given) is reduced to voxel means once;
        the means are grouped as the obstacle set groups (cells of ``merge``) and fitted
        (:func:`round_fits`): compiled (:mod:`tracking_kernels`), or in numpy
        (:func:`_candidates`).
        """
        largest = self.params.max_object_size
        if self.compiled:
            where = np.full(3, height) if centre is None else np.array(centre, dtype=float)
            where[2] = height if dims == 2 else where[2]     # land: at the robot's height
            return _Objects(*candidates(pts, where, reach if centre is not None else math.inf,
                                        voxel, merge, dims, largest, MIN_VOXELS,
                                        FIT_RESIDUAL, FLAT, SPLIT_ROUNDS))
        near = np.isfinite(pts).all(axis=1)
        if centre is not None and math.isfinite(reach):
            g = pts[:, :dims] - centre[None, :dims]
            with np.errstate(invalid='ignore'):
                near &= (g * g).sum(axis=1) <= reach * reach
        finite = np.flatnonzero(near)
        if not len(finite):
            return _Objects(np.zeros((0, dims)), np.zeros(0), [])
        sub = pts[finite]
        if dims == 2:
            sub = sub.copy()
            sub[:, 2] = height
        return _candidates(sub, voxel, merge, dims, largest)

    def _coasts(self) -> np.ndarray:
        """
        Tell which tracks coast on when unseen, (T,) bool: those moving when last seen.

        And moving for ``confirm_s`` by then: a track that turned moving on its last
        sighting (the edge of a rock the fan swept off, seen for a moment) is not
        predicted on for ``coast_s`` without a look at it.
        """
        return self._confirmed(self.moving_since, self.seen)

    def _confirmed(self, since: np.ndarray, at) -> np.ndarray:
        """Tell whether tracks moving since ``since`` (NaN: not) moved ``confirm_s`` by ``at``."""
        return at - since >= self.params.confirm_s - 1e-9          # NaN: False

    def _predict(self, t: float) -> None:
        """Move every track's filter on to ``t`` (constant velocity)."""
        if self.compiled:
            predict_tracks(self.x, self.v, self.p00, self.p01, self.p11, self.stamp, float(t),
                           ACCELERATION_NOISE)
            return
        dt = np.maximum(t - self.stamp, 0.0)[:, None]
        q = ACCELERATION_NOISE
        self.x = self.x + dt * self.v
        self.p00 = self.p00 + 2.0 * dt * self.p01 + dt * dt * self.p11 + q * dt ** 3 / 3.0
        self.p01 = self.p01 + dt * self.p11 + q * dt * dt / 2.0
        self.p11 = self.p11 + q * dt
        self.stamp = np.maximum(self.stamp, t)

    def _correct(self, j: np.ndarray, innovation: np.ndarray, s: np.ndarray) -> None:
        """Correct the tracks ``j`` by their ``innovation`` (variance ``s``), in numpy."""
        k0, k1 = self.p00[j] / s, self.p01[j] / s
        self.x[j] += k0 * innovation
        self.v[j] += k1 * innovation
        self.p11[j] -= k1 * self.p01[j]
        self.p01[j] -= k0 * self.p01[j]
        self.p00[j] -= k0 * self.p00[j]

    def _keep(self, rows: np.ndarray) -> None:
        """Keep only the tracks ``rows`` (an index array), in that order."""
        for name in ('ids', 'x', 'v', 'p00', 'p01', 'p11', 'drift', 'turned', 'radius',
                     'born', 'seen', 'stamp', 'moving_since'):
            setattr(self, name, getattr(self, name)[rows])
        self.history = [self.history[i] for i in rows]

    def _associate(self, objects: _Objects, t: float, dims: int,
                   centre: Optional[np.ndarray] = None, reach: float = math.inf) -> np.ndarray:
        """
        Match objects to tracks (nearest first, gated), correct those, start tracks for the rest.

        Tracks unseen too long go first: after ``forget_s``, or for a coasting one after
        ``coast_s``, or under water (:func:`_narrow_view`) ``coast_near_s`` while its
        predicted place is within ``reach`` of ``centre`` (the robot's position; None:
        anywhere).

        :return: (O,) each object's track row.
        """
        p = self.params
        self._predict(t)
        unseen = t - self.seen
        coasts = self._coasts()
        kept = (unseen <= p.forget_s) | (coasts & (unseen <= p.coast_s))
        if _narrow_view(dims) and p.coast_near_s > p.coast_s and len(self.ids):
            near = np.ones(len(self.ids), dtype=bool)
            if centre is not None and math.isfinite(reach):
                g = self.x - centre[None, :dims]
                near = (g * g).sum(axis=1) <= reach * reach
            kept |= coasts & near & (unseen <= p.coast_near_s)
        alive = np.flatnonzero(kept)
        if len(alive) < len(self.ids):
            self._keep(alive)
        matched = np.full(len(objects), -1, dtype=np.int64)
        if len(objects) and len(self.ids):
            # every object against every track; nearest pairs first within the gate:
            # within the way the fastest object goes in the time unseen, and within
            # GATE_SIGMAS of the predicted position's spread: a track that knows its
            # velocity is not taken over by a speck beside where it should be
            sigma = np.sqrt(self.p00.max(axis=1) + MEASUREMENT_STD ** 2)
            reach = np.minimum(p.max_speed * np.maximum(t - self.seen, 0.1),
                               GATE_SIGMAS * sigma)
            if self.compiled:
                matched = match_nearest(np.ascontiguousarray(objects.centres, dtype=float),
                                        np.asarray(objects.radii, dtype=float), self.x,
                                        np.asarray(reach, dtype=float), self.radius)
            else:
                matched = _match_nearest(objects.centres, objects.radii, self.x, reach,
                                         self.radius)
        hit = np.flatnonzero(matched >= 0)
        if len(hit):
            # a confirmed mover seen smaller than it was (the edge of the view sweeps over
            # it, its centroid runs off with the edge) is seen but not measured: it moves
            # on as predicted
            j = matched[hit]
            held = np.flatnonzero(self._confirmed(self.moving_since[j], t)) \
                if _narrow_view(dims) else np.zeros(0, dtype=np.int64)
            if len(held):
                full = np.array([max(map(itemgetter(1), self.history[row].radii))
                                 for row in j[held].tolist()])
                partial = held[objects.radii[hit[held]] < PARTIAL_SIZE * full]
                self.seen[j[partial]] = t
                measured = np.ones(len(hit), dtype=bool)
                measured[partial] = False
                hit = hit[measured]
        if len(hit):
            j = matched[hit]
            r = MEASUREMENT_STD ** 2
            s = self.p00[j] + r
            innovation = objects.centres[hit] - self.x[j]
            if dims == 2:
                self._manoeuvres(j, innovation / np.sqrt(s), t)
            if self.compiled:
                correct_tracks(j, objects.centres[hit], r, self.x, self.v, self.p00, self.p01,
                               self.p11)
            else:
                self._correct(j, innovation, s)
            self.radius[j] = objects.radii[hit]
            self.seen[j] = t
            old_radii, old_shapes = t - p.confirm_s, t - 2.0 * p.confirm_s
            for i, row, radius in zip(hit.tolist(), j.tolist(), objects.radii[hit].tolist()):
                h = self.history[row]
                while h.radii and h.radii[0][0] < old_radii:
                    h.radii.popleft()
                h.radii.append((t, radius))
                if t - h.shapes[-1][0] >= SHAPE_KEEP_S - 1e-9:
                    while h.shapes and h.shapes[0][0] < old_shapes:
                        h.shapes.popleft()
                    h.shapes.append((t, objects.means[i]))
        new = np.flatnonzero(matched < 0)
        if len(new):
            n, first = len(new), len(self.ids)
            self.ids = np.concatenate([self.ids, self._next + np.arange(n)])
            self._next += n
            self.x = np.concatenate([self.x, objects.centres[new]])
            self.v = np.concatenate([self.v, np.zeros((n, dims))])
            self.p00 = np.concatenate([self.p00, np.full((n, dims), MEASUREMENT_STD ** 2)])
            self.p01 = np.concatenate([self.p01, np.zeros((n, dims))])
            self.p11 = np.concatenate([self.p11, np.full((n, dims), p.max_speed ** 2)])
            self.drift = np.concatenate([self.drift, np.zeros((n, dims))])
            self.turned = np.append(self.turned, np.full(n, -np.inf))
            self.radius = np.concatenate([self.radius, objects.radii[new]])
            self.born = np.append(self.born, np.full(n, t))
            self.seen = np.append(self.seen, np.full(n, t))
            self.stamp = np.append(self.stamp, np.full(n, t))
            self.moving_since = np.append(self.moving_since, np.full(n, np.nan))
            self.history += [_History(deque([(t, float(objects.radii[i]))]),
                                      deque([(t, objects.means[i])])) for i in new]
            matched[new] = first + np.arange(n)
        return matched

    def _manoeuvres(self, j: np.ndarray, normalised: np.ndarray, t: float) -> None:
        """
        Open the filters of the moving tracks among ``j`` that manoeuvre (on land).

        A constant-velocity filter as smooth as a walker's speed needs follows a post
        that bounces back two seconds and more late.  Each moving track's innovations over
        their spread (``normalised``, (len(j), D)) are averaged per axis
        (:data:`MANOEUVRE_WEIGHT`); where the mean leaves :data:`MANOEUVRE_SIGMAS` of its
        own spread the velocity's variance is raised to :data:`MANOEUVRE_SPEED_STD`
        squared, so the next corrections take the new velocity, and the mean starts
        again.  Tracks not moving are left alone: a static object is not given a velocity
        to find.  Not under water (the caller's choice): the sonar's cap of a swimmer
        grows and shrinks with the fan's edge, its centroid running with it, and with
        the test there too the ``moving`` family lost two water worlds more.
        """
        w = MANOEUVRE_WEIGHT
        moving = ~np.isnan(self.moving_since[j])[:, None]
        drift = np.where(moving, (1.0 - w) * self.drift[j] + w * normalised, 0.0)
        turn = moving & (np.abs(drift) > MANOEUVRE_SIGMAS * math.sqrt(w / (2.0 - w)))
        self.drift[j] = np.where(turn, 0.0, drift)
        if turn.any():
            rows, axes = np.nonzero(turn)
            self.p11[j[rows], axes] = np.maximum(self.p11[j[rows], axes],
                                                 MANOEUVRE_SPEED_STD ** 2)
            self.turned[j[rows]] = t

    def _moving(self, matched: np.ndarray, means: List[np.ndarray], t: float) -> np.ndarray:
        """
        Tell which of the objects (their track rows ``matched``) move: (O,) bool.

        A track followed for ``confirm_s`` whose speed is at least ``min_speed`` and twice
        its standard deviation is a candidate; a candidate moves when its size held and its
        points moved (:meth:`_is_moving`), or when it has been moving for ``confirm_s``.
        One that manoeuvred within ``confirm_s`` needs its speed to be ``min_speed`` only:
        the spread its filter was opened to is no sign that it stopped.
        """
        p = self.params
        speed = np.sqrt((self.v[matched] ** 2).sum(axis=1))
        std = np.sqrt(np.maximum(self.p11[matched].max(axis=1, initial=0.0), 0.0))
        turning = t - self.turned[matched] <= p.confirm_s
        moving = (t - self.born[matched] >= p.confirm_s) & (speed >= p.min_speed) & \
            ((speed >= 2.0 * std) | turning)
        # a track confirmed moving stays so on its velocity alone (seen in part, at the
        # edge of the view, its size changes)
        held = self._confirmed(self.moving_since[matched], t)
        for i in np.flatnonzero(moving & ~held):
            moving[i] = self._is_moving(int(matched[i]), t, means[i])
        return moving

    def _is_moving(self, j: int, t: float, now: np.ndarray) -> bool:
        """
        Tell whether the candidate track row ``j`` kept its size and its points moved.

        :param now: the voxel means of its object in this cloud.
        """
        h = self.history[j]
        sizes = [r for _, r in h.radii]
        if sizes and (max(sizes) - min(sizes)) > SIZE_CHANGE * max(max(sizes), 1e-6):
            return False
        if h.shape_checked is None or t - h.shape_checked[0] >= SHAPE_CHECK_S:
            h.shape_checked = (t, self._shape_moved(h, now, t, self.v[j]))
        return h.shape_checked[1]

    def _shape_moved(self, h: _History, now: np.ndarray, t_now: float,
                     velocity: np.ndarray) -> bool:
        """
        Tell whether the object's points moved as its track says, not only its centroid.

        A static object coming into view, or seen from another side, has a centroid that
        wanders while its surface stays where it was.  The points ``now`` are compared
        with those of at least ``confirm_s`` ago, as they were and moved by the track's
        velocity over the time between: the object moves when the moved ones fit better,
        the median distance from each point now to its nearest old one and from each old
        one to its nearest now both smaller.  A static surface fits itself best unmoved
        (the part of it seen both times); a moving one fits where it went.
        """
        t_old, then = h.shapes[0]                       # the oldest kept
        if t_old > t_now - self.params.confirm_s + 1e-9 or not len(now):
            return False
        shift = velocity * (t_now - t_old)
        # both ways: what came into view meanwhile has no old point near, what left it no
        # new one; a static object's remaining part fits either way unmoved.  The old
        # points moved by the shift are the old tree asked at now - shift.
        n = len(now)
        d = cKDTree(then).query(np.concatenate([now, now - shift[None, :]]))[0]
        if not _fits_better(d[:n], d[n:]):
            return False
        d = cKDTree(now).query(np.concatenate([then, then + shift[None, :]]))[0]
        return _fits_better(d[:len(then)], d[len(then):])


def _narrow_view(dims: int) -> bool:
    """
    Tell whether tracks of ``dims`` come from a narrow view: under water (3-D).

    A forward sonar's fan (120 x 30 deg) loses an object that passes beside, above or
    below the robot while it is still near, and sweeps over it as it leaves; a lidar's
    270 deg plane loses only what is behind.  In a narrow view a track near the robot
    coasts longer (``coast_near_s``), is predicted as wide as its spread, and is not
    corrected with an object seen in part (:data:`PARTIAL_SIZE`).
    """
    return dims == 3


def _fits_better(still: np.ndarray, moved: np.ndarray) -> bool:
    """Tell whether nearest-point distances ``moved`` beat ``still`` by ``MIN_GAIN`` (medians)."""
    n = len(still)
    both = np.sort(np.stack([still, moved]), axis=1)
    median = 0.5 * (both[:, (n - 1) // 2] + both[:, n // 2])
    return float(median[1]) + MIN_GAIN < float(median[0])
