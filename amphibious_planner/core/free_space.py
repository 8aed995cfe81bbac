"""
Free space in raw sensor data: what a scan or a ping saw through, to clear the memory.

The obstacle memory (:class:`~amphibious_planner.core.navigation_field.ObstacleMemory`)
keeps what the sensors saw for ``guide.memory_s``, so a wall the robot turned away from
still counts.  An obstacle that moves leaves its old cells there, and its track would
become a wall.  A beam that passes a remembered point and returns from beyond it (or does
not return within its range) shows that the point is gone, the way a costmap clears its
cells by ray tracing: :func:`seen_through` tells which points are so seen through.

Each beam is a ray from the sensor's origin to its end (its return, or the range limit
for a beam with no return).  A remembered point at distance r is *on* a beam when its
angle from the beam's direction is within the pattern's covering angle (0.6 times the
angle to each beam's fourth-nearest neighbour, median over the beams: 1.2 steps of a
planar fan, and for a grid of steps a < b 1.2 b, which covers the half diagonal
sqrt(a^2 + b^2) / 2 between four beams) or within half a memory cell of the ray.  It is
seen through when every beam it is on ends more than ``margin`` beyond it: a return at it
is the point itself, seen again, and a beam that ends in front of it marks the rim of
something nearer, which a beam just beside may graze past (the top of a rock seen over
from the side) without the point being gone.

On land the memory holds flattened points and the lidar's plane may tilt with the robot:
a beam counts only where it runs within ``band`` of the robot's height (a scan pitched up
on a slope passes over what the memory holds).  Under water the test is in 3-D.
"""

import math
from typing import Optional

import numpy as np
from scipy.spatial import cKDTree

#: Beams a point is tested against: its nearest ones by direction.
CANDIDATE_BEAMS = 6
#: The covering angle over the angle to a beam's fourth-nearest neighbour.
COVERING = 0.6


def scan_free_ends(ranges: np.ndarray, angle_min: float, angle_increment: float,
                   range_max: float) -> np.ndarray:
    """
    Return the end points of a scan's beams that did not return, in the scan's frame.

    REP 117: +inf is no return within ``range_max``; such a beam saw free space up to
    ``range_max`` (costmaps' ``inf_is_valid``).  NaN and -inf beams say nothing.
    """
    r = np.asarray(ranges, dtype=float).reshape(-1)
    ang = float(angle_min) + float(angle_increment) * np.arange(len(r))
    free = np.isposinf(r)
    a = ang[free]
    hi = float(range_max)
    return np.stack([hi * np.cos(a), hi * np.sin(a), np.zeros_like(a)], axis=1)


def seen_through(points: np.ndarray, origin: np.ndarray, ends: np.ndarray, cell: float,
                 margin: float, band: Optional[float] = None,
                 height: Optional[float] = None) -> np.ndarray:
    """
    Tell which points the beams from ``origin`` to ``ends`` saw through: (N,) bool.

    :param points: (N, 2) flattened points on land (with ``band`` and ``height``) or (N, 3).
    :param origin: (3,) the sensor's position, same frame.
    :param ends: (R, 3) each beam's end: its return, or its range limit without one.
    :param cell: the memory's cell, m.
    :param margin: how much farther than a point a beam must end to see through it, m.
    :param band: on land, the half height of the slab the memory's points stand for.
    :param height: on land, the robot's height now (the slab's middle).
    """
    pts = np.asarray(points, dtype=float)
    n = len(pts)
    out = np.zeros(n, dtype=bool)
    ends = np.asarray(ends, dtype=float).reshape(-1, 3)
    if n == 0 or len(ends) < 2:
        return out
    planar = pts.shape[1] == 2
    o = np.asarray(origin, dtype=float).reshape(3)
    dims = 2 if planar else 3
    ray = ends[:, :dims] - o[:dims]
    length = np.sqrt(np.einsum('ij,ij->i', ray, ray))
    keep = length > 1e-6
    if planar:
        # where the beam runs through the slab: from the origin while it is in the band
        # (it starts inside or it says nothing) to where it leaves it
        dz = ends[:, 2] - o[2]
        if abs(o[2] - height) > band:
            return out
        rise = np.abs(dz) / np.maximum(length, 1e-9)
        room = band - np.where(dz >= 0.0, o[2] - height, height - o[2])
        reach = np.where(rise > 1e-9, room / np.maximum(rise, 1e-12), np.inf)
    else:
        reach = np.full(len(ends), np.inf)
    ray, length, reach = ray[keep], length[keep], reach[keep]
    if len(ray) < 2:
        return out
    rel = pts - o[None, :dims]
    dist = np.sqrt(np.einsum('ij,ij->i', rel, rel))
    idx = np.flatnonzero((dist > 1e-6) & (dist <= length.max() + margin))
    if not len(idx):
        return out
    if planar:
        angle, cand, covering = _nearest_in_azimuth(ray, rel[idx])
    else:
        angle, cand, covering = _nearest_in_direction(ray / length[:, None],
                                                      rel[idx] / dist[idx, None], dist[idx],
                                                      cell)
        # a point with no beam within reach is on none (most of the memory, off the fan)
        near = np.isfinite(angle[:, 0])
        if not near.all():
            idx, angle, cand = idx[near], angle[near], cand[near]
    r = dist[idx, None]
    perpendicular = r * np.sin(np.minimum(angle, 0.5 * math.pi))
    on = ((angle <= covering) | (perpendicular <= 0.5 * cell)) & (angle < 0.5 * math.pi)
    on &= r <= reach[cand]                               # where the beam is in the slab
    beyond = length[cand] > r + margin
    # every beam it is on passes it: one that ends at it sees it, one that ends in front
    # of it marks an edge of something nearer (a rock's rim seen over: not through)
    out[idx] = on.any(axis=1) & (beyond | ~on).all(axis=1)
    return out


