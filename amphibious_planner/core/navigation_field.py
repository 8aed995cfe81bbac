"""
Wavefront guidance: a local navigation function over the improved field's cost.

The improved APF of the paper follows the resultant force, so any configuration of
obstacles that cancels the attraction (a wall across the way, a U-shaped trap, a gap
narrower than the repulsion's reach) is a local minimum it can only leave through virtual
goals, and with a 3 m sensor those are placed blind.  On land the hybrid planner can do
better at little cost, the way ``dwa_local_planner`` scores against a grid wavefront:

1. the obstacle points within ``land_height_band`` of the robot (one mean per voxel, with
   the ones seen in the last ``guide.memory_s``) are rasterised onto a square grid of
   half side ``guide.radius`` around the robot, on a fixed lattice;
2. each cell's clearance c (distance to the nearest point minus the robot radius: the
   Euclidean distance transform, made exact at quarter-cell resolution wherever it
   decides whether the robot touches, :func:`grid_clearance`) gives its traversal cost
   1 + w * max(0, 1 - c/rho0)^2  (the repulsion's reach rho0 shapes the cost, as it
   shapes U_rep), plus a large constant where c is below the dynamic window's safety
   margin (the robot would touch);
3. Dijkstra from the target over the 8-connected grid: the target's cell if it lies in the
   grid, else every border cell with the straight-line distance from there to the target
   (unknown space beyond the grid is assumed free);
4. the robot follows that field's shortest path: the dynamic window's heading target is
   the point ``dwa.lookahead`` along it.

The result is free of local minima inside the grid, passes any gap the robot fits
through, and still prefers wide berths (the cost term).  Traps larger than the grid
remain the virtual goals' job: the progress monitor then measures the remaining path
length instead of the straight-line distance.

Under water the same grid is built in the horizontal plane from the obstacle points within
``guide.water_slice`` of the robot's depth (the memory holds 3-D voxel means and is sliced
at the present depth); the planner approaches the target's depth along the route and the
dynamic window checks every rollout in 3-D (docs/design.md, "Wavefront guidance").
"""

from dataclasses import dataclass
from functools import lru_cache
import math
from typing import Optional

import numpy as np
from scipy import sparse
from scipy.ndimage import binary_dilation, distance_transform_edt
from scipy.sparse.csgraph import dijkstra

from .columns import rows_all
from .obstacles import kd_tree
from .parameters import GUIDE_SPECS, spec_defaults

#: Extra cost per metre inside cells where the robot would touch an obstacle: such cells
#: are passable only to leave them (the robot may already be inside after noise).
BLOCKED_COST = 1000.0


@dataclass(frozen=True)
@spec_defaults(GUIDE_SPECS, 'guide.')
class GuideParams:
    """See :data:`parameters.GUIDE_SPECS`."""

    enabled: bool
    radius: float
    resolution: float
    cost_weight: float
    memory_s: float
    clear_free_space: bool
    clear_with_no_return: bool
    clearing_margin: float
    hysteresis: float
    replan_period: float
    water_slice: float
    max_glide_slope: float


@dataclass
class GuidePath:
    """The wavefront's shortest path from the robot toward the target, in the plane."""

    points: np.ndarray          # (P, 2) from the robot's cell toward the target
    length_to_go: float         # path length to the target (border + straight line), m
    blocked_start: bool         # the robot's own cell is closer than its radius
    clearance: Optional[np.ndarray] = None     # (n, n) grid clearance, m
    origin: Optional[np.ndarray] = None        # centre of cell (0, 0)
    resolution: float = 0.1

    def clearance_at(self, xy: np.ndarray) -> np.ndarray:
        """Grid clearance at (K, 2) points (inf outside the grid)."""
        n = self.clearance.shape[0]
        ij = _cells(xy, self.resolution, self.origin)
        i, j = ij[:, 0], ij[:, 1]
        ok = (i >= 0) & (i < n) & (j >= 0) & (j < n)
        # one flat gather of clipped cells, then inf outside: a boolean row selection
        # and a 2-D fancy index cost 3x more (carrot's 3 000 line samples)
        out = np.take(self.clearance, np.clip(i, 0, n - 1) * n + np.clip(j, 0, n - 1))
        out[~ok] = np.inf
        return out


