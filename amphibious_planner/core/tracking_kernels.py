"""
The tracker's compiled kernels (numba): the candidate objects of a cloud, and their match.

:meth:`ObjectTracker._objects <amphibious_planner.core.tracking.ObjectTracker._objects>`
in numpy is a fixed number of array calls whatever the number of objects, about 800 of
them a cloud (1.2 ms on land, 3 ms under water with 20 objects); the same steps as loops
over the points, compiled, take 0.1-0.2 ms.  The steps are those of the numpy form
(:func:`~amphibious_planner.core.tracking._candidates`), which stays the reference and
what runs where numba does not import (:mod:`jit`):

1. voxel means of the points (:func:`~amphibious_planner.core.obstacles.voxel_means`);
2. the means grouped by connectivity of their ``merge`` cells, 26-neighbourhood
   (:func:`~amphibious_planner.core.obstacles.group_obstacles`);
3. each group no wider than ``largest``, of ``min_voxels`` or more, fitted a circle (2-D)
   or a sphere (3-D) by Kasa's algebraic fit
   (:func:`~amphibious_planner.core.tracking.round_fits`), *bad* when it bends but its
   points lie off the fit by more than ``residual`` (RMS);
4. a bad group of twice ``min_voxels`` cut in two by two-means
   (:func:`~amphibious_planner.core.tracking._split_pairs`), each half fitted again;
5. kept: the objects within ``largest`` (extent and diameter), of ``min_voxels``, not bad.

The same objects, not in the same order (numpy's voxels and groups go in raster order,
these as first met: cells are found by hashing, one pass, where sorting them took three
times as long), and the sums run in another order, so centres and radii agree to rounding
(1e-12 m), not bit for bit; where two points tie as a group's farthest (a symmetric arc)
two-means may start from the other one and give its halves the other way round.

:func:`match_nearest` is the association's gate and nearest-first matching
(:meth:`ObjectTracker._associate <amphibious_planner.core.tracking.ObjectTracker._associate>`),
the same pairs in the same order; :func:`predict_tracks` and :func:`correct_tracks` its
Kalman filters' steps, in place, the same arithmetic in the same order as the numpy form.
"""

import math
from typing import List, Tuple

import numpy as np

from .jit import helper, kernel


@helper
def _slot(keys, ids, cx, cy, cz):
    """Return the slot of cell (cx, cy, cz) in the table ``keys`` / ``ids`` (id -1: empty)."""
    size = ids.shape[0]
    h = ((cx * 73856093) ^ (cy * 19349663) ^ (cz * 83492791)) & (size - 1)
    while ids[h] >= 0 and not (keys[h, 0] == cx and keys[h, 1] == cy and keys[h, 2] == cz):
        h = (h + 1) & (size - 1)
    return h


@helper
def _hash_cells(points, cell):
    """
    Return the ``cell``-sized cells of ``points``, as first met, and a table to find them.

    A hash table (open addressing, twice the points or more): one pass, where sorting the
    cells took three times as long.  :func:`_slot` finds a cell in it.

    :return: (the table's keys and ids, the cells (M, 3), each point's cell (N,)).
    """
    n = points.shape[0]
    size = 1
    while size < 2 * n:
        size *= 2
    keys = np.empty((size, 3), np.int64)
    ids = np.full(size, -1, np.int64)
    cells = np.empty((n, 3), np.int64)
    of_point = np.empty(n, np.int64)
    m = 0
    for i in range(n):
        cx = np.int64(math.floor(points[i, 0] / cell))
        cy = np.int64(math.floor(points[i, 1] / cell))
        cz = np.int64(math.floor(points[i, 2] / cell))
        h = _slot(keys, ids, cx, cy, cz)
        if ids[h] < 0:
            ids[h] = m
            keys[h, 0], keys[h, 1], keys[h, 2] = cx, cy, cz
            cells[m, 0], cells[m, 1], cells[m, 2] = cx, cy, cz
            m += 1
        of_point[i] = ids[h]
    return keys, ids, cells[:m], of_point