def _nearest_in_azimuth(ray: np.ndarray, rel: np.ndarray):
    """
    Find the :data:`CANDIDATE_BEAMS` beams nearest each point by azimuth (a planar fan).

    :return: (angles (M, K) rad, beam indices (M, K), the covering angle: :data:`COVERING`
        x the fan's fourth-nearest-beam angle, two of its steps).
    """
    az = np.arctan2(ray[:, 1], ray[:, 0])
    order = np.argsort(az, kind='stable')
    sorted_az = az[order]
    n = len(order)
    k = min(CANDIDATE_BEAMS, n)
    point_az = np.arctan2(rel[:, 1], rel[:, 0])
    at = np.searchsorted(sorted_az, point_az)
    cols = (at[:, None] + np.arange(-(k // 2), k - k // 2)[None, :]) % n   # wrap at +-pi
    cand = order[cols]
    diff = np.abs(point_az[:, None] - az[cand])
    steps = np.diff(sorted_az)
    steps = steps[steps > 1e-12]
    covering = COVERING * 2.0 * float(np.median(steps)) if len(steps) else 0.0
    return np.minimum(diff, 2.0 * math.pi - diff), cand, covering


#: Beams the covering angle of a 3-D pattern is estimated from.
SPACING_SAMPLE = 64


def _nearest_in_direction(unit: np.ndarray, point_dirs: np.ndarray, dist: np.ndarray,
                          cell: float):
    """
    Find the :data:`CANDIDATE_BEAMS` beams nearest each point by direction (any pattern).

    Only beams a point can be on are looked for (within the covering angle, or within half
    a cell of the ray at the point's distance ``dist``): the search stops there, which
    for the many remembered points far off the beams is what makes it cheap.

    :return: (angles (M, K) rad, inf for no beam; beam indices (M, K); the covering angle).
    """
    tree = cKDTree(unit)
    n = len(unit)
    k = min(CANDIDATE_BEAMS, n)
    # the covering angle from a sample of the beams' fourth-nearest neighbours
    sample = unit[::max(1, n // SPACING_SAMPLE)]
    spacing, _ = tree.query(sample, k=min(5, n))
    covering = COVERING * float(np.median(spacing[:, -1]))     # chord ~ angle here
    widest = np.maximum(covering, np.arcsin(np.minimum(0.5 * cell / dist, 1.0)))
    angle = np.full((len(point_dirs), k), np.inf)
    cand = np.zeros((len(point_dirs), k), dtype=np.int64)
    # the cone around the beams' mean direction that holds them all: a point outside it
    # (by more than it may be off a beam) is on none (a forward sonar's fan is a quarter
    # of the sphere, and the memory lies all around)
    axis = unit.mean(axis=0)
    norm = float(np.linalg.norm(axis))
    if norm > 1e-6:
        axis /= norm
        spread = float(np.arccos(np.clip(unit @ axis, -1.0, 1.0)).max())
        off = np.arccos(np.clip(point_dirs @ axis, -1.0, 1.0))
        inside = off <= spread + widest
    else:
        inside = np.ones(len(point_dirs), dtype=bool)
    # far points (the covering angle bounds the search) and near ones, each bounded
    far = widest <= covering
    for group in (far & inside, ~far & inside):
        if not group.any():
            continue
        bound = 2.0 * math.sin(0.5 * min(float(widest[group].max()), 0.5 * math.pi))
        chord, idx = tree.query(point_dirs[group], k=k, distance_upper_bound=bound * 1.0001)
        chord, idx = chord.reshape(-1, k), idx.reshape(-1, k)
        found = idx < n
        angle[group] = np.where(found, 2.0 * np.arcsin(np.minimum(0.5 * chord, 1.0)), np.inf)
        cand[group] = np.where(found, idx, 0)
    return angle, cand, covering
