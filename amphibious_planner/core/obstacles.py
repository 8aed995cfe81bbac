"""
Obstacle points prepared for planning: cropped, reduced to voxels, grouped into obstacles.

The planner's input is a raw cloud (perception, a LaserScan turned into points, a world's
sampled surfaces).  One :class:`ObstacleSet` per control cycle turns it into:

* ``points``: one point per occupied voxel (the mean of the samples in it), so every
  later cost depends on the space the obstacles fill, not on how densely they were
  sampled, and scales with the local scene rather than the cloud size;
* ``labels``: an obstacle id per point.  Points whose cells (``merge_distance`` wide)
  touch belong to one obstacle; gaps narrower than a cell always merge.  Each obstacle
  repels from its nearest point (:mod:`potentials`), so a wall sampled every 1 cm pushes
  exactly like the same wall sampled every 10 cm;
* a KD-tree over ``points`` for exact distance queries.
"""

from typing import Optional

import numpy as np
from scipy.ndimage import label
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from .columns import rows_all

#: Largest grouping grid labelled densely (bool cells: 4 MB).
DENSE_GRID_CELLS = 4_000_000
_NEIGHBOURHOOD = np.ones((3, 3, 3), dtype=bool)
# Half of the 26-neighbourhood (the other half is the same edges reversed).
_HALF_NEIGHBOURS = np.array([(dx, dy, dz)
                             for dx in (-1, 0, 1) for dy in (-1, 0, 1) for dz in (-1, 0, 1)
                             if (dx, dy, dz) > (0, 0, 0)], dtype=np.int64)


def kd_tree(points: np.ndarray) -> cKDTree:
    """
    Build a KD-tree for exact distance queries, split at sliding midpoints.

    The answers are those of scipy's default tree; the build and the queries are faster
    on voxel means of surfaces (water scene, 1 350 points: build 0.20 -> 0.12 ms, 3 000
    queries 4.0 -> 2.1 ms).
    """
    return cKDTree(points, balanced_tree=False, compact_nodes=False)


def _encode(cells: np.ndarray):
    """
    Map (N, 3) int64 cells to unique int64 codes; returns (codes, lo, dims).

    Works on the transposed (3, N) copy: numpy reduces a C-ordered (N, 3) array along
    axis 0 several times slower than three contiguous rows (measured: 1.9 vs 0.3 ms for
    the min of 94 000 cells).
    """
    ct = np.ascontiguousarray(cells.T)
    lo = ct.min(axis=1) - 1
    dims = ct.max(axis=1) - lo + 2
    if float(dims[0]) * float(dims[1]) * float(dims[2]) >= 2.0 ** 62:
        raise ValueError('obstacle cloud spans too many cells; crop it or use larger cells')
    return ((ct[0] - lo[0]) * dims[1] + (ct[1] - lo[1])) * dims[2] + (ct[2] - lo[2]), lo, dims


def voxel_reduce(points: np.ndarray, voxel: float):
    """
    Reduce points to one per voxel (the mean of that voxel's points).

    :param points: (N, 3) float64, finite.
    :return: (M, 3), one point per occupied voxel.
    """
    if len(points) == 0:
        return np.zeros((0, 3))
    return voxel_means(points, voxel)[0]