def _cells(xy, res: float, origin=0.0) -> np.ndarray:
    """Return the integer cells of points ``xy`` on a grid with cell (0, 0) at ``origin``."""
    return np.floor((np.asarray(xy, float) - origin) / res + 0.5).astype(np.int64)


@lru_cache(maxsize=4)
def _edges(n: int):
    """
    Directed 8-connected edges of an n x n grid in CSR order (both directions).

    :return: (rows, cols, lengths in cells, indptr of the n*n rows).
    """
    idx = np.arange(n * n).reshape(n, n)
    rows, cols, lens = [], [], []
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di == dj == 0:
                continue
            a = idx[max(0, -di):n - max(0, di), max(0, -dj):n - max(0, dj)]
            b = idx[max(0, di):n + min(0, di) or None, max(0, dj):n + min(0, dj) or None]
            rows.append(a.ravel())
            cols.append(b.ravel())
            lens.append(np.full(a.size, math.hypot(di, dj)))
    rows, cols, lens = np.concatenate(rows), np.concatenate(cols), np.concatenate(lens)
    order = np.lexsort((cols, rows))
    rows, cols, lens = rows[order], cols[order], lens[order]
    indptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=n * n))])
    return rows, cols, lens, indptr


class ObstacleMemory:
    """
    Obstacle points seen in the last ``memory_s`` seconds, in the planning (odometry) frame.

    The wavefront plans over what the robot has seen recently, not only what is in view:
    with a range-limited sensor a wall that has dropped out of view would otherwise open
    again and the path would flip back and forth around it.  One point per cell of size
    ``res`` (the planner's voxel): the mean of the points last seen in that cell, stamped
    with when it was seen, on the same lattice as the dynamic window's voxels, so the
    wavefront's clearances agree with the window's to the voxel (a cell-centre memory
    moved every obstacle by up to half a grid cell and closed gaps the robot fits
    through).  Cells older than ``memory_s`` are forgotten (a moved obstacle leaves a ghost
    for at most that long), and so are cells beyond twice the grid's reach, so the memory
    stays bounded.  The dynamic window checks collisions against the live cloud only.
    """

    def __init__(self):
        self.clear()

    def clear(self, dim: int = 2) -> None:
        """Forget everything (clock jumped back, new medium)."""
        self.keys = np.zeros(0, dtype=np.int64)
        self.stamps = np.zeros(0)
        self.points = np.zeros((0, dim))
        self._res = None
        self.learned = 0            # cells not in memory before the last update
        self.version = getattr(self, 'version', 0) + 1      # changes with every update

    def update(self, points: np.ndarray, t: float, centre: np.ndarray, res: float,
               memory_s: float, reach: float, height: Optional[float] = None,
               band: float = 0.0) -> np.ndarray:
        """
        Add the points seen at ``t``; return the remembered points, (K, D).

        Points are (N, 2) on land, (N, 3) under water (as ``centre``).  A change of ``res``
        or a clock that went back starts the memory afresh.  A change of medium keeps what
        was seen: from water to land the cells within ``band`` of ``height`` (the robot's)
        flattened, from land to water the cells at ``height``; so a fish that climbs out
        next to an obstacle it swam past still knows it while its lidar, pitched up on the
        shore, does not see it yet.
        """
        dim = len(centre)
        if self._res != res or (len(self.stamps) and t < self.stamps.max()):
            self.clear(dim)
            self._res = res
        elif self.points.shape[1] != dim:
            self._change_dimension(dim, height, band)
        new, means = cell_means(points, res, centre, 2.0 * reach)
        # stamps and points are updated in place: they are replaced below anyway
        keys, stamps, pts = self.keys, self.stamps, self.points
        pos = np.minimum(np.searchsorted(keys, new), max(len(keys) - 1, 0))
        seen = (keys[pos] == new) if len(keys) else np.zeros(len(new), dtype=bool)
        stamps[pos[seen]] = float(t)
        pts[pos[seen]] = means[seen]
        added = ~seen
        self.learned = int(np.count_nonzero(added))
        if self.learned:
            keys = np.concatenate([keys, new[added]])      # keys stay sorted
            stamps = np.concatenate([stamps, np.full(self.learned, float(t))])
            pts = np.concatenate([pts, means[added]])
            order = np.argsort(keys, kind='stable')
            keys, stamps, pts = keys[order], stamps[order], pts[order]
        keep = (stamps >= t - memory_s) & \
            rows_all(np.abs(pts - np.asarray(centre, float)[None, :]) <= 2.0 * reach)
        self.keys, self.stamps, self.points = keys[keep], stamps[keep], pts[keep]
        self.version += 1
        return self.points

    def forget(self, gone: np.ndarray) -> int:
        """Drop the cells marked in ``gone`` ((len,) bool); return how many went."""
        count = int(np.count_nonzero(gone))
        if count:
            keep = ~gone
            self.keys, self.stamps, self.points = \
                self.keys[keep], self.stamps[keep], self.points[keep]
            self.version += 1
        return count

    def _change_dimension(self, dim: int, height: Optional[float], band: float) -> None:
        """Carry the memory over to the other medium's dimension (see :meth:`update`)."""
        pts, stamps = self.points, self.stamps
        if height is None or not len(pts):
            self.clear(dim)
            return
        if dim == 2:
            keep = np.abs(pts[:, 2] - height) <= band
            pts, stamps = pts[keep, :2], stamps[keep]
        else:
            pts = np.hstack([pts, np.full((len(pts), 1), float(height))])
        keys = cell_keys(pts, self._res)
        keys, first = np.unique(keys, return_index=True)
        res = self._res
        self.clear(dim)
        self._res = res
        self.keys, self.stamps, self.points = keys, stamps[first], pts[first]

    def __len__(self) -> int:
        return len(self.keys)