@helper
def _cell_groups(points, cell):
    """Label points by connectivity of their ``cell`` cells (26-neighbourhood), as first met."""
    keys, ids, cells, of_point = _hash_cells(points, cell)
    m = cells.shape[0]
    parent = np.arange(m)
    for u in range(m):
        for dx in range(-1, 2):
            for dy in range(-1, 2):
                for dz in range(-1, 2):
                    if (dx, dy, dz) <= (0, 0, 0):
                        continue                        # each pair once
                    h = _slot(keys, ids, cells[u, 0] + dx, cells[u, 1] + dy, cells[u, 2] + dz)
                    v = ids[h]
                    if v < 0:
                        continue
                    a = u
                    while parent[a] != a:
                        parent[a] = parent[parent[a]]
                        a = parent[a]
                    b = v
                    while parent[b] != b:
                        parent[b] = parent[parent[b]]
                        b = parent[b]
                    if a != b:
                        parent[max(a, b)] = min(a, b)
    # each root is its group's first cell met, so the groups go in that order
    label = np.full(m, -1, np.int64)
    groups = 0
    for u in range(m):
        a = u
        while parent[a] != a:
            a = parent[a]
        if label[a] < 0:
            label[a] = groups
            groups += 1
        label[u] = label[a]
    out = np.empty(points.shape[0], np.int64)
    for i in range(points.shape[0]):
        out[i] = label[of_point[i]]
    return out


@helper
def _voxel_means(points, voxel):
    """Return the mean of each occupied voxel's points, voxels in the order first met (M, 3)."""
    _, _, cells, of_point = _hash_cells(points, voxel)
    m = cells.shape[0]
    sums = np.zeros((m, 4))
    for i in range(points.shape[0]):
        v = of_point[i]
        for k in range(3):
            sums[v, k] += points[i, k]
        sums[v, 3] += 1.0
    means = np.empty((m, 3))
    for v in range(m):
        for k in range(3):
            means[v, k] = sums[v, k] / sums[v, 3]
    return means


@helper
def _fit(points, rows, dims, largest, flat, out):
    """
    Fit one object (its ``points[rows]``): ``out`` = centre (dims), radius, bent (0/1).

    :return: the RMS distance of the points from the fit (inf when not bent).
    """
    n = rows.shape[0]
    mean = np.zeros(3)
    for r in range(n):
        for k in range(dims):
            mean[k] += points[rows[r], k]
    for k in range(dims):
        mean[k] /= n
    s = np.zeros((3, 3))
    rhs = np.zeros(3)
    spread2 = 0.0
    qsum = 0.0
    rel = np.zeros(3)
    for r in range(n):
        q = 0.0
        for k in range(dims):
            rel[k] = points[rows[r], k] - mean[k]
            q += rel[k] * rel[k]
        spread2 = max(spread2, q)
        qsum += q
        for a in range(dims):
            rhs[a] += 0.5 * rel[a] * q
            for b in range(dims):
                s[a, b] += rel[a] * rel[b]
    spread = math.sqrt(spread2)
    trace = 0.0
    for k in range(dims):
        trace += s[k, k]
    if dims == 2:
        det = s[0, 0] * s[1, 1] - s[0, 1] * s[0, 1]
    else:
        det = (s[0, 0] * (s[1, 1] * s[2, 2] - s[1, 2] * s[2, 1]) -
               s[0, 1] * (s[1, 0] * s[2, 2] - s[1, 2] * s[2, 0]) +
               s[0, 2] * (s[1, 0] * s[2, 1] - s[1, 1] * s[2, 0]))
    bent = n >= 2 * dims + 1 and det > flat * trace ** dims and trace > 0.0
    for k in range(dims):
        out[k] = mean[k]
    out[dims] = spread
    out[dims + 1] = 1.0 if bent else 0.0
    if not bent:
        return math.inf
    c = np.zeros(3)
    if dims == 2:
        c[0] = (rhs[0] * s[1, 1] - s[0, 1] * rhs[1]) / det
        c[1] = (s[0, 0] * rhs[1] - s[1, 0] * rhs[0]) / det
    else:
        for j in range(3):                             # Cramer's rule, column j replaced
            m = s.copy()
            for a in range(3):
                m[a, j] = rhs[a]
            c[j] = (m[0, 0] * (m[1, 1] * m[2, 2] - m[1, 2] * m[2, 1]) -
                    m[0, 1] * (m[1, 0] * m[2, 2] - m[1, 2] * m[2, 0]) +
                    m[0, 2] * (m[1, 0] * m[2, 1] - m[1, 1] * m[2, 0])) / det
    r2 = qsum / n
    for k in range(dims):
        r2 += c[k] * c[k]
    radius = math.sqrt(r2)
    if radius <= 0.5 * largest and radius >= 0.5 * spread:
        for k in range(dims):
            out[k] = mean[k] + c[k]
        out[dims] = radius
    total = 0.0
    for r in range(n):
        d2 = 0.0
        for k in range(dims):
            g = points[rows[r], k] - out[k]
            d2 += g * g
        d = math.sqrt(d2) - out[dims]
        total += d * d
    return math.sqrt(total / n)


