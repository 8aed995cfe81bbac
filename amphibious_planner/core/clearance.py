"""
Clearance of every rollout point at once: the dynamic window's obstacle-distance query.

A straightforward DWA asks for the distance of K x T rollout points to every obstacle
point.  Here the rollout points are binned into cells of ``resolution`` on a grid local to
the rollouts; the exact distance (KD-tree over the voxel-reduced obstacle points) is asked
once per *touched cell centre*, and a point inherits its cell's value.  The cost follows
the area the rollouts sweep, not their number (2 000 rollouts touch the same cells as
400) nor the cloud size (the tree is logarithmic).  Distances are 1-Lipschitz, so a
point's true distance lies within +-resolution*sqrt(D)/2 of its cell's; wherever that
band reaches the collision threshold the point is asked exactly, so collision decisions
are exact (to the voxel reduction) and only the clearance used for *scoring* carries the
small cell error.
"""

from dataclasses import dataclass

import numpy as np

from .obstacles import ObstacleSet


@dataclass(frozen=True)
class RolloutClearance:
    """
    Per-point clearance of rollouts.

    :ivar clearance: (K, T) float64, metres: distance to the nearest obstacle point minus
        the robot radius, capped at ``cap`` (cell accuracy, exact near collisions).
    :ivar collision: (K, T) bool: exact clearance below the safety margin.
    """

    clearance: np.ndarray
    collision: np.ndarray


def rollout_clearance(positions: np.ndarray, obstacles: ObstacleSet, radius: float,
                      resolution: float, margin: float, cap: float,
                      planar: bool, exact: bool = False) -> RolloutClearance:
    """
    Clearance and collision flags of every rollout point.

    :param positions: (K, T, 3) float64, metres, planning frame.
    :param obstacles: the cycle's obstacle set (same frame).
    :param radius: robot radius, metres.
    :param resolution: cell edge, metres.
    :param margin: safety margin, metres: clearance < margin is a collision.
    :param cap: clearances above this are reported as ``cap``, metres.
    :param planar: True on land (z is constant, 2-D cells).
    :param exact: ask every point exactly (slower; the benchmark's reference check).
    """
    k, t, _ = positions.shape
    if obstacles.tree is None:
        return RolloutClearance(np.full((k, t), cap), np.zeros((k, t), dtype=bool))
    if exact:
        dist = obstacles.distance(positions.reshape(-1, 3), upper_bound=cap + radius)
        clearance = np.minimum(dist - radius, cap)
        return RolloutClearance(clearance.reshape(k, t), (clearance < margin).reshape(k, t))
    dims_used = 2 if planar else 3
    # Per coordinate: numpy reduces an (N, 3) array along axis 0 about 8x slower than
    # its three columns one by one (0.23 vs 0.03 ms at 12 000 points); the columns are
    # free views when the positions are stored coordinate-major (rollout_axes).
    cols = [positions[:, :, d].reshape(-1) for d in range(3)]
    lo = np.array([c.min() for c in cols])
    cells = [np.floor((c - c0) / resolution).astype(np.int64) for c, c0 in zip(cols, lo)]
    if planar:
        cells[2] = np.zeros_like(cells[0])
    shape = np.array([c.max() for c in cells]) + 1
    lin = (cells[0] * shape[1] + cells[1]) * shape[2] + cells[2]
    touched = np.zeros(int(shape.prod()), dtype=bool)
    touched[lin] = True
    cell_ids = np.flatnonzero(touched)
    centre_idx = np.stack(np.unravel_index(cell_ids, tuple(shape)), axis=1)
    centres = lo + (centre_idx + 0.5) * resolution
    if planar:
        centres[:, 2] = cols[2][0]
    half_diag = 0.5 * resolution * np.sqrt(dims_used)
    bound = cap + radius + half_diag
    cell_dist = np.full(int(shape.prod()), np.inf)
    cell_dist[cell_ids] = obstacles.distance(centres, upper_bound=bound)

    dist = cell_dist[lin]
    near = dist - half_diag - radius < margin
    if near.any():
        dist = dist.copy()
        dist[near] = obstacles.distance(np.stack([c[near] for c in cols], axis=1))
    clearance = np.minimum(dist - radius, cap)
    collision = np.zeros(len(dist), dtype=bool)
    collision[near] = clearance[near] < margin
    return RolloutClearance(clearance.reshape(k, t), collision.reshape(k, t))
