"""
Shortest collision-free path length of a world, for the benchmark's path ratio.

Dijkstra (scipy.sparse.csgraph) over a grid of the cells where the robot fits (clearance
>= 0, i.e. the world inflated by the robot radius): 8-connected in the plane for 2-D land
worlds, 26-connected through the feasible space otherwise (on the ground on land,
between bottom and surface in water).  The target is any cell within the goal tolerance,
as for the robot.  Grid paths are slightly longer than the true shortest path: up to 2.7 %
in the plane (16-connected: knight moves too), up to ~8 % in 3-D (26-connected), so a
robot can score a ratio a little below 1.
"""

import math
from typing import Optional

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from ..sim.world import World


def _clearance(world: World, pts: np.ndarray, chunk: int = 20_000) -> np.ndarray:
    return np.concatenate([world.clearance(pts[i:i + chunk])
                           for i in range(0, len(pts), chunk)]) if len(pts) else np.zeros(0)


def _scene_box(world: World, margin: float):
    """World bounds cut down to start, goal and obstacles plus ``margin``."""
    pts = [world.start, world.goal]
    pts += [s[:3] for s in world.spheres] + [np.r_[c[:2], 0.0] for c in world.cylinders]
    pts += list(world.points)
    a = np.array(pts)
    lo = np.maximum(world.bounds[0], a.min(axis=0) - margin)
    hi = np.minimum(world.bounds[1], a.max(axis=0) + margin)
    return lo, hi


def shortest_path_length(world: World, resolution: Optional[float] = None) -> float:
    """
    Return the grid shortest-path length from start to the goal region, metres.

    :return: inf when no path exists at this resolution.
    """
    planar = world.is_planar
    res = resolution or (0.05 if planar else 0.15)
    lo, hi = _scene_box(world, margin=3.0)
    xs = np.arange(lo[0], hi[0] + 1e-9, res)
    ys = np.arange(lo[1], hi[1] + 1e-9, res)
    if planar:
        zs = np.array([0.0])
    else:
        bottom = float(world.ground_z(np.stack(np.meshgrid(xs, ys), -1).reshape(-1, 2)).min())
        top = world.water.surface_z if world.water is not None else 0.0
        zs = np.arange(top, bottom - 1e-9, -res)[::-1]
    gx, gy, gz = np.meshgrid(xs, ys, zs, indexing='ij')
    cells = np.stack([gx.ravel(), gy.ravel(), gz.ravel()], axis=1)
    shape = gx.shape
    feasible = np.ones(len(cells), dtype=bool)
    if not planar:
        ground = world.ground_z(cells)
        wet = world.in_water_region(cells)
        top_layer = np.isclose(cells[:, 2], zs[-1])
        feasible = np.where(wet, cells[:, 2] >= ground - res / 2, top_layer)
    free = np.zeros(len(cells), dtype=bool)
    free[feasible] = _clearance(world, cells[feasible]) >= 0.0
    idx = np.flatnonzero(free)
    if len(idx) == 0:
        return math.inf
    node = np.full(len(cells), -1, dtype=np.int64)
    node[idx] = np.arange(len(idx))
    ijk = np.stack(np.unravel_index(idx, shape), axis=1)
    offsets = [(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1)
               if (a, b, c) > (0, 0, 0) and (not planar or c == 0)]
    # In the plane also the knight moves (16-connectivity), each allowed only when both
    # cells its segment crosses are free: grid paths then overestimate by <= 2.7 %.
    via = {off: [] for off in offsets}
    if planar:
        for a, b in ((1, 2), (2, 1), (1, -2), (2, -1)):
            sa, sb = int(np.sign(a)), int(np.sign(b))
            via[(a, b, 0)] = [(sa if abs(a) == 2 else 0, sb if abs(b) == 2 else 0, 0),
                              (sa, sb, 0)]
    rows, cols, w = [], [], []
    for off, through in via.items():
        nb = ijk + np.array(off)
        ok = np.all((nb >= 0) & (nb < np.array(shape)), axis=1)
        lin = np.ravel_multi_index(nb[ok].T, shape)
        tgt = node[lin]
        good = tgt >= 0
        for mid in through:
            m = ijk[ok] + np.array(mid)
            good &= node[np.ravel_multi_index(m.T, shape)] >= 0
        rows.append(np.flatnonzero(ok)[good])
        cols.append(tgt[good])
        w.append(np.full(good.sum(), res * math.sqrt(sum(o * o for o in off))))
    r, c, wt = np.concatenate(rows), np.concatenate(cols), np.concatenate(w)
    graph = coo_matrix((wt, (r, c)), shape=(len(idx), len(idx))).tocsr()
    free_pts = cells[idx]
    start = int(np.argmin(np.linalg.norm(free_pts - world.start, axis=1)))
    dist = dijkstra(graph, directed=False, indices=start)
    near_goal = np.linalg.norm(free_pts - world.goal, axis=1) <= world.goal_tolerance
    if not near_goal.any():
        return math.inf
    best = float(dist[near_goal].min())
    return best + float(np.linalg.norm(free_pts[start] - world.start))
