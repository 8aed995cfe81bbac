"""
Terrain in raw sensor data: the ground a lidar grazes and the bottom a sonar sees.

A sensor sees the surface the robot stands on as well as its obstacles.  Points that come
through a sensor mount (``sensor_transforms`` or tf2) pass through here before they are
cached; clouds published in ``odom`` or ``base_link`` are taken as obstacles already (the
output of a perception stack).

* On land (:func:`ground_mask`): the robot stands on the ground, so the ground near it is
  the plane through its contact point, normal to its body z axis (odometry's attitude).
  Returns less than ``min_obstacle_height`` above that plane are ground, as a costmap's
  ``min_obstacle_height`` does; on a slope the plane tilts with the robot.
* Under water (:func:`floor_points`): the bottom is the lowest surface the sonar sees, and
  it is large and gentle.  The returns are binned into ``floor_cell`` columns; a column's
  floor height is its lowest return; a column is gentle when its height differs from every
  seen neighbour's by at most ``floor_max_slope`` (plus the noise) over the distance; gentle
  columns joined into a patch of at least ``floor_min_area`` are the floor, and returns
  within ``floor_band`` above its height are terrain.  Only returns on a surface that
  faces up toward the sensor can be floor (:func:`upward_facing`: the underside of
  something floating faces down; a shore rising ahead faces up, toward the fish); the top
  or the front of an obstacle, or a pillar's foot, is not large enough to be floor on its
  own (the whole underside of a 0.5 m sphere spans 1 m^2 of columns, while the bottom a
  sonar sees in one ping spans tens).
* :class:`FloorMap` remembers the floor heights seen (``floor_memory_s``) so the dynamic
  window can keep every rollout above the bottom: a fish on the bottom follows it (the
  rollouts are lifted onto it, as the body is) and no rollout escapes downward through it.
"""

from dataclasses import dataclass
import math
from typing import Optional, Tuple

import numpy as np
from scipy.ndimage import label

from .parameters import spec_defaults, TERRAIN_SPECS

_EIGHT = np.ones((3, 3), dtype=bool)
#: (di, dj) of a column and its eight neighbours, the column itself fifth.
_NINE = np.array([(di, dj) for di in (-1, 0, 1) for dj in (-1, 0, 1)], dtype=np.int64)
#: One (di, dj) of each pair of opposite neighbour directions.
_HALF_EIGHT = ((0, 1), (1, -1), (1, 0), (1, 1))


@dataclass(frozen=True)
@spec_defaults(TERRAIN_SPECS, 'terrain.')
class TerrainParams:
    """See :data:`parameters.TERRAIN_SPECS`."""

    base_height: float
    min_obstacle_height: float
    floor_cell: float
    floor_max_slope: float
    floor_band: float
    floor_min_area: float
    floor_noise: float
    floor_memory_s: float


def ground_mask(points: np.ndarray, position: np.ndarray, rotation: np.ndarray,
                params: TerrainParams) -> np.ndarray:
    """
    Tell which points are ground under a robot standing on it (land).

    :param points: (N, 3) odom frame, m.
    :param position: (3,) base_link origin in odom.
    :param rotation: (3, 3) base_link -> odom.
    :return: (N,) bool, True for ground.
    """
    up = np.asarray(rotation, float)[:, 2]
    contact = np.asarray(position, float) - params.base_height * up
    height = (np.asarray(points, float).reshape(-1, 3) - contact[None, :]) @ up
    return height < params.min_obstacle_height