@helper
def _extent(points, rows):
    """Return the largest side of the box round ``points[rows]`` (all three axes)."""
    top = 0.0
    for k in range(3):
        lo = math.inf
        hi = -math.inf
        for r in range(rows.shape[0]):
            v = points[rows[r], k]
            lo = min(lo, v)
            hi = max(hi, v)
        top = max(top, hi - lo)
    return top


@helper
def _two_means(points, rows, dims, rounds):
    """Cut ``points[rows]`` in two (seeds: farthest from the mean, farthest from that)."""
    n = rows.shape[0]
    total = np.zeros(3)
    for r in range(n):
        for k in range(dims):
            total[k] += points[rows[r], k]
    a = np.zeros(3)
    b = np.zeros(3)
    for seed in range(2):
        centre = total / n if seed == 0 else a.copy()
        best = -1.0
        for r in range(n):
            d = 0.0
            for k in range(dims):
                g = points[rows[r], k] - centre[k]
                d += g * g
            if d > best:
                best = d
                for k in range(dims):
                    if seed == 0:
                        a[k] = points[rows[r], k]
                    else:
                        b[k] = points[rows[r], k]
    second = np.zeros(n, np.bool_)
    for it in range(rounds):
        changed = False
        m = 0.0
        in_b = np.zeros(3)
        for r in range(n):
            db = 0.0
            da = 0.0
            for k in range(dims):
                gb = points[rows[r], k] - b[k]
                ga = points[rows[r], k] - a[k]
                db += gb * gb
                da += ga * ga
            now = db < da
            if it == 0 or now != second[r]:
                changed = True
            second[r] = now
            if now:
                m += 1.0
                for k in range(dims):
                    in_b[k] += points[rows[r], k]
        if not changed:
            break                                   # the halves hold: so would the seeds
        if 0.0 < m < n:
            for k in range(dims):
                b[k] = in_b[k] / m
                a[k] = (total[k] - in_b[k]) / (n - m)
    return second


@helper
def _near(points, centre, dims, reach):
    """Return the finite points within ``reach`` of ``centre`` (first ``dims`` axes)."""
    n = points.shape[0]
    keep = np.empty(n, np.int64)
    m = 0
    r2 = reach * reach
    for i in range(n):
        ok = True
        d2 = 0.0
        for k in range(3):
            v = points[i, k]
            if not math.isfinite(v):
                ok = False
            elif k < dims:
                g = v - centre[k]
                d2 += g * g
        if ok and (d2 <= r2 or not math.isfinite(reach)):
            keep[m] = i
            m += 1
    out = np.empty((m, 3))
    for r in range(m):
        for k in range(3):
            out[r, k] = points[keep[r], k]
        if dims == 2:
            out[r, 2] = centre[2]                       # on land: at the robot's height
    return out


@helper
def _verdict(means, rows, dims, largest, min_voxels, residual, flat, voxel, fit):
    """
    Judge the group ``means[rows]``: 0 an object (``fit``: centre, radius), 1 a pair, -1 not.

    An object is no wider than ``largest`` (its box, and its diameter with half a voxel
    added) and fills ``min_voxels``; one that bends but lies off its fit by more than
    ``residual`` (RMS) is two side by side (1: to cut in two), or structure.
    """
    if _extent(means, rows) > largest or rows.shape[0] < min_voxels:
        return -1
    rms = _fit(means, rows, dims, largest, flat, fit)
    if fit[dims + 1] > 0.5 and rms > residual:
        return 1
    return 0 if 2.0 * (fit[dims] + 0.5 * voxel) <= largest else -1