def cell_keys(points: np.ndarray, res: float) -> np.ndarray:
    """Return the int64 keys :func:`cell_means` gives the cells of (N, 2|3) points."""
    ij = np.floor(np.asarray(points, float) / res).astype(np.int64)
    if ij.shape[1] == 2:
        return (ij[:, 0] << 32) + (ij[:, 1] & 0xFFFFFFFF)
    return (ij[:, 0] << 42) + ((ij[:, 1] & 0x1FFFFF) << 21) + (ij[:, 2] & 0x1FFFFF)


def cell_means(points: np.ndarray, res: float, centre: np.ndarray, half_side: float):
    """
    Reduce the points within ``half_side`` (per axis) of ``centre`` to one mean per cell.

    Points are (N, 2) on land or (N, 3) under water (``centre`` has the same length).  The
    crop is done here (callers need not; non-finite points fall out too).  Cells are
    ``floor(p / res)`` (the lattice of :func:`obstacles.voxel_reduce`).

    :return: (int64 cell keys (K,), mean points (K, D)).
    """
    centre = np.asarray(centre, float)
    dim = len(centre)
    pts = np.asarray(points, float).reshape(-1, dim)
    pts = np.compress(rows_all(np.abs(pts - centre[None, :]) <= half_side), pts, axis=0)
    # within half_side of the centre, a point's cell is within w cells of the centre's
    w = int(math.ceil(half_side / res)) + 1
    c0 = np.floor(centre / res).astype(np.int64) - w
    ij = np.floor(pts / res).astype(np.int64) - c0
    m = 2 * w + 1
    local = ij[:, 0] * m + ij[:, 1]
    if dim == 3:
        local = local * m + ij[:, 2]
    flat, inverse, counts = np.unique(local, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    means = np.stack([np.bincount(inverse, weights=pts[:, a], minlength=len(flat))
                      for a in range(dim)], axis=1) / counts[:, None]
    if dim == 2:
        i, j = flat // m + c0[0], flat % m + c0[1]
        return (i << 32) + (j & 0xFFFFFFFF), means
    # 21 bits per axis: unique keys within +-52 km at 5 cm cells
    i, j, k = flat // (m * m) + c0[0], (flat // m) % m + c0[1], flat % m + c0[2]
    return (i << 42) + ((j & 0x1FFFFF) << 21) + (k & 0x1FFFFF), means


class NavigationField:
    """
    Answers :meth:`path` queries; the grid's edge structure is built once per size.

    Its only memory is the previous path (for the hysteresis), dropped by :meth:`forget`.
    """

    def __init__(self):
        self._n = -1
        self._edges = None
        self._border = None
        self.forget()

    def forget(self) -> None:
        """Drop the previous path (new goal); the next path is chosen afresh."""
        self._prev: Optional[np.ndarray] = None
        self._prev_target: Optional[np.ndarray] = None

    def _grid(self, n: int):
        if n != self._n:
            self._n = n
            self._edges = _edges(n)
            idx = np.arange(n * n).reshape(n, n)
            self._border = np.unique(np.concatenate(
                [idx[0], idx[-1], idx[:, 0], idx[:, -1]]))   # sorted
        return self._edges, self._border

    def path(self, points_xy: np.ndarray, start_xy: np.ndarray, target_xy: np.ndarray,
             robot_radius: float, rho0: float, p: GuideParams,
             margin: float = 0.0) -> Optional[GuidePath]:
        """
        Return the shortest path of the wavefront from ``start_xy`` toward ``target_xy``.

        :param points_xy: (M, 2) obstacle points in the planning plane, metres.
        :param margin: cells with a clearance below this count as touching (the dynamic
            window's safety margin: a path the window may not follow is no path).
        :return: None when no finite path exists (cannot happen with finite costs, kept
            for safety).
        """
        res = float(p.resolution)
        n = 2 * int(math.ceil(p.radius / res)) + 1
        # The grid sits on a fixed lattice (cell centres at multiples of res), the robot in
        # its centre cell: obstacles fall into the same cells from one replan to the next.
        origin = (np.floor(np.asarray(start_xy, float) / res + 0.5) - n // 2) * res
        clearance = grid_clearance(points_xy, origin, n, res, robot_radius, margin)
        near = np.clip(1.0 - clearance / max(rho0, 1e-6), 0.0, 1.0)
        cost = 1.0 + p.cost_weight * near * near
        target_xy = np.asarray(target_xy, float)
        if self._prev is not None and p.hysteresis > 0.0 and \
                np.linalg.norm(self._prev_target - target_xy) <= res:
            # Near-equal routes around an obstacle must not flip from cycle to cycle: the
            # corridor of the last path is cheaper by the hysteresis fraction.
            ij = _cells(self._prev, res, origin)
            ij = ij[rows_all((ij >= 0) & (ij < n))]
            mask = np.zeros((n, n), dtype=bool)
            mask[ij[:, 0], ij[:, 1]] = True
            mask = binary_dilation(mask, iterations=2)
            cost[mask] *= 1.0 - p.hysteresis
        cost = (cost + BLOCKED_COST * (clearance < margin)).ravel()

        (rows, cols, lens, indptr), border = self._grid(n)
        # edge weight = length x mean cost of its two cells, in place over ~100 000 edges
        weights = np.take(cost, rows)
        weights += np.take(cost, cols)
        weights *= lens
        weights *= 0.5 * res
        src = n * n
        tij = _cells(target_xy, res, origin)
        if ((tij >= 0) & (tij < n)).all():
            seeds = np.array([tij[0] * n + tij[1]])
            seed_w = np.array([1e-9])
        else:
            seeds = border
            centres = origin + res * np.stack([border // n, border % n], axis=1)
            seed_w = np.linalg.norm(centres - target_xy, axis=1) + 1e-9
        # The source is the last row: the grid's CSR arrays plus one row, no re-sorting.
        graph = sparse.csr_matrix(
            (np.concatenate([weights, seed_w]), np.concatenate([cols, seeds]),
             np.concatenate([indptr, [indptr[-1] + len(seeds)]])),
            shape=(n * n + 1, n * n + 1))
        dist, pred = dijkstra(graph, directed=True, indices=src, return_predecessors=True)
        start = (n // 2) * n + n // 2
        if not math.isfinite(dist[start]):
            return None
        chain = [start]
        while pred[chain[-1]] >= 0 and pred[chain[-1]] != src and len(chain) < n * n:
            chain.append(int(pred[chain[-1]]))
        cells = np.array(chain)
        pts = origin + res * np.stack([cells // n, cells % n], axis=1)
        pts[0] = start_xy
        steps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        to_go = float(steps.sum() + np.linalg.norm(pts[-1] - target_xy))
        self._prev, self._prev_target = pts, target_xy.copy()
        return GuidePath(pts, to_go, bool(clearance.ravel()[start] < margin), clearance,
                         origin, res)


def grid_clearance(points_xy: np.ndarray, origin: np.ndarray, n: int, res: float,
                   robot_radius: float, margin: float) -> np.ndarray:
    """
    Clearance of every cell (distance to the nearest point minus the robot radius), m.

    A cell's clearance is the best one the robot finds in it: the largest of the exact
    clearances at the centres of its four quarter cells.  The Dijkstra runs on cells of
    ``res``, but whether the robot touches is decided at ``res / 2``: BARN's narrowest
    gaps leave 7.5 cm either side of a 0.3 m robot, 2.5 cm over the dynamic window's
    5 cm margin, so the free corridor through them is 5 cm wide and a 10 cm lattice
    of test points straddles it half the time.

    The Euclidean distance transform of the occupied cells gives every cell's value to
    within h + q (h: half a cell diagonal, where in its cell a point lies; q: a quarter
    cell diagonal, how far the quarter centres are from the cell centre); only the cells
    where that error could flip "the robot touches" (value within that of ``margin``)
    get exact values from a k-d tree of the points.  Elsewhere the grid value only
    shapes the cost.

    :return: (n, n) clearance, m; inf everywhere without points.
    """
    h = 0.5 * math.sqrt(2.0) * res + 1e-9
    q = 0.5 * h
    reach = robot_radius + margin + 2.0 * (h + q)     # farthest exact distance needed
    pts = np.asarray(points_xy, float).reshape(-1, 2)
    ij = _cells(pts, res, origin)
    k = int(math.ceil(reach / res))
    near = rows_all((ij >= -k) & (ij < n + k))       # in the grid or within reach of it
    pts, ij = np.compress(near, pts, axis=0), np.compress(near, ij, axis=0)
    inside = rows_all((ij >= 0) & (ij < n))
    if not inside.any():
        return np.full((n, n), np.inf)
    occ = np.zeros((n, n), dtype=bool)
    occ[ij[inside, 0], ij[inside, 1]] = True
    clearance = distance_transform_edt(~occ) * res - robot_radius
    flat = clearance.ravel()
    band = np.flatnonzero((flat >= margin - h - q) & (flat <= margin + h))
    if len(band):
        centres = origin + res * np.stack([band // n, band % n], axis=1)
        quarters = (centres[:, None, :] + _QUARTERS[None, :, :] * res).reshape(-1, 2)
        d, _ = kd_tree(pts).query(quarters, distance_upper_bound=reach)
        flat[band] = np.minimum(d.reshape(-1, 4).max(axis=1), reach) - robot_radius
    return clearance


#: Offsets of a cell's quarter-cell centres, in cells.
_QUARTERS = np.array([[-0.25, -0.25], [-0.25, 0.25], [0.25, -0.25], [0.25, 0.25]])


def carrot(path: GuidePath, target_xy: np.ndarray, lookahead: float,
           least: float = 0.0) -> np.ndarray:
    """
    Return the point ``lookahead`` toward the path, cutting the grid's corners.

    An 8-connected grid path runs diagonally, then straight (up to 22.5 deg off the true
    bearing).  The aim is the farthest point of the path (the target included) that the
    robot sees along a straight line no closer to obstacles than the path itself came up
    to there (about 30 candidates tried, farthest first); the carrot lies ``lookahead``
    along that line, or at the aim if that is nearer.  An aim nearer than ``least`` (in a
    tight bend, where the line test sees only the next cell or two) gives way to the point
    ``least`` along the path: a bearing toward a point inside the robot's own radius swings
    with every centimetre it moves.
    """
    pts = np.vstack([path.points, np.asarray(target_xy, float)[None, :]])
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    start = pts[0]
    ks = np.zeros(0, dtype=np.int64)
    if path.clearance is not None and len(pts) > 1:
        path_c = np.minimum.accumulate(path.clearance_at(pts))
        stride = max(1, len(pts) // 30)
        ks = np.array(sorted(set(range(len(pts) - 1, 0, -stride)) | {1}, reverse=True))
        d = np.linalg.norm(pts[ks] - start, axis=1)
        # only aims inside the grid (the target may be kilometres away)
        inside = d <= 1.5 * path.resolution * (path.clearance.shape[0] // 2 + 1)
        ks, d = ks[inside], d[inside]
    j = _farthest_visible(path, start, pts[ks], d, path_c[ks]) if len(ks) else None
    if j is not None:
        k = ks[j]
        if d[j] < min(least, lookahead) and cum[-1] > d[j]:
            return _along_path(pts, seg, cum, min(least, lookahead))
        if d[j] <= lookahead:
            return pts[k].copy()
        return start + (lookahead / d[j]) * (pts[k] - start)
    return _along_path(pts, seg, cum, lookahead)


#: Candidate aims :func:`carrot` tests first, the farthest: the farthest visible one is
#: wanted, so in the open they decide and the other lines are not sampled; the rest are
#: tested together (batch after batch, the calls would cost more than the lines they save
#: in clutter, where the aim is near).
CARROT_BATCH = 6


def _farthest_visible(path: GuidePath, start: np.ndarray, aims: np.ndarray, d: np.ndarray,
                      path_c: np.ndarray) -> Optional[int]:
    """
    Index of the first of ``aims`` (farthest first) seen along a clear line, or None.

    A line is clear when it comes no closer to obstacles than the path itself did up to
    that aim (``path_c``), sampled every half cell.  Away from the obstacles the grid's
    clearances are those of the distance transform, good to ``err``: a line that dips less
    than that below the path's is no closer to anything (in the open, 0.6 m from
    everything, a line 4 cm "closer" would otherwise leave only the next cell as the aim,
    and the robot would turn on the spot toward a point beside it).
    """
    m = max(2, int(np.ceil(d.max() / (0.5 * path.resolution))) + 1)
    f = np.linspace(0.0, 1.0, m)[1:]
    err = 0.75 * math.sqrt(2.0) * path.resolution
    for lo, hi in ((0, min(CARROT_BATCH, len(aims))), (CARROT_BATCH, len(aims))):
        if lo >= hi:
            break
        lines = start + f[None, :, None] * (aims[lo:hi] - start)[:, None, :]
        line_c = path.clearance_at(lines.reshape(-1, 2)).reshape(hi - lo, m - 1).min(axis=1)
        path_k = path_c[lo:hi]
        visible = np.flatnonzero((line_c >= path_k - 1e-9) |
                                 ((line_c >= path_k - err) & (line_c >= 2.0 * err)))
        if len(visible):
            return lo + int(visible[0])
    return None


def _along_path(pts: np.ndarray, seg: np.ndarray, cum: np.ndarray, s: float) -> np.ndarray:
    """Return the point at arc length ``s`` along the polyline ``pts`` (its end if shorter)."""
    if cum[-1] <= s:
        return pts[-1].copy()
    k = int(np.searchsorted(cum, s))
    a = (s - cum[k - 1]) / max(seg[k - 1], 1e-12)
    return pts[k - 1] + a * (pts[k] - pts[k - 1])
