"""
Distances from moving objects' predicted places, compiled (numba): the moving critic's loops.

:class:`~amphibious_planner.core.critics.PredictedClearanceCritic` tests every rollout
point against every mover where that mover will be at the point's own time, and every
rollout's end against the segment a mover runs along over its hold.  In numpy those are
passes over (movers, steps, rollouts) arrays (0.3 ms and 0.2 ms a cycle with 8 movers and
400 rollouts); as loops, compiled, each pair costs a few multiplications and the square
root is taken once per rollout and mover.  The numpy forms stay beside them in
:mod:`critics` (the reference, and what runs where numba does not import: :mod:`jit`).
"""

import math

import numpy as np

from .jit import helper, kernel


@kernel('float64[:, :](float64[:, :], float64[:, :], float64[:, :])')
def segment_distances(points, starts, spans):
    """
    Return each point's distance from each segment: (K, N), m.

    :param points: (K, D); ``starts`` (N, D) where the segments start, ``spans`` (N, D)
        start to end.
    """
    return _segment_gaps(points, starts, spans)


@helper
def _segment_gaps(points, starts, spans):
    """:func:`segment_distances`, for the kernels."""
    k_count, dims = points.shape
    n = starts.shape[0]
    out = np.empty((k_count, n))
    for j in range(n):
        ss = 0.0
        for d in range(dims):
            ss += spans[j, d] * spans[j, d]
        ss = max(ss, 1e-12)
        for k in range(k_count):
            dot = 0.0
            for d in range(dims):
                dot += (points[k, d] - starts[j, d]) * spans[j, d]
            along = min(max(dot / ss, 0.0), 1.0)
            gap = 0.0
            for d in range(dims):
                g = points[k, d] - starts[j, d] - along * spans[j, d]
                gap += g * g
            out[k, j] = math.sqrt(gap)
    return out


@kernel('float64[:](float64[:, :, ::1], int64, float64[:, :], float64[:, :], float64[:],'
        ' float64)')
def least_clearance(coords, dims, centres, velocities, reach, dt):
    """
    Return each rollout's least clearance from the movers, each at the point's time: (K,) m.

    :param coords: (3, K, T) the rollout points coordinate by coordinate (the window's
        own storage: :func:`~amphibious_planner.core.dynamic_window.rollout_axes`); step i
        is at t = (i + 1) dt; the first ``dims`` coordinates count (2: on land).
    :param centres: (N, 3) the movers' centres now; ``velocities`` (N, 3).
    :param reach: (N,) each mover's radius plus the robot's.
    The horizontal part of the distances is computed once for the rollouts that share
    it (under water the window's heave samples of one surge and yaw rate: consecutive in
    ``coords``), the same sums in the same order.  (Skipping the movers whose way stays
    farther from a rollout's box than the least found so far saves nothing among movers
    that cross the robot's surroundings.)
    """
    k_count, steps = coords.shape[1], coords.shape[2]
    n = centres.shape[0]
    at = np.zeros((n, 3, steps))
    for j in range(n):
        for d in range(dims):
            for i in range(steps):
                at[j, d, i] = centres[j, d] + velocities[j, d] * (dt * (i + 1))
    out = np.empty(k_count)
    flat = np.empty((n, steps))     # the horizontal part of the squared distances
    for k in range(k_count):
        # the rollouts of one horizontal command that differ in heave only share it
        same = k > 0
        if same:
            for i in range(steps):
                if coords[0, k, i] != coords[0, k - 1, i] or \
                        coords[1, k, i] != coords[1, k - 1, i]:
                    same = False
                    break
        if not same:
            for j in range(n):
                for i in range(steps):
                    gx = coords[0, k, i] - at[j, 0, i]
                    gy = coords[1, k, i] - at[j, 1, i]
                    flat[j, i] = gx * gx + gy * gy
        least = np.inf
        for j in range(n):
            best = np.inf
            if dims == 2:
                for i in range(steps):
                    best = min(best, flat[j, i])
            else:
                for i in range(steps):
                    gz = coords[2, k, i] - at[j, 2, i]
                    best = min(best, flat[j, i] + gz * gz)
            least = min(least, math.sqrt(best) - reach[j])
        out[k] = least
    return out


@kernel('float64[:](float64[:, :], float64[:, :], float64[:, :], float64[:], float64, float64,'
        ' float64, float64)')
def held_clearance(ends, centres, velocities, reach, horizon, hold_s, hold_distance,
                   max_hold):
    """
    Return the least clearance of each rollout's end from the movers over their hold, (K,) m.

    :param ends: (K, D) where the rollouts end; ``centres``, ``velocities`` (N, >= D).
    :param reach: (N,) each mover's radius plus the robot's.
    A mover's centre runs from c + v horizon to c + v (horizon + hold), the hold
    ``hold_s`` or the time it needs to cover ``hold_distance``, at most ``max_hold``
    (:meth:`~amphibious_planner.core.critics.PredictedClearanceCritic._held`).
    """
    k_count, dims = ends.shape
    n = centres.shape[0]
    starts = np.empty((n, dims))
    spans = np.empty((n, dims))
    for j in range(n):
        speed2 = 0.0
        for d in range(dims):
            speed2 += velocities[j, d] * velocities[j, d]
        hold = min(max(hold_s, hold_distance / max(math.sqrt(speed2), 1e-9)), max_hold)
        for d in range(dims):
            starts[j, d] = centres[j, d] + horizon * velocities[j, d]
            spans[j, d] = hold * velocities[j, d]
    gaps = _segment_gaps(ends, starts, spans)
    out = np.empty(k_count)
    for k in range(k_count):
        least = np.inf
        for j in range(n):
            least = min(least, gaps[k, j] - reach[j])
        out[k] = least
    return out