def ground_level(points: np.ndarray, sensor_z: float, params: TerrainParams,
                 share: float = 0.25, least: int = 40) -> Optional[float]:
    """
    Find a level ground a planar scan grazes: the height many returns share below it.

    A lidar tilted down (the robot pitched on a bump, or floating at a waterline below the
    beach it faces) sees the ground along a curve, all at the ground's height and below the
    sensor, while every obstacle returns at the scan plane's height.  The densest 4 cm band
    of returns lying ``min_obstacle_height`` or more below the sensor is that ground when it
    holds at least ``share`` of the returns (and ``least`` of them); None otherwise.
    """
    z = np.asarray(points, float).reshape(-1, 3)[:, 2]
    low = z[z < sensor_z - params.min_obstacle_height]
    if len(low) < max(least, share * len(z)):
        return None
    bins = np.floor(low / 0.02).astype(np.int64)
    lo = int(bins.min())
    counts = np.bincount(bins - lo)
    pair = counts[:-1] + counts[1:] if len(counts) > 1 else counts
    best = int(np.argmax(pair))
    if pair[best] < max(least, share * len(z)):
        return None
    band = (bins - lo == best) | (bins - lo == best + 1)
    return float(np.median(low[band]))


def _lowest_per_column(pts: np.ndarray, flat: np.ndarray, size: int) -> np.ndarray:
    """
    Return each column's lowest return, (size, 3), NaN for a column with none.

    Where it lies, not only its height: for partly seen columns the slope between two
    columns' lowest returns is what their positions say, not the cell size.
    """
    order = np.lexsort((pts[:, 2], flat))
    first = np.ones(len(order), dtype=bool)
    first[1:] = flat[order][1:] != flat[order][:-1]
    low = order[first]
    xyz = np.full((size, 3), np.nan)
    xyz[flat[low]] = pts[low]
    return xyz


def _gentle_columns(xyz: np.ndarray, height: np.ndarray, dims: np.ndarray,
                    params: TerrainParams) -> np.ndarray:
    """
    Columns no seen neighbour of which is steeper than the limit (+ noise), (I, J) bool.

    Steepness is a property of a pair of columns, so each of the four directions of
    :data:`_HALF_EIGHT` is tested once and marks both columns of each pair.
    """
    n, m = int(dims[0]), int(dims[1])
    seen = np.isfinite(height)
    grids = [_nan_border(xyz[:, k].reshape(dims)) for k in range(3)]
    x0, y0 = grids[0][1:-1, 1:-1], grids[1][1:-1, 1:-1]
    # padded by one column on every side: a pair's far column is its near one shifted
    steep = np.zeros((n + 2, m + 2), dtype=bool)
    paired = np.zeros((n + 2, m + 2), dtype=bool)
    with np.errstate(invalid='ignore'):
        for di, dj in _HALF_EIGHT:
            nb = [g[1 + di:1 + di + n, 1 + dj:1 + dj + m] for g in grids]
            ok = np.isfinite(nb[2]) & seen
            run = np.hypot(nb[0] - x0, nb[1] - y0)
            pair = ok & (np.abs(height - nb[2]) >
                         params.floor_max_slope * run + params.floor_noise)
            for grid, mark in ((steep, pair), (paired, ok)):
                grid[1:-1, 1:-1] |= mark
                grid[1 + di:1 + di + n, 1 + dj:1 + dj + m] |= mark
    return seen & ~steep[1:-1, 1:-1] & paired[1:-1, 1:-1]


def _large_patches(gentle: np.ndarray, cell: float,
                   params: TerrainParams) -> Optional[np.ndarray]:
    """Keep the gentle columns in patches of at least ``floor_min_area``; None: no patch."""
    labels, n = label(gentle, structure=_EIGHT)
    if n == 0:
        return None
    sizes = np.bincount(labels.ravel(), minlength=n + 1)
    big = sizes * cell * cell >= params.floor_min_area
    big[0] = False
    return big[labels]