def voxel_means(points: np.ndarray, voxel: float):
    """
    Return (the mean of each occupied voxel's points (M, 3), each point's voxel (N,)).

    :param points: (N, 3) float64, finite, N > 0.
    """
    cells = np.floor(points / voxel).astype(np.int64)
    codes, _, _ = _encode(cells)
    _, inverse, counts = np.unique(codes, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    reduced = np.stack([np.bincount(inverse, weights=points[:, k]) for k in range(3)],
                       axis=1) / counts[:, None]
    return reduced, inverse


def group_obstacles(points: np.ndarray, cell: float) -> np.ndarray:
    """
    Label points by connectivity of their ``cell``-sized grid cells (26-neighbourhood).

    A cropped cloud spans a few thousand cells: they are labelled on a dense occupancy
    grid (``scipy.ndimage.label``; water, 4 900 points: 0.60 -> 0.26 ms).  Spans above
    :data:`DENSE_GRID_CELLS` cells use a sparse graph of the occupied cells instead.

    :return: (M,) int64 obstacle ids 0..n-1.
    """
    if len(points) == 0:
        return np.zeros(0, dtype=np.int64)
    ct = np.floor(points.T / cell).astype(np.int64)
    lo = ct.min(axis=1)
    dims = ct.max(axis=1) - lo + 1
    if float(dims[0]) * float(dims[1]) * float(dims[2]) <= DENSE_GRID_CELLS:
        i, j, k = ct[0] - lo[0], ct[1] - lo[1], ct[2] - lo[2]
        grid = np.zeros(tuple(dims), dtype=bool)
        grid[i, j, k] = True
        labels, _ = label(grid, structure=_NEIGHBOURHOOD)
        return labels[i, j, k].astype(np.int64) - 1
    return _group_sparse(np.ascontiguousarray(ct.T))


def _group_sparse(cells: np.ndarray) -> np.ndarray:
    """:func:`group_obstacles` on a graph of the occupied (N, 3) cells only."""
    codes, lo, dims = _encode(cells)
    uniq, inverse = np.unique(codes, return_inverse=True)
    inverse = inverse.reshape(-1)
    n = len(uniq)
    ucells = np.stack(np.unravel_index(uniq, tuple(dims)), axis=1).astype(np.int64)
    rows, cols = [np.arange(n)], [np.arange(n)]
    for off in _HALF_NEIGHBOURS:
        nb = ucells + off
        nb_codes = (nb[:, 0] * dims[1] + nb[:, 1]) * dims[2] + nb[:, 2]
        pos = np.searchsorted(uniq, nb_codes)
        pos = np.minimum(pos, n - 1)
        hit = uniq[pos] == nb_codes
        rows.append(np.flatnonzero(hit))
        cols.append(pos[hit])
    r = np.concatenate(rows)
    c = np.concatenate(cols)
    graph = coo_matrix((np.ones(len(r), dtype=np.int8), (r, c)), shape=(n, n))
    _, cell_labels = connected_components(graph, directed=False)
    return cell_labels[inverse].astype(np.int64)


def _crop(pts: np.ndarray, c: np.ndarray, radius: float,
          plane_band: Optional[float]) -> np.ndarray:
    """
    Keep the points within ``radius`` of ``c``.

    With ``plane_band``: within ``radius`` horizontally and ``plane_band`` in height, moved
    onto c's height.  One pass over the cloud (a box pre-test costs more than it saves:
    numpy pays per strided column); NaN and inf fail the comparison, so they are dropped.
    """
    d = pts - c[None, :]
    if plane_band is None:
        keep = np.einsum('ij,ij->i', d, d) <= radius * radius
    else:
        keep = np.einsum('ij,ij->i', d[:, :2], d[:, :2]) <= radius * radius
        keep &= np.abs(d[:, 2]) <= plane_band
    # np.compress, not pts[keep]: a boolean row index of an (N, 3) array copied 4x slower
    # (100 000 points: 1.14 vs 0.26 ms)
    sub = np.compress(keep, pts, axis=0)
    if plane_band is not None:
        sub[:, 2] = c[2]
    return sub


def flatten_to_plane(points: np.ndarray, z: float, band: float) -> np.ndarray:
    """
    Land view of a cloud: points within ``band`` of height ``z``, moved onto that height.

    :param points: (N, 3) float64.
    :return: (M, 3) float64, a new array.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    out = np.compress(np.abs(pts[:, 2] - z) <= band, pts, axis=0)
    out[:, 2] = z
    return out


class ObstacleSet:
    """
    Obstacle points for one planning cycle (see module docstring).

    :param points: (N, 3) float64, metres, in the planning frame.  Non-finite rows are
        dropped.
    :param voxel_size: voxel edge, metres.
    :param merge_distance: obstacle grouping cell, metres.
    :param center: with ``crop_radius``, keep only points within that radius of it.
    :param plane_band: land view: keep points within this height of ``center`` (and within
        ``crop_radius`` horizontally) and move them onto its height.
    """

    def __init__(self, points: np.ndarray, voxel_size: float = 0.05,
                 merge_distance: float = 0.3, center: Optional[np.ndarray] = None,
                 crop_radius: Optional[float] = None, plane_band: Optional[float] = None):
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        self.voxel_size = float(voxel_size)
        if center is not None and crop_radius is not None and len(pts):
            pts = _crop(pts, np.asarray(center, float), float(crop_radius), plane_band)
        else:
            pts = pts[rows_all(np.isfinite(pts))]
        self.points = voxel_reduce(pts, voxel_size)
        self.labels = group_obstacles(self.points, merge_distance)
        self.obstacle_count = int(self.labels.max()) + 1 if len(self.labels) else 0
        self.tree = kd_tree(self.points) if len(self.points) else None

    def __len__(self) -> int:
        return len(self.points)

    def distance(self, q: np.ndarray, upper_bound: float = np.inf) -> np.ndarray:
        """
        Distance from query points to the nearest obstacle point.

        :param q: (Q, 3) float64, metres.
        :return: (Q,) float64, metres; inf where nothing is within ``upper_bound``.
        """
        q = np.atleast_2d(q)
        if self.tree is None:
            return np.full(len(q), np.inf)
        d, _ = self.tree.query(q, distance_upper_bound=upper_bound)
        return d

    def nearest_per_obstacle(self, q: np.ndarray, within: float) -> np.ndarray:
        """
        Each obstacle's repelling point for ``q``: obstacles with a point within ``within``.

        The point lies at the obstacle's nearest distance from ``q``, in the direction of
        the centroid of the obstacle's points within two voxels of that distance (weights
        falling linearly with the excess distance).  For a
        point obstacle that is the point; for a sampled surface it is the foot of the
        perpendicular however sparse the samples (a lone nearest sample of a 10 cm grid
        can sit 5 cm to the side of it and tilt the push).

        :param q: (3,) float64, metres.
        :return: (n, 3) float64, one row per obstacle.
        """
        if self.tree is None:
            return np.zeros((0, 3))
        idx = np.asarray(self.tree.query_ball_point(q, within, return_sorted=True),
                         dtype=np.int64)
        if len(idx) == 0:
            return np.zeros((0, 3))
        pts = self.points[idx]
        diff = pts - q
        dist = np.sqrt(np.einsum('ij,ij->i', diff, diff))
        _, lab = np.unique(self.labels[idx], return_inverse=True)
        lab = lab.reshape(-1)
        n = int(lab.max()) + 1
        d_min = np.full(n, np.inf)
        np.minimum.at(d_min, lab, dist)
        # Weights fall linearly to 0 at two voxels beyond the nearest distance, so a sample
        # entering or leaving the band moves the centroid continuously.
        w = np.maximum(0.0, 1.0 - (dist - d_min[lab]) / (2.0 * self.voxel_size))
        count = np.bincount(lab, weights=w, minlength=n)
        centroid = np.stack([np.bincount(lab, weights=w * pts[:, k], minlength=n)
                             for k in range(3)], axis=1) / count[:, None]
        away = centroid - q
        norm = np.linalg.norm(away, axis=1)
        # Degenerate (robot at the centroid of a ring of points): fall back to the sample.
        nearest_idx = np.full(n, -1)
        order = np.lexsort((dist, lab))
        first = np.ones(len(order), dtype=bool)
        first[1:] = lab[order][1:] != lab[order][:-1]
        nearest_idx[lab[order[first]]] = order[first]
        fallback = norm < 1e-9
        away[fallback] = pts[nearest_idx[fallback]] - q
        norm[fallback] = np.maximum(np.linalg.norm(away[fallback], axis=1), 1e-12)
        return q + d_min[:, None] * away / norm[:, None]