@helper
def _record(rows, fit, dims, voxel, kept_rows, ends, centres, radii, run, at):
    """Keep object ``run``: its means' ``rows`` at ``at`` of ``kept_rows``; return the end."""
    n = rows.shape[0]
    kept_rows[at:at + n] = rows
    ends[run] = at + n
    centres[run] = fit[:dims]
    radii[run] = fit[dims] + 0.5 * voxel
    return at + n


@kernel('Tuple((float64[:, :], float64[:], float64[:, :], int64[:]))'
        '(float64[:, :], float64[:], float64, float64, float64, int64, float64, int64,'
        ' float64, float64, int64)')
def _extract(cloud, centre, reach, voxel, merge, dims, largest, min_voxels, residual, flat,
             rounds):
    """:func:`candidates`: (centres, radii, members' means, their ends)."""
    points = _near(cloud, centre, dims, reach)
    if points.shape[0] == 0:
        return np.zeros((0, dims)), np.zeros(0), np.zeros((0, dims)), np.zeros(0, np.int64)
    means = _voxel_means(points, voxel)
    labels = _cell_groups(means, merge)
    m = means.shape[0]
    # the means group by group, in order within each (a counting sort: stable)
    first = np.zeros(m + 1, np.int64)
    for i in range(m):
        first[labels[i] + 1] += 1
    for g in range(m):
        first[g + 1] += first[g]
    order = np.empty(m, np.int64)
    for i in range(m):
        order[first[labels[i]]] = i
        first[labels[i]] += 1
    # the objects kept: their means' rows one after the other, where each ends, its fit
    kept_rows = np.empty(m, np.int64)
    ends = np.empty(m, np.int64)
    centres = np.empty((m, dims))
    radii = np.empty(m)
    runs = 0
    at = 0
    fit = np.empty(dims + 2)
    cut_start = np.empty(m, np.int64)           # the groups to cut in two
    cut_end = np.empty(m, np.int64)
    cuts = 0
    s = 0
    while s < m:
        e = s + 1
        while e < m and labels[order[e]] == labels[order[s]]:
            e += 1
        verdict = _verdict(means, order[s:e], dims, largest, min_voxels, residual, flat, voxel,
                           fit)
        if verdict == 1 and e - s >= 2 * min_voxels:
            cut_start[cuts], cut_end[cuts] = s, e
            cuts += 1
        elif verdict == 0:
            at = _record(order[s:e], fit, dims, voxel, kept_rows, ends, centres, radii, runs, at)
            runs += 1
        s = e
    # the halves of the groups cut in two after the groups, as numpy concatenates them
    half_rows = np.empty(m, np.int64)
    for g in range(cuts):
        rows = order[cut_start[g]:cut_end[g]]
        second = _two_means(means, rows, dims, rounds)
        for half in range(2):
            n = 0
            for r in range(rows.shape[0]):
                if second[r] == (half == 1):
                    half_rows[n] = rows[r]
                    n += 1
            if n and _verdict(means, half_rows[:n], dims, largest, min_voxels, residual, flat,
                              voxel, fit) == 0:
                at = _record(half_rows[:n], fit, dims, voxel, kept_rows, ends, centres, radii,
                             runs, at)
                runs += 1
    members = np.empty((at, dims))
    for i in range(at):
        for k in range(dims):
            members[i, k] = means[kept_rows[i], k]
    return centres[:runs].copy(), radii[:runs].copy(), members, ends[:runs].copy()