def floor_points(points: np.ndarray, params: TerrainParams,
                 sensor: Optional[np.ndarray] = None
                 ) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Find the bottom in one sonar ping (see the module docstring).

    :param points: (N, 3) odom frame, m.
    :param sensor: (3,) the sensor's position: a return can be floor only where the
        surface faces up toward it (:func:`upward_facing`), so the underside of something
        floating is never floor; None skips that test.
    :return: (terrain mask (N,) bool, floor cell keys (K,) int64, floor heights (K,) m).
    """
    pts = np.asarray(points, float).reshape(-1, 3)
    none = (np.zeros(len(pts), dtype=bool), np.zeros(0, dtype=np.int64), np.zeros(0))
    if sensor is not None and len(pts):
        up = upward_facing(pts, np.asarray(sensor, float), params)
        if not up.all():
            if not up.any():
                return none
            terrain, keys, heights = floor_points(pts[up], params)
            out = np.zeros(len(pts), dtype=bool)
            out[up] = terrain
            return out, keys, heights
    if len(pts) == 0:
        return none
    c = params.floor_cell
    ij = np.floor(pts[:, :2] / c).astype(np.int64)
    lo = ij.min(axis=0)
    dims = ij.max(axis=0) - lo + 1
    if int(dims[0]) * int(dims[1]) > 4_000_000:
        return none                 # a ping spans kilometres: not a sonar's
    local = ij - lo
    flat = local[:, 0] * dims[1] + local[:, 1]
    xyz = _lowest_per_column(pts, flat, int(dims[0]) * int(dims[1]))
    height = xyz[:, 2].reshape(dims)
    floor = _large_patches(_gentle_columns(xyz, height, dims, params), c, params)
    if floor is None:
        return none
    height, bumps = _level_bumps(height, floor, c, params.floor_band)
    floor |= bumps
    on_floor = floor.ravel()[flat]
    terrain = on_floor & (pts[:, 2] <= height.ravel()[flat] + params.floor_band)
    # returns in the columns around the floor's edge (the last column before the surface,
    # a gap) that lie on it (:func:`_on_neighbour_floor`)
    terrain |= ~terrain & _on_neighbour_floor(np.where(floor, height, np.nan), flat,
                                              pts[:, 2], c, params)
    fi, fj = np.nonzero(floor)
    keys = _keys(fi + lo[0], fj + lo[1])
    order = np.argsort(keys)
    return terrain, keys[order], height[fi, fj][order]


#: Half width of the window :func:`_level_bumps` fits the bottom's plane over, m.
BUMP_WINDOW_M = 1.0


def _level_bumps(height: np.ndarray, floor: np.ndarray, cell: float,
                 band: float) -> Tuple[np.ndarray, np.ndarray]:
    """
    Find the bumps on the floor: the columns that stand on the bottom, not in it.

    A boulder resting on the bottom is gentle on top and, at a ``floor_cell`` of 25 cm,
    often at its flanks too, so its columns join the floor's patch (or border it): its
    returns would be taken for the bottom and the rollouts lifted over it.  The bottom is
    locally a plane (the shore slope, the flat sea bed); a seen column whose height lies
    more than ``band`` above the plane fitted to the floor columns within
    :data:`BUMP_WINDOW_M` around it (least squares, fitted again without such columns) is a
    bump.  Columns with fewer than six floor columns around them, or with those in a line,
    are none.

    :return: (the heights with each bump's lowered onto the plane, the bumps (bool)): the
        bottom under a boulder is that plane.
    """
    n, m = height.shape
    bump = np.zeros((n, m), dtype=bool)
    if not floor.any() or min(n, m) < 3:
        return height, bump
    half = int(math.ceil(BUMP_WINDOW_M / cell))
    ii = np.broadcast_to(np.arange(n, dtype=float)[:, None], (n, m))
    jj = np.broadcast_to(np.arange(m, dtype=float)[None, :], (n, m))
    seen = np.isfinite(height)
    z = np.where(floor, height, 0.0)
    terms = np.stack([np.ones((n, m)), ii, jj, z, ii * ii, ii * jj, jj * jj, ii * z, jj * z])
    use = floor
    fit = np.full(n * m, np.nan)
    for _ in range(2):
        sums = _box_sums(np.where(use, terms, 0.0), half).reshape(9, -1)
        s1, si, sj, sz, sii, sij, sjj, siz, sjz = sums
        rows = np.flatnonzero(seen.ravel() & (s1 >= 5.5))
        fit[:] = np.nan
        if len(rows):
            i, j = np.divmod(rows, m)
            fit[rows] = _plane_at(*(t[rows] for t in sums), i.astype(float),
                                  j.astype(float))
        with np.errstate(invalid='ignore'):
            bump = seen & (height - fit.reshape(n, m) > band)
        if not (bump & floor).any():
            break
        use = floor & ~bump
    return np.where(bump, fit.reshape(n, m), height), bump


def _plane_at(s1, si, sj, sz, sii, sij, sjj, siz, sjz, i, j) -> np.ndarray:
    """
    Evaluate at (i, j) the least-squares planes z = c0 + c1 i + c2 j of column sums.

    Each argument is (K,): the count, the sums of i, j, z, i i, i j, j j, i z and j z of
    the columns a plane is fitted to.  The normal equations are solved in closed form
    (the symmetric 3 x 3 matrix's cofactors); NaN where the matrix is near singular
    (the columns in a line): ``|det| <= 1e-6 max(count, 1)^3``.
    """
    c00, c01, c02 = sii * sjj - sij * sij, sij * sj - si * sjj, si * sij - sii * sj
    c11, c12, c22 = s1 * sjj - sj * sj, si * sj - s1 * sij, s1 * sii - si * si
    det = s1 * c00 + si * c01 + sj * c02
    ok = np.abs(det) > 1e-6 * np.maximum(s1, 1.0) ** 3
    safe = np.where(ok, det, 1.0)
    c0 = (c00 * sz + c01 * siz + c02 * sjz) / safe
    c1 = (c01 * sz + c11 * siz + c12 * sjz) / safe
    c2 = (c02 * sz + c12 * siz + c22 * sjz) / safe
    return np.where(ok, c0 + c1 * i + c2 * j, np.nan)


#: Largest rows + columns :func:`_box_sums` sums with band matrices (a ping's some 90).
BAND_SUMS_MAX = 128


def _box_sums(grids: np.ndarray, half: int) -> np.ndarray:
    """
    Sum grids over the square of ``2 half + 1`` cells around each cell (a box filter).

    ``grids`` is (K, n, m); cells off the grid count nothing; returns (K, n, m).  For a
    ping's grid as products with band matrices of ones (one matrix product per
    axis, in BLAS; a third quicker than a box filter per grid for the bottom's nine sums),
    for grids of more than :data:`BAND_SUMS_MAX` rows and columns, whose products grow
    with the cube of the side, from a summed-area table.
    """
    k, n, m = grids.shape
    if n + m <= BAND_SUMS_MAX:
        rows, cols = (np.abs(np.arange(s)[:, None] - np.arange(s)[None, :]) <= half
                      for s in (n, m))
        return rows.astype(float) @ grids @ cols.astype(float)
    w = 2 * half + 1
    # table[:, a, b]: the sum of the zero-padded grids' first a rows and b columns
    table = np.zeros((k, n + w, m + w))
    table[:, half + 1:half + 1 + n, half + 1:half + 1 + m] = grids
    np.cumsum(table, axis=1, out=table)
    np.cumsum(table, axis=2, out=table)
    return table[:, w:, w:] - table[:, :n, w:] - table[:, w:, :m] + table[:, :n, :m]


def upward_facing(points: np.ndarray, sensor: np.ndarray, params: TerrainParams
                  ) -> np.ndarray:
    """
    Tell which returns lie on a surface facing up, toward the sensor: (N,) bool.

    The returns are binned into cubes of ``floor_cell``; the surface normal at a return is
    the least-spread direction of the returns in its cube and the 26 around it (a
    neighbourhood three cells wide), turned to face the sensor (a surface is seen from its
    front); it faces up when its z component exceeds that of the steepest floor.  Where the
    neighbourhood does not span a surface (fewer than five returns, or all in a line: a
    lone row of beams far out on the bottom) the normal is unknown and a return counts as
    up-facing when it lies below the sensor.  Sums of moments per cube, and the cubes'
    neighbours looked up in :func:`_cubes`'s dense index, make this linear in the returns.
    """
    pts = np.asarray(points, float).reshape(-1, 3)
    below = pts[:, 2] < sensor[2]
    if len(pts) < 4:
        return below
    cube, inverse, width, index = _cubes(pts, params.floor_cell)
    centred = pts - pts.mean(axis=0)
    x, y, z = centred.T
    moments = (np.ones(len(pts)), x, y, z, x * x, x * y, x * z, y * y, y * z, z * z)
    own = np.stack([np.bincount(inverse, weights=m, minlength=len(cube)) for m in moments],
                   axis=1)
    offsets = ((np.arange(-1, 2)[:, None, None] * width[1] + np.arange(-1, 2)[None, :, None])
               * width[2] + np.arange(-1, 2)[None, None, :]).ravel()
    other = (cube[:, None] + offsets[None, :]).ravel()          # (M * 27,)
    at = index(other)
    there = at >= 0
    # each cube's run lists its occupied neighbours (itself among them, so no run is
    # empty) in the offsets' order; the runs' sums are the neighbourhoods' moments
    starts = np.zeros(len(cube), dtype=np.int64)
    np.cumsum(there.reshape(len(cube), len(offsets)).sum(axis=1)[:-1], out=starts[1:])
    total = np.add.reduceat(own[at[there]], starts, axis=0)
    count = total[:, 0]
    mean = total[:, 1:4] / count[:, None]
    xx, xy, xz, yy, yz, zz = (total[:, 4:] / count[:, None]).T
    mx, my, mz = mean.T
    cov = (xx - mx * mx, xy - mx * my, xz - mx * mz, yy - my * my, yz - my * mz, zz - mz * mz)
    vals, normal = _least_spread(*cov)
    normal = normal[inverse]
    toward = sensor[None, :] - pts
    normal = np.where((np.einsum('ij,ij->i', normal, toward) < 0.0)[:, None], -normal, normal)
    v = vals[inverse]
    planar = (count[inverse] >= 5) & (v[:, 1] > 4.0 * v[:, 0]) & (v[:, 1] > 0.05 * v[:, 2])
    steepest = 1.0 / math.sqrt(1.0 + params.floor_max_slope ** 2)
    return np.where(planar, normal[:, 2] >= steepest - 0.15, below)


#: Most cubes :func:`_cubes` indexes with a dense array (a sonar's ping spans some 20 000).
DENSE_CUBES = 1 << 22


def _cubes(pts: np.ndarray, cell: float):
    """
    Bin points into cubes of ``cell``.

    :return: (sorted keys of the occupied cubes (M,), each point's cube (N,), the key
        strides (3,), a function from keys to their cube's place in the first array, -1
        for an empty cube).  Keys run over the points' bounding box and one empty cube
        on every side of it, so every neighbour of an occupied cube has a key.  Up to
        :data:`DENSE_CUBES` of them the cubes are counted in a dense array (linear in the
        points), beyond by sorting.
    """
    v = np.floor(pts / cell).astype(np.int64)
    v -= v.min(axis=0) - 1                      # one empty cube on every side
    width = v.max(axis=0) + 2
    key = (v[:, 0] * width[1] + v[:, 1]) * width[2] + v[:, 2]
    volume = int(width[0]) * int(width[1]) * int(width[2])
    if volume <= DENSE_CUBES:
        occupied = np.zeros(volume, dtype=bool)
        occupied[key] = True
        cube = np.flatnonzero(occupied)
        place = np.cumsum(occupied) - 1
        place[~occupied] = -1
        return cube, place[key], width, place.__getitem__
    cube, inverse = np.unique(key, return_inverse=True)

    def place_of(keys: np.ndarray) -> np.ndarray:
        at = np.minimum(np.searchsorted(cube, keys), len(cube) - 1)
        return np.where(cube[at] == keys, at, -1)
    return cube, inverse.ravel(), width, place_of


def _least_spread(xx, xy, xz, yy, yz, zz):
    """
    Return the eigenvalues and the least one's eigenvector of symmetric 3x3 matrices.

    The matrices are given by their six entries, (M,) each; the eigenvalues come ascending,
    (M, 3), in closed form (trigonometric), the unit eigenvector (M, 3) as the longest cross
    product of two rows of (A - least I).
    """
    q = (xx + yy + zz) / 3.0
    off = xy * xy + xz * xz + yz * yz
    p = np.sqrt(((xx - q) ** 2 + (yy - q) ** 2 + (zz - q) ** 2 + 2.0 * off) / 6.0)
    safe = np.where(p > 1e-15, p, 1.0)
    a, b, c = (xx - q) / safe, (yy - q) / safe, (zz - q) / safe
    d, e, f = xy / safe, xz / safe, yz / safe
    det = a * (b * c - f * f) - d * (d * c - f * e) + e * (d * f - b * e)
    phi = np.arccos(np.clip(0.5 * det, -1.0, 1.0)) / 3.0
    big = q + 2.0 * p * np.cos(phi)
    small = q + 2.0 * p * np.cos(phi + 2.0 * math.pi / 3.0)
    mid = 3.0 * q - big - small
    vals = np.stack([small, mid, big], axis=1)
    # the least eigenvector is normal to the rows of (A - small I): the longest cross
    # product of r0 = (a0, xy, xz), r1 = (xy, a1, yz), r2 = (xz, yz, a2), (3 pairs, 3, M)
    a0, a1, a2 = xx - small, yy - small, zz - small
    crosses = np.stack([xy * yz - xz * a1, xz * xy - a0 * yz, a0 * a1 - xy * xy,
                        xy * a2 - xz * yz, xz * xz - a0 * a2, a0 * yz - xy * xz,
                        a1 * a2 - yz * yz, yz * xz - xy * a2, xy * yz - a1 * xz]
                       ).reshape(3, 3, -1)
    norms = np.sqrt((crosses * crosses).sum(axis=1))
    best = np.argmax(norms, axis=0)
    cols = np.arange(len(best))
    length = norms[best, cols]
    vec = crosses[best, :, cols] / np.where(length > 0.0, length, 1.0)[:, None]
    vec[length == 0.0] = (0.0, 0.0, 1.0)
    return vals, vec


def _on_neighbour_floor(floor: np.ndarray, flat: np.ndarray, z: np.ndarray, cell: float,
                        params: TerrainParams) -> np.ndarray:
    """
    Tell which heights lie on the floor of their column or of its neighbours: (N,) bool.

    ``floor`` is a grid of floor heights (NaN unknown), ``flat`` each point's flat index in
    it.  With its own column's height: from one column's slope below it (noise) to
    ``floor_band`` above.  Without, between the lowest neighbour's height less that slope
    and the highest neighbour's plus ``floor_band`` and the slope over one column (on a
    slope the column up-hill is higher).
    """
    n, m = floor.shape
    pad = _nan_border(floor)
    nine = np.stack([pad[di:di + n, dj:dj + m] for di, dj in _NINE + 1])
    low = np.fmin.reduce(nine, axis=0).ravel()
    high = np.fmax.reduce(nine, axis=0).ravel()
    return _on_floor(floor.ravel()[flat], low[flat], high[flat], z, cell, params)


def _nan_border(grid: np.ndarray) -> np.ndarray:
    """Return ``grid`` with a border of NaN one cell wide (``np.pad``, without its cost)."""
    out = np.full((grid.shape[0] + 2, grid.shape[1] + 2), np.nan)
    out[1:-1, 1:-1] = grid
    return out


def _on_floor(own: np.ndarray, lo: np.ndarray, hi: np.ndarray, z: np.ndarray, cell: float,
              params: TerrainParams) -> np.ndarray:
    """:func:`_on_neighbour_floor` given each point's own, lowest and highest floor near."""
    step = params.floor_max_slope * cell * math.sqrt(2.0) + params.floor_noise
    with np.errstate(invalid='ignore'):
        mine = np.isfinite(own) & (z >= own - step) & (z <= own + params.floor_band)
        near = np.isfinite(lo) & (z >= lo - step) & (z <= hi + params.floor_band + step)
    return np.where(np.isfinite(own), mine, near)


def _keys(i: np.ndarray, j: np.ndarray) -> np.ndarray:
    return (np.asarray(i, np.int64) << 32) + (np.asarray(j, np.int64) & 0xFFFFFFFF)


class FloorMap:
    """Floor heights seen in the last ``floor_memory_s`` seconds, per ``floor_cell`` column."""

    def __init__(self):
        self.clear()

    def clear(self) -> None:
        """Forget the floor (clock jumped back, a new medium)."""
        self.keys = np.zeros(0, dtype=np.int64)
        self.heights = np.zeros(0)
        self.stamps = np.zeros(0)
        self.cell: Optional[float] = None
        self._dense: Optional[Tuple[np.ndarray, int, int]] = None

    def __len__(self) -> int:
        return len(self.keys)

    def update(self, keys: np.ndarray, heights: np.ndarray, t: float, cell: float,
               memory_s: float) -> None:
        """Take one ping's floor columns (sorted keys); newer heights replace older ones."""
        if self.cell != cell or (len(self.stamps) and t < self.stamps.max()):
            self.clear()
            self.cell = cell
        self._dense = None
        if len(keys):
            pos = np.searchsorted(self.keys, keys)
            pos_c = np.minimum(pos, max(len(self.keys) - 1, 0))
            seen = (self.keys[pos_c] == keys) if len(self.keys) else \
                np.zeros(len(keys), dtype=bool)
            self.heights[pos_c[seen]] = heights[seen]
            self.stamps[pos_c[seen]] = t
            new = ~seen
            if new.any():
                k = np.concatenate([self.keys, keys[new]])
                order = np.argsort(k, kind='stable')
                self.keys = k[order]
                self.heights = np.concatenate([self.heights, heights[new]])[order]
                self.stamps = np.concatenate([self.stamps,
                                              np.full(int(new.sum()), float(t))])[order]
        keep = self.stamps >= t - memory_s
        if not keep.all():
            self.keys, self.heights, self.stamps = \
                self.keys[keep], self.heights[keep], self.stamps[keep]

    def _grid(self) -> Tuple[np.ndarray, int, int]:
        """
        Return the whole map as a dense grid, built once per update: (heights, i0, j0).

        Heights are NaN where unknown, with a NaN border two columns wide, so the column
        (i, j) is ``heights[i - i0, j - j0]`` and every column next to a known one has its
        eight neighbours inside.  The map spans what the sonar saw in ``floor_memory_s``:
        some hundreds of columns a side at most.
        """
        if self._dense is None:
            i, j = _unkeys(self.keys)
            i0, j0 = int(i.min()) - 2, int(j.min()) - 2
            grid = np.full((int(i.max()) - i0 + 3, int(j.max()) - j0 + 3), np.nan)
            grid[i - i0, j - j0] = self.heights
            self._dense = (grid, i0, j0)
        return self._dense

    def lies_on(self, points: np.ndarray, centre: np.ndarray, half_side: float,
                params: TerrainParams) -> np.ndarray:
        """
        Tell which points lie on the floor seen around ``centre``: (N,) bool.

        :func:`_on_neighbour_floor` on the patch ``local(centre, half_side)`` (False where
        nothing is known), read at each point's column and its eight neighbours.  So
        returns a ping alone could not place (the waterline, where a shore meets the
        surface, seen from one side) are placed by what other pings saw.
        """
        pts = np.asarray(points, float).reshape(-1, 3)
        out = np.zeros(len(pts), dtype=bool)
        if not len(self.keys) or not len(pts):
            return out
        c = self.cell
        w, ci, cj = self._patch(centre, half_side)
        grid, i0, j0 = self._grid()
        n, m = grid.shape
        i = np.floor(pts[:, 0] / c).astype(np.int64)
        j = np.floor(pts[:, 1] / c).astype(np.int64)
        # in the patch, and in the map's grid with its neighbours (else nothing is known
        # around it)
        inside = ((np.abs(i - ci) <= w) & (np.abs(j - cj) <= w) & (i - i0 >= 1)
                  & (i - i0 <= n - 2) & (j - j0 >= 1) & (j - j0 <= m - 2))
        if not inside.any():
            return out
        # the nine columns around each point, (9, K); NaN unknown or off the patch
        ii, jj = i[inside], j[inside]
        ni = ii[None, :] + _NINE[:, :1]
        nj = jj[None, :] + _NINE[:, 1:]
        nine = grid[ni - i0, nj - j0]
        if ((ii - ci).min() <= -w or (ii - ci).max() >= w or (jj - cj).min() <= -w
                or (jj - cj).max() >= w):
            nine[(np.abs(ni - ci) > w) | (np.abs(nj - cj) > w)] = np.nan
        out[inside] = _on_floor(nine[4], np.fmin.reduce(nine, axis=0),
                                np.fmax.reduce(nine, axis=0), pts[inside, 2], c, params)
        return out

    def _patch(self, centre: np.ndarray, half_side: float) -> Tuple[int, int, int]:
        """Return (half width in cells, centre column i, j) of the patch around ``centre``."""
        c = self.cell
        return (int(math.ceil(half_side / c)) + 1, int(math.floor(centre[0] / c)),
                int(math.floor(centre[1] / c)))

    def local(self, centre: np.ndarray, half_side: float) -> Optional['FloorGrid']:
        """Return the floor around ``centre`` as a dense grid (None where nothing is known)."""
        if not len(self.keys):
            return None
        c = self.cell
        w, ci, cj = self._patch(centre, half_side)
        grid, i0, j0 = self._grid()
        n, m = grid.shape
        # the patch's rows and columns that the map's grid holds
        a0, a1 = max(ci - w, i0), min(ci + w, i0 + n - 1)
        b0, b1 = max(cj - w, j0), min(cj + w, j0 + m - 1)
        if a0 > a1 or b0 > b1:
            return None
        part = grid[a0 - i0:a1 - i0 + 1, b0 - j0:b1 - j0 + 1]
        known = np.isfinite(part)
        if not known.any():
            return None
        heights = np.full((2 * w + 1, 2 * w + 1), -np.inf)
        heights[a0 - ci + w:a1 - ci + w + 1, b0 - cj + w:b1 - cj + w + 1] = \
            np.where(known, part, -np.inf)
        return FloorGrid(heights, ci - w, cj - w, c)


def _unkeys(keys: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Return the columns (i, j) of :func:`_keys` ``keys``."""
    i = keys >> 32
    j = (keys & 0xFFFFFFFF).astype(np.int64)
    return i, np.where(j >= 2 ** 31, j - 2 ** 32, j)


@dataclass(frozen=True)
class FloorGrid:
    """A dense patch of the floor map: heights (m, -inf unknown) of cells from (i0, j0)."""

    heights: np.ndarray
    i0: int
    j0: int
    cell: float

    def height_at(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Floor height under each (x, y), same shape; -inf where unknown or off the patch."""
        i = np.floor(x / self.cell).astype(np.int64) - self.i0
        j = np.floor(y / self.cell).astype(np.int64) - self.j0
        n, m = self.heights.shape
        inside = (i >= 0) & (i < n) & (j >= 0) & (j < m)
        out = np.full(np.shape(x), -np.inf)
        out[inside] = self.heights[i[inside], j[inside]]
        return out