def candidates(cloud: np.ndarray, centre: np.ndarray, reach: float, voxel: float,
               merge: float, dims: int, largest: float, min_voxels: int, residual: float,
               flat: float, rounds: int) -> Tuple[np.ndarray, np.ndarray, List[np.ndarray]]:
    """
    Return the candidate objects of ``cloud`` (module docstring), compiled.

    :param cloud: (N, 3); only its finite points within ``reach`` of ``centre`` count
        (in the first ``dims`` axes; inf: every finite point).
    :param centre: (3,); on land (``dims`` 2) the points are taken at its height.
    :return: (centres (O, dims), radii (O,) with half a voxel added, each one's voxel
        means (n, dims)).
    """
    centres, radii, members, ends = _extract(
        np.ascontiguousarray(cloud, dtype=np.float64), np.asarray(centre, dtype=np.float64),
        float(reach), float(voxel), float(merge), int(dims), float(largest),
        int(min_voxels), float(residual), float(flat), int(rounds))
    starts = [0] + ends[:-1].tolist()
    return centres, radii, [members[a:b] for a, b in zip(starts, ends.tolist())]


@kernel('int64[:](float64[:, :], float64[:], float64[:, :], float64[:], float64[:])')
def match_nearest(centres, radii, tracks, reach, track_radii):
    """
    Match objects to tracks, nearest pairs first, each pair within its gate: (O,) track or -1.

    :param centres: (O, D) the objects' centres; ``radii`` (O,).
    :param tracks: (T, D) the tracks' predicted positions; ``reach`` (T,) how far each
        may have gone; ``track_radii`` (T,).  A pair is within its gate when the distance
        is at most the track's reach plus half the larger radius.  Ties in distance go
        object by object, then track by track.
    """
    o_count, t_count, dims = centres.shape[0], tracks.shape[0], centres.shape[1]
    pairs = o_count * t_count
    d = np.empty(pairs)
    rows = np.empty(pairs, np.int64)
    m = 0
    for i in range(o_count):
        for j in range(t_count):
            sq = 0.0
            for k in range(dims):
                g = centres[i, k] - tracks[j, k]
                sq += g * g
            dist = math.sqrt(sq)
            if dist <= reach[j] + 0.5 * max(radii[i], track_radii[j]):
                d[m] = dist
                rows[m] = i * t_count + j
                m += 1
    order = np.argsort(d[:m], kind='mergesort')
    matched = np.full(o_count, -1, np.int64)
    used = np.zeros(t_count, np.bool_)
    for r in range(m):
        pair = rows[order[r]]
        i, j = pair // t_count, pair % t_count
        if matched[i] < 0 and not used[j]:
            matched[i] = j
            used[j] = True
    return matched


@kernel('void(float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[:, ::1],'
        ' float64[:, ::1], float64[:], float64, float64)')
def predict_tracks(x, v, p00, p01, p11, stamp, t, q):
    """
    Move every track's filter on to ``t`` (constant velocity), in place.

    :param x: (T, D) positions; ``v`` velocities; ``p00``, ``p01``, ``p11`` the
        covariances per axis; ``stamp`` (T,) the time each is for; ``q`` the
        acceleration noise's spectral density.
    """
    for j in range(x.shape[0]):
        dt = max(t - stamp[j], 0.0)
        for k in range(x.shape[1]):
            x[j, k] = x[j, k] + dt * v[j, k]
            p00[j, k] = p00[j, k] + 2.0 * dt * p01[j, k] + dt * dt * p11[j, k] + \
                q * dt ** 3 / 3.0
            p01[j, k] = p01[j, k] + dt * p11[j, k] + q * dt * dt / 2.0
            p11[j, k] = p11[j, k] + q * dt
        stamp[j] = max(stamp[j], t)


@kernel('void(int64[:], float64[:, :], float64, float64[:, ::1], float64[:, ::1],'
        ' float64[:, ::1], float64[:, ::1], float64[:, ::1])')
def correct_tracks(rows, z, r, x, v, p00, p01, p11):
    """
    Correct the tracks ``rows`` with the positions ``z`` (len(rows), D) measured, in place.

    ``r``: the measurement's variance; the other arrays as :func:`predict_tracks`.
    """
    for a in range(rows.shape[0]):
        j = rows[a]
        for k in range(x.shape[1]):
            s = p00[j, k] + r
            innovation = z[a, k] - x[j, k]
            k0 = p00[j, k] / s
            k1 = p01[j, k] / s
            x[j, k] += k0 * innovation
            v[j, k] += k1 * innovation
            p11[j, k] -= k1 * p01[j, k]
            p01[j, k] -= k0 * p01[j, k]
            p00[j, k] -= k0 * p00[j, k]
